//! The simulated margins of `lqr` against the discrete loop computed from the linearisation
//! (ZOH by a matrix exponential, `L(z) = K (zI - A)^-1 B` on the unit circle, the delayed loop's
//! spectral radius), the definition of the delay margin checked on runs either side of it, and
//! the table of every controller's margins at the default gains (ignored: it needs the packaged
//! FMU for the PRNN-ABC variants).

use nalgebra::{Complex, DMatrix, Matrix2, Matrix3, RowVector2, Vector2};
use prnn_cosim::baselines::linear::PoleLinearisation;
use prnn_cosim::baselines::{BaselineSettings, ControllerKind, Lqr};
use prnn_cosim::scenario::{Scenario, StartValue};
use prnn_cosim::studies::margins::{
    margins, margins_of_all, run_loop, table, LoopRun, MarginOptions, Margins, Perturbation,
};
use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

fn scenario() -> Scenario {
    let mut s = Scenario::load(Path::new("../../scenarios/regulation-0.2.toml")).unwrap();
    s.controller.insert("c1".into(), StartValue::Real(5.0));
    s.controller.insert("c2".into(), StartValue::Real(5.0));
    s.lqr_weights.r = 0.01;
    s
}

/// The simulated margins of `lqr`, computed once for all tests.
fn lqr_margins() -> &'static Margins {
    static M: OnceLock<Margins> = OnceLock::new();
    M.get_or_init(|| {
        margins(
            ControllerKind::Lqr,
            None,
            &scenario(),
            &MarginOptions::default(),
        )
        .unwrap()
    })
}

/// The plant's linear discrete model over `t` seconds: `exp([[F, G], [0, 0]] t)`.
fn zoh(lin: &PoleLinearisation, t: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let m = Matrix3::new(0.0, 1.0, 0.0, lin.a, 0.0, lin.b, 0.0, 0.0, 0.0) * t;
    let e = m.exp();
    (
        e.fixed_view::<2, 2>(0, 0).into_owned(),
        e.fixed_view::<2, 1>(0, 2).into_owned(),
    )
}

/// The independent model of the `lqr` loop: the plant's ZOH pair at `h` and the law's gain.
struct Linear {
    lin: PoleLinearisation,
    h: f64,
    ad: Matrix2<f64>,
    bd: Vector2<f64>,
    k: RowVector2<f64>,
}

impl Linear {
    fn new() -> Self {
        let s = scenario();
        let lin = PoleLinearisation::of(&s.plant.params.model());
        let h = s.step_size;
        let (ad, bd) = zoh(&lin, h);
        let k = Lqr::new(BaselineSettings::of(&s).unwrap(), s.lqr_weights, h, false).gain();
        Self { lin, h, ad, bd, k }
    }

    /// `L(e^{j omega h}) = K (zI - Ad)^-1 Bd`.
    fn l(&self, omega: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, omega * self.h);
        let (a, b) = (self.ad.map(Complex::from), self.bd.map(Complex::from));
        let det = (z - a[(0, 0)]) * (z - a[(1, 1)]) - a[(0, 1)] * a[(1, 0)];
        let v0 = ((z - a[(1, 1)]) * b[0] + a[(0, 1)] * b[1]) / det;
        let v1 = (a[(1, 0)] * b[0] + (z - a[(0, 0)]) * b[1]) / det;
        v0 * self.k[0] + v1 * self.k[1]
    }

    /// The roots in `(0, pi/h)` of `f(L(omega))` on a fine grid, refined by bisection.
    fn roots(&self, f: impl Fn(Complex<f64>) -> f64) -> Vec<f64> {
        let n = 100_000;
        let w = |i: usize| PI / self.h * i as f64 / n as f64;
        let mut out = Vec::new();
        for i in 1..n - 1 {
            let (mut a, mut b) = (w(i), w(i + 1));
            let fa = f(self.l(a));
            if fa.signum() == f(self.l(b)).signum() {
                continue;
            }
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if f(self.l(m)).signum() == fa.signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        out
    }

    /// `(k_low, k_high)` from the points where `arg L = -180 deg` (`Im L = 0`, `Re L < 0`),
    /// with `omega = 0` and the Nyquist frequency, where `L` is real.
    fn gain_margins(&self) -> (f64, f64) {
        let mut at = self.roots(|l| l.im);
        at.extend([0.0, PI / self.h]);
        let gains: Vec<f64> = at
            .iter()
            .map(|&w| self.l(w))
            .filter(|l| l.re < 0.0)
            .map(|l| 1.0 / l.norm())
            .collect();
        let low = gains
            .iter()
            .copied()
            .filter(|&g| g < 1.0)
            .fold(0.0, f64::max);
        let high = gains
            .iter()
            .copied()
            .filter(|&g| g > 1.0)
            .fold(f64::INFINITY, f64::min);
        (low, high)
    }

    /// `(omega_c, PM in degrees)` at the one crossing of `|L| = 1`.
    fn phase_margin(&self) -> (f64, f64) {
        let at = self.roots(|l| l.norm() - 1.0);
        assert_eq!(at.len(), 1, "crossings at {at:?}");
        (at[0], 180.0 + self.l(at[0]).arg().to_degrees())
    }

    /// The spectral radius of the loop with the command `tau` seconds late (`n` whole periods
    /// and a fraction `f`): `x(k+1) = Ad x + B1 u(k-n-1) + B2 u(k-n)`, `u = -K x`, with
    /// `B2 = Gamma((1-f) h)`, `B1 = exp(F (1-f) h) Gamma(f h)`; the state is `x` and the past
    /// commands `u(k-1), ..., u(k-n-1)`.
    fn spectral_radius(&self, tau: f64) -> f64 {
        let p = tau / self.h;
        let n = p.floor() as usize;
        let f = p - n as f64;
        let (e_late, b2) = zoh(&self.lin, (1.0 - f) * self.h);
        let (_, gamma_early) = zoh(&self.lin, f * self.h);
        let b1 = e_late * gamma_early;
        let dim = 2 + n + 1;
        let mut m = DMatrix::<f64>::zeros(dim, dim);
        // The command at lag j (0: now) adds `coefficient * (its expression)` to row `row`.
        let add_lag = |m: &mut DMatrix<f64>, row: usize, j: usize, c: f64| {
            if j == 0 {
                m[(row, 0)] -= c * self.k[0];
                m[(row, 1)] -= c * self.k[1];
            } else {
                m[(row, 2 + j - 1)] += c;
            }
        };
        for r in 0..2 {
            m[(r, 0)] += self.ad[(r, 0)];
            m[(r, 1)] += self.ad[(r, 1)];
            add_lag(&mut m, r, n + 1, b1[r]);
            add_lag(&mut m, r, n, b2[r]);
        }
        // The shift: the new u(k) is -K x, the new lag j the old lag j - 1.
        add_lag(&mut m, 2, 0, 1.0);
        for j in 2..=n + 1 {
            add_lag(&mut m, 2 + j - 1, j - 1, 1.0);
        }
        m.complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    }

    /// The delay margin in s: the first delay with spectral radius >= 1, scanned in quarter
    /// periods and refined by bisection.
    fn delay_margin(&self) -> f64 {
        let mut good = 0.0;
        let mut bad = loop {
            let tau = good + 0.25 * self.h;
            if self.spectral_radius(tau) >= 1.0 {
                break tau;
            }
            good = tau;
        };
        while bad - good > 1e-9 {
            let mid = 0.5 * (good + bad);
            if self.spectral_radius(mid) < 1.0 {
                good = mid;
            } else {
                bad = mid;
            }
        }
        0.5 * (good + bad)
    }
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn lqr_margins_agree_with_the_discrete_loop() {
    let sim = lqr_margins();
    let lin = Linear::new();
    let (k_low, k_high) = lin.gain_margins();
    let (omega_c, pm) = lin.phase_margin();
    let tau = lin.delay_margin();
    let report = format!(
        "simulated {sim:?}\nlinear: k_low {k_low}, k_high {k_high}, omega_c {omega_c}, PM {pm}, \
         delay {tau}"
    );
    println!("{report}");
    // The simulated figures are those of the nonlinear plant at 1e-6 rad, found to the
    // bisection tolerances (1e-4 on ln k, 1e-6 s, 1e-3 on ln omega): seen within 5e-5, 5e-4
    // degrees, 4e-5 and 3e-6 of the linear ones.
    assert!(relative(sim.k_low, k_low) < 1e-3, "{report}");
    assert!(relative(sim.k_high, k_high) < 1e-3, "{report}");
    assert!((sim.phase_margin - pm).abs() < 0.05, "{report}");
    assert!(relative(sim.crossover, omega_c) < 1e-3, "{report}");
    assert!(relative(sim.delay_margin, tau) < 1e-4, "{report}");
    assert_eq!(sim.crossings.len(), 1, "{report}");
    // The phase margin's prediction of the delay margin (54 whole periods and a fraction).
    assert!(
        relative(sim.delay_from_phase, sim.delay_margin) < 1e-3,
        "{report}"
    );
}

#[test]
fn the_discrete_lqr_has_gain_margin_both_ways() {
    let sim = lqr_margins();
    assert!(sim.k_low < 1.0 && sim.k_low > 0.0, "{sim:?}");
    assert!(sim.k_high > 1.0 && sim.k_high.is_finite(), "{sim:?}");
    assert!(sim.phase_margin > 0.0 && sim.delay_margin > 0.0, "{sim:?}");
}

/// Largest `|x1|` over `[from, to)` s of a 30 s run of `lqr` from 1e-3 rad with the command
/// `tau` seconds late.
fn envelopes(tau: f64) -> (f64, f64) {
    let sc = scenario();
    let (mut early, mut late) = (0.0f64, 0.0f64);
    run_loop(
        ControllerKind::Lqr,
        None,
        &sc,
        &MarginOptions::default(),
        LoopRun {
            perturbation: Perturbation::Delay(tau),
            x1: 1e-3,
            steps: 30_000,
        },
        &mut |s| {
            if (10.0..15.0).contains(&s.t) {
                early = early.max(s.x1.abs());
            }
            if s.t >= 25.0 {
                late = late.max(s.x1.abs());
            }
            s.x1.is_finite()
        },
    )
    .unwrap();
    (early, late)
}

#[test]
fn a_delay_just_above_the_margin_is_unstable_and_just_below_stable() {
    // 0.3 % either side of the margin (0.16 ms): the envelope grows (shrinks) by about 1.9
    // over the 15 s between the windows (seen: 1.56 and 0.64 at 0.2 %).
    let tau = lqr_margins().delay_margin;
    let (e, l) = envelopes(1.003 * tau);
    assert!(l > 1.3 * e, "1.003 tau: {e} -> {l}");
    let (e, l) = envelopes(0.997 * tau);
    assert!(l < e / 1.3, "0.997 tau: {e} -> {l}");
}

/// The table of every controller's margins at the default gains (`c1 = c2 = 5`, `r = 0.01`);
/// the PRNN-ABC variants need the packaged FMU (`PRNN_COSIM_FMU_DIR` or `target/fmu`), else
/// only the baselines are listed.
#[test]
#[ignore = "about 10 s on two cores with the FMU; prints the table"]
fn table_of_margins_at_default_gains() {
    let fmu = prnn_cosim::cli::find_packaged("PrnnAbc.fmu", prnn_cosim::import::FmiVersion::V2)
        .ok()
        .map(|p| prnn_cosim::import::Fmu::load(&p).unwrap());
    let kinds: Vec<ControllerKind> = ControllerKind::ALL
        .into_iter()
        .filter(|k| fmu.is_some() || k.rls_mode().is_none())
        .collect();
    let started = std::time::Instant::now();
    let rows =
        margins_of_all(&kinds, fmu.as_ref(), &scenario(), &MarginOptions::default()).unwrap();
    println!("{}", table(&rows));
    for m in &rows {
        println!(
            "{}: {:.1} s simulated, {:.1} s, crossings {:?}",
            m.controller, m.simulated_time, m.seconds, m.crossings
        );
    }
    println!(
        "{} controllers in {:.1} s",
        rows.len(),
        started.elapsed().as_secs_f64()
    );
}

/// The margins of a loop linearised at the upright do not depend on the amplitude they are
/// measured at: the `lqr-dob` loop (plant, law and disturbance observer) at 1e-3 rad and at
/// 1e-6 rad (and a hundred times smaller injection) gives the same figures. Without the warm-up
/// the observer's large initial gain makes a high-gain run's first second a transient of a
/// thousand times the initial angle, which reaches the blow-up angle from 1e-3 rad only (`k_high`
/// was 21.0 there against 31.2 from 1e-6 rad; 34.9 from both with the warm-up).
#[test]
fn the_margins_do_not_depend_on_the_amplitude() {
    let sc = scenario();
    let small = MarginOptions::default();
    let large = MarginOptions {
        x1_start: 1e-3,
        injection: 1e-2,
        ..small
    };
    let a = margins(ControllerKind::LqrDob, None, &sc, &small).unwrap();
    let b = margins(ControllerKind::LqrDob, None, &sc, &large).unwrap();
    let report = format!("{a:?}\n{b:?}");
    assert!(relative(a.k_low, b.k_low) < 1e-3, "{report}");
    assert!(relative(a.k_high, b.k_high) < 1e-3, "{report}");
    assert!(relative(a.delay_margin, b.delay_margin) < 1e-3, "{report}");
    assert!((a.phase_margin - b.phase_margin).abs() < 0.05, "{report}");
    // The observer's loop is more than a delay-free state feedback: its margins differ from the
    // plain LQR's.
    assert!(
        a.delay_margin < 0.5 * lqr_margins().delay_margin,
        "{report}"
    );
}
