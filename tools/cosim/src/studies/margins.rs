//! Stability margins of a controller's closed loop, measured on the real sampled-data loop at
//! small amplitude: the loop is linearised at the upright by running it there, broken at the
//! plant input (the force), with the zero-order hold and the controller's own estimator dynamics
//! (disturbance observer, RLS, the FMU's network) in it.
//!
//! The loop is the one of [`crate::master::evaluate`]: at each communication point `t_k = k h` the law
//! reads the analytic plant's exact state (no sensor, no disturbance), its command `u_command` is
//! held over `[t_k, t_k + h]`, the plant advances (RK4 substeps), the law is told the force held
//! on the plant ([`ControlLaw::applied`]) and advances. The scenario's force bound is replaced by
//! `+- MarginOptions::force_bound` so that nothing clips. Between command and plant sits one of
//! the [`Perturbation`]s:
//!
//! - **gain margins** `(k_low, k_high)`: `u_plant = k u_command`; the plant is open-loop unstable,
//!   so the loop is stable on an interval of `k` around 1 with a lower limit `k_low < 1` as well
//!   as an upper one. Each limit is found by doubling (halving) `k` from 1 until the loop is
//!   unstable, then by bisection on `ln k`;
//! - **delay margin** `tau`: the command takes effect `tau` seconds late, `tau = n h + f h` with
//!   `0 <= f < 1`: the plant's step from `t_k` holds `u_command(k-n-1)` for `f h`, then
//!   `u_command(k-n)` for the rest of the step (the step is split in two, each part with the
//!   scenario's RK4 substeps). Found by doubling from 1 ms, then bisection on `tau`;
//! - **phase margin** and gain crossover: a sinusoid `w(k) = A sin(omega t_k)` held over each
//!   step is added to the command (`u_plant = u_command + w`), and the loop's frequency response is
//!   `L = -U_command / U_plant`, both single-bin DFTs at `omega` over a whole number of periods
//!   (whole in samples too: `omega` is moved to `2 pi P / (N h)` for `N` samples and `P` periods,
//!   so the bin has no leakage) after a settling time. `|L| = 1` is bracketed on a logarithmic
//!   grid and refined by bisection on `ln omega`; `PM = 180 + arg L` in degrees there (wrapped
//!   to `(-180, 180]`). With several crossings the smallest phase margin is reported.
//!
//! Every run first holds the loop at rest at the upright for [`MarginOptions::warm_up`] seconds,
//! so that the estimators' covariances settle (a disturbance observer's large initial gain would
//! otherwise make the first second of a high-gain loop a transient of a thousand times the
//! initial angle); the measurement starts after it. A stability run then sets the plant's angle
//! to [`MarginOptions::x1_start`] and is judged by [`Stability`]: it compares
//! the envelope (largest `|x1|`) over the last [`MarginOptions::window`] seconds against the one
//! over the window that starts after [`MarginOptions::transient`] seconds (not the first
//! instants, whose fast transient would hide a slowly growing mode); a run whose `|x1|` exceeds
//! [`MarginOptions::blow_up`] or turns non-finite is unstable at once.
//!
//! For a loop with a pure delay the phase margin predicts the delay margin,
//! `tau ~ PM (rad) / omega_c` ([`Margins::delay_from_phase`]): exact for whole periods, close for
//! fractional delays well below the Nyquist frequency.

use crate::baselines::{make_law, ControlLaw, ControllerKind, Measurement};
use crate::import::Fmu;
use crate::master::run::analytic_plant;
use crate::scenario::{Initial, Scenario, StartValue};
use anyhow::{bail, Context, Result};
use nalgebra::Complex;
use prnn_abc::plant::{AnalyticPlant, Plant};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::f64::consts::PI;
use std::time::Instant;

/// The settings of the margin measurements. The defaults keep a whole 13-controller table to
/// about 6 s on two cores (some 1,100 s of plant time per controller).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarginOptions {
    /// Time the loop runs at rest at the upright before a measurement starts, in s: the
    /// estimators' covariances settle (the disturbance observer's starts at `p0 = 100`, and its
    /// large initial gain makes the first second of a high-gain loop a huge transient).
    pub warm_up: f64,
    /// The pole angle the plant is set to at the end of the warm-up for a stability run, in rad
    /// (small: the loop is linear there).
    pub x1_start: f64,
    /// The force bound of the margin runs, in N: `u_min = -force_bound`, `u_max = force_bound`
    /// (far away, so that nothing clips).
    pub force_bound: f64,
    /// Length of one stability run, in s.
    pub run_time: f64,
    /// Time skipped before the early envelope window, in s (the fast transient).
    pub transient: f64,
    /// Length of both envelope windows, in s.
    pub window: f64,
    /// `|x1|` in rad above which a run is unstable at once (before the plant's nonlinearity
    /// matters, far above `x1_start`).
    pub blow_up: f64,
    /// Bisection on `ln k` stops when the bracket is narrower than this (relative tolerance of
    /// `k_low`, `k_high`).
    pub gain_tolerance: f64,
    /// `k_high` is searched up to this gain and `k_low` down to its inverse; beyond, the limit is
    /// reported as infinite (0).
    pub gain_limit: f64,
    /// Bisection on the delay stops when the bracket is narrower than this, in s.
    pub delay_tolerance: f64,
    /// The delay margin is searched up to this delay, in s; beyond, it is reported infinite.
    pub delay_limit: f64,
    /// Amplitude `A` of the injected sinusoid, in N.
    pub injection: f64,
    /// Time the injection runs before the DFT starts, in s (the loop's transient).
    pub settle: f64,
    /// Least length of the DFT, in s (rounded up to whole periods).
    pub dft_time: f64,
    /// Least number of whole periods in the DFT.
    pub min_periods: u32,
    /// Lowest frequency of the grid, in rad/s.
    pub omega_min: f64,
    /// Highest frequency of the grid, in rad/s (below the Nyquist frequency `pi / h`).
    pub omega_max: f64,
    /// Grid points per decade of frequency.
    pub points_per_decade: u32,
    /// Bisection on `ln omega` stops when the bracket is narrower than this (relative tolerance
    /// of the crossover frequency).
    pub frequency_tolerance: f64,
}

impl Default for MarginOptions {
    fn default() -> Self {
        Self {
            warm_up: 3.0,
            x1_start: 1e-6,
            force_bound: 1e6,
            run_time: 12.0,
            transient: 2.0,
            window: 1.0,
            blow_up: 0.05,
            gain_tolerance: 1e-4,
            gain_limit: 1e3,
            delay_tolerance: 1e-6,
            delay_limit: 1.0,
            injection: 1e-4,
            settle: 4.0,
            dft_time: 4.0,
            min_periods: 4,
            omega_min: 1.0,
            omega_max: 2500.0,
            points_per_decade: 8,
            frequency_tolerance: 1e-3,
        }
    }
}

/// The margins of one controller's loop (see the module's documentation for the method).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// The controller's name.
    pub controller: String,
    /// Lower gain limit (dimensionless): the loop is stable for `k_low < k < k_high` with
    /// `u_plant = k u_command`; 0 if it stays stable down to `1 / gain_limit`.
    pub k_low: f64,
    /// Upper gain limit (dimensionless); infinite if stable up to `gain_limit`.
    pub k_high: f64,
    /// Largest extra input delay in s for which the loop stays stable (infinite if stable up to
    /// `delay_limit`).
    pub delay_margin: f64,
    /// Phase margin in degrees, `180 + arg L` at the gain crossover (the smallest over all
    /// crossings found; NaN if `|L|` never crosses 1 on the grid).
    pub phase_margin: f64,
    /// Gain-crossover frequency `omega_c` in rad/s, where `|L| = 1` (of the crossing with the
    /// smallest phase margin).
    pub crossover: f64,
    /// The delay the phase margin predicts, `PM (rad) / omega_c` in s, the smallest over all
    /// crossings with a positive margin (NaN without one).
    pub delay_from_phase: f64,
    /// Every gain crossover found: (`omega` in rad/s, phase margin in degrees).
    pub crossings: Vec<(f64, f64)>,
    /// Plant time simulated for these figures (after each run's warm-up), in s.
    pub simulated_time: f64,
    /// Wall-clock time these figures took, in s.
    pub seconds: f64,
}

/// What is put between the controller's command and the plant's force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Perturbation {
    /// `u_plant = k u_command` (dimensionless `k`).
    Gain(f64),
    /// The command takes effect this many seconds late (whole periods plus a fraction).
    Delay(f64),
    /// `u_plant = u_command + amplitude sin(omega t_k)`, held over each step (`amplitude` in N,
    /// `omega` in rad/s).
    Injection {
        /// In N.
        amplitude: f64,
        /// In rad/s.
        omega: f64,
    },
}

/// What one margin run does after its warm-up (see [`run_loop`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopRun {
    /// Between the command and the plant.
    pub perturbation: Perturbation,
    /// The pole angle the plant is set to at the end of the warm-up, in rad.
    pub x1: f64,
    /// Communication periods after the warm-up.
    pub steps: u64,
}

/// One communication point of a margin run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSample {
    /// Time `t_k` in s since the end of the warm-up.
    pub t: f64,
    /// Pole angle at `t_k` in rad.
    pub x1: f64,
    /// The controller's command at `t_k` in N.
    pub u_command: f64,
    /// The force on the plant over `[t_k, t_k + h]` in N (its mean over the step with a
    /// fractional delay).
    pub u_plant: f64,
}

/// The verdict of one stability run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Largest `|x1|` over the last window divided by the largest over the early window (>= 1:
    /// growing; infinite for a run that blew up).
    pub growth: f64,
}

impl Stability {
    /// Whether the run decayed.
    pub fn stable(&self) -> bool {
        self.growth < 1.0
    }
}

/// `scenario` as the margin runs use it: the force bound widened to `+- bound` N, the plant at
/// rest at the upright, the stop time at `stop_time` s.
fn margin_scenario(scenario: &Scenario, bound: f64, stop_time: f64) -> Scenario {
    let mut s = scenario.clone();
    s.controller
        .insert("u_min".into(), StartValue::Real(-bound));
    s.controller.insert("u_max".into(), StartValue::Real(bound));
    s.initial = Initial::default();
    s.stop_time = stop_time;
    s
}

/// Runs the loop of `kind` (the PRNN-ABC variants need `fmu`) at the gains of `scenario` with
/// `run.perturbation`, the bound widened to `+- options.force_bound`: `options.warm_up` seconds
/// at rest at the upright (the gain and the delay act already, on zero signals), then the plant's
/// angle is set to `run.x1` rad and the injection, if any, starts; `run.steps` periods follow. `observe`
/// sees every point after the warm-up and ends the run by returning false.
pub fn run_loop(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
    run: LoopRun,
    observe: &mut dyn FnMut(&LoopSample) -> bool,
) -> Result<()> {
    let LoopRun {
        perturbation,
        x1,
        steps,
    } = run;
    let h = scenario.step_size;
    // Stop time one period past the last point the law sees.
    let warm = (options.warm_up / h).round() as u64;
    let sc = margin_scenario(scenario, options.force_bound, (warm + steps + 1) as f64 * h);
    let mut plant = analytic_plant(&sc);
    let wants_x2_dot = (kind.rls_mode().is_some() || kind.estimates_disturbance())
        && match sc.controller.get("acceleration_source") {
            Some(StartValue::Integer(1)) => true,
            Some(StartValue::Item(name)) => name == "measured",
            _ => false,
        };
    let measure = |plant: &AnalyticPlant, t: f64| Measurement {
        t,
        state: plant.state(),
        x2_dot: if wants_x2_dot { plant.x2_dot() } else { 0.0 },
        reference: sc.reference.at(t),
    };
    let mut law: Box<dyn ControlLaw + '_> = make_law(kind, fmu, &sc, &measure(&plant, 0.0))
        .with_context(|| format!("setting up {}", kind.name()))?;
    // The delay in whole periods and the fraction of a period, and the past commands
    // `u(k-n-1), ..., u(k-1)` (zero before the start).
    let (whole, fraction) = match perturbation {
        Perturbation::Delay(tau) => {
            if tau.is_nan() || tau < 0.0 {
                bail!("delay {tau} s: must be >= 0");
            }
            let periods = tau / h;
            let mut n = periods.floor();
            let mut f = periods - n;
            if f > 1.0 - 1e-12 {
                n += 1.0;
                f = 0.0;
            }
            (n as usize, f)
        }
        _ => (0, 0.0),
    };
    let mut past: VecDeque<f64> = std::iter::repeat_n(0.0, whole + 1).collect();
    for k in 0..warm + steps {
        let t = k as f64 * h;
        if k == warm {
            plant.state.x1 = x1;
        }
        let since = (k as f64 - warm as f64) * h;
        let m = measure(&plant, t);
        let u_command = law
            .control(&m)
            .with_context(|| format!("{} at t = {t} s", kind.name()))?
            .u;
        let u_plant = match perturbation {
            Perturbation::Gain(g) => {
                let u = g * u_command;
                plant.set_force(u);
                law.applied(u);
                plant.step(h);
                u
            }
            Perturbation::Injection { amplitude, omega } => {
                let w = if k >= warm {
                    amplitude * (omega * since).sin()
                } else {
                    0.0
                };
                let u = u_command + w;
                plant.set_force(u);
                law.applied(u);
                plant.step(h);
                u
            }
            Perturbation::Delay(_) => {
                past.push_back(u_command);
                let (old, new) = (past[0], past[1]);
                past.pop_front();
                let u = fraction * old + (1.0 - fraction) * new;
                law.applied(u);
                if fraction > 0.0 {
                    plant.set_force(old);
                    plant.step(fraction * h);
                    plant.set_force(new);
                    plant.step((1.0 - fraction) * h);
                } else {
                    plant.set_force(new);
                    plant.step(h);
                }
                u
            }
        };
        law.advance(t, h)
            .with_context(|| format!("{} at t = {t} s", kind.name()))?;
        if k >= warm
            && !observe(&LoopSample {
                t: since,
                x1: m.state.x1,
                u_command,
                u_plant,
            })
        {
            break;
        }
    }
    Ok(())
}

/// One stability run of `kind`'s loop with `perturbation` (see [`Stability`]): after the
/// warm-up, from `x1 = options.x1_start` over `options.run_time` seconds.
pub fn stability(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
    perturbation: Perturbation,
) -> Result<Stability> {
    let h = scenario.step_size;
    let steps = (options.run_time / h).round() as u64;
    let early_start = (options.transient / h).round() as u64;
    let window = ((options.window / h).round() as u64).max(1);
    if early_start + window > steps - window {
        bail!(
            "run_time {} s too short for transient {} s and two windows of {} s",
            options.run_time,
            options.transient,
            options.window
        );
    }
    let (mut early, mut late, mut blew_up) = (0.0f64, 0.0f64, false);
    let mut k = 0u64;
    run_loop(
        kind,
        fmu,
        scenario,
        options,
        LoopRun {
            perturbation,
            x1: options.x1_start,
            steps: steps + 1,
        },
        &mut |s| {
            let a = s.x1.abs();
            if !a.is_finite() || a > options.blow_up {
                blew_up = true;
                return false;
            }
            if k >= early_start && k < early_start + window {
                early = early.max(a);
            }
            if k > steps - window {
                late = late.max(a);
            }
            k += 1;
            true
        },
    )?;
    let growth = if blew_up {
        f64::INFINITY
    } else if late <= 1e-12 * options.x1_start {
        // Decayed to round-off.
        0.0
    } else {
        late / early
    };
    Ok(Stability { growth })
}

/// Bisection between a stable value `good` and an unstable `bad` of a parameter `p` (in the
/// variable `to(p)`, back by `from`) until `|to(bad) - to(good)| < tolerance`; returns the middle.
fn bisect(
    mut good: f64,
    mut bad: f64,
    tolerance: f64,
    to: impl Fn(f64) -> f64,
    from: impl Fn(f64) -> f64,
    stable: &mut dyn FnMut(f64) -> Result<bool>,
) -> Result<f64> {
    while (to(bad) - to(good)).abs() > tolerance {
        let mid = from(0.5 * (to(good) + to(bad)));
        if stable(mid)? {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(from(0.5 * (to(good) + to(bad))))
}

/// The gain margins `(k_low, k_high)` of `kind`'s loop; an error if the loop is unstable at
/// `k = 1`. Returns also the plant time simulated, in s.
pub fn gain_margins(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
) -> Result<(f64, f64, f64)> {
    let mut runs = 0u32;
    let mut stable = |k: f64| -> Result<bool> {
        runs += 1;
        Ok(stability(kind, fmu, scenario, options, Perturbation::Gain(k))?.stable())
    };
    if !stable(1.0)? {
        bail!("{}: the nominal loop is unstable", kind.name());
    }
    let mut limit = |factor: f64, beyond: f64| -> Result<f64> {
        let mut good = 1.0;
        loop {
            let k = good * factor;
            if k > options.gain_limit || k < 1.0 / options.gain_limit {
                return Ok(beyond);
            }
            if stable(k)? {
                good = k;
            } else {
                return bisect(
                    good,
                    k,
                    options.gain_tolerance,
                    f64::ln,
                    f64::exp,
                    &mut stable,
                );
            }
        }
    };
    let k_high = limit(2.0, f64::INFINITY)?;
    let k_low = limit(0.5, 0.0)?;
    Ok((k_low, k_high, f64::from(runs) * options.run_time))
}

/// The delay margin of `kind`'s loop in s (see [`Perturbation::Delay`]), and the plant time
/// simulated in s; an error if the loop is unstable without a delay.
pub fn delay_margin(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
) -> Result<(f64, f64)> {
    let mut runs = 0u32;
    let mut stable = |tau: f64| -> Result<bool> {
        runs += 1;
        Ok(stability(kind, fmu, scenario, options, Perturbation::Delay(tau))?.stable())
    };
    if !stable(0.0)? {
        bail!("{}: the nominal loop is unstable", kind.name());
    }
    let mut good = 0.0;
    let mut tau = 1e-3;
    let margin = loop {
        if tau > options.delay_limit {
            break f64::INFINITY;
        }
        if stable(tau)? {
            good = tau;
            tau *= 2.0;
        } else {
            break bisect(
                good,
                tau,
                options.delay_tolerance,
                |x| x,
                |x| x,
                &mut stable,
            )?;
        }
    };
    Ok((margin, f64::from(runs) * options.run_time))
}

/// The loop's frequency response at about `omega` rad/s: the frequency actually measured (moved
/// to a whole number of periods in whole samples) and `L = -U_command / U_plant` there, and the
/// plant time simulated in s.
pub fn frequency_response(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
    omega: f64,
) -> Result<(f64, Complex<f64>, f64)> {
    let h = scenario.step_size;
    let samples_per_period = 2.0 * PI / (omega * h);
    let periods = (options.dft_time / (samples_per_period * h))
        .ceil()
        .max(f64::from(options.min_periods));
    let n = (periods * samples_per_period).round() as u64;
    let omega = 2.0 * PI * periods / (n as f64 * h);
    let settle = (options.settle / h).round() as u64;
    let (mut u_command, mut u_plant) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
    let mut k = 0u64;
    run_loop(
        kind,
        fmu,
        scenario,
        options,
        LoopRun {
            perturbation: Perturbation::Injection {
                amplitude: options.injection,
                omega,
            },
            x1: 0.0,
            steps: settle + n,
        },
        &mut |s| {
            if k >= settle {
                let e = Complex::from_polar(1.0, -omega * s.t);
                u_command += e * s.u_command;
                u_plant += e * s.u_plant;
            }
            k += 1;
            true
        },
    )?;
    Ok((omega, -u_command / u_plant, (settle + n) as f64 * h))
}

/// `180 + arg L` in degrees, wrapped to `(-180, 180]`.
pub fn phase_margin_of(l: Complex<f64>) -> f64 {
    let pm = 180.0 + l.arg().to_degrees();
    if pm > 180.0 {
        pm - 360.0
    } else {
        pm
    }
}

/// The gain crossovers of `kind`'s loop: (`omega_c` rad/s, phase margin in degrees) for every
/// crossing of `|L| = 1` on the grid of `options`, refined by bisection; and the plant time
/// simulated in s.
pub fn crossovers(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
) -> Result<(Vec<(f64, f64)>, f64)> {
    let decades = (options.omega_max / options.omega_min).log10();
    let points = (decades * f64::from(options.points_per_decade)).ceil() as usize + 1;
    let grid: Vec<f64> = (0..points)
        .map(|i| options.omega_min * 10f64.powf(decades * i as f64 / (points - 1) as f64))
        .collect();
    let response: Vec<(f64, Complex<f64>, f64)> = grid
        .par_iter()
        .map(|&w| frequency_response(kind, fmu, scenario, options, w))
        .collect::<Result<_>>()?;
    let mut simulated: f64 = response.iter().map(|r| r.2).sum();
    let mut found = Vec::new();
    for pair in response.windows(2) {
        let (lo, hi) = (&pair[0], &pair[1]);
        let above = lo.1.norm() > 1.0;
        if above == (hi.1.norm() > 1.0) {
            continue;
        }
        // Bisection on the nominal frequencies; each is measured at the nearest frequency with
        // whole periods in whole samples (within 1 / (2 N) relative).
        let (mut a, mut b) = (lo.0, hi.0);
        while (b / a).ln() > options.frequency_tolerance {
            let mid = (a * b).sqrt();
            let r = frequency_response(kind, fmu, scenario, options, mid)?;
            simulated += r.2;
            if (r.1.norm() > 1.0) == above {
                a = mid;
            } else {
                b = mid;
            }
        }
        let last = frequency_response(kind, fmu, scenario, options, (a * b).sqrt())?;
        simulated += last.2;
        found.push((last.0, phase_margin_of(last.1)));
    }
    Ok((found, simulated))
}

/// The margins of `kind`'s loop at the gains of `scenario` (its `[controller]` start values,
/// `c1`, `c2`, and its `lqr_weights`; the bound is widened, see [`MarginOptions::force_bound`]).
/// The PRNN-ABC variants need `fmu`. The three measurements run in parallel.
pub fn margins(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
) -> Result<Margins> {
    let started = Instant::now();
    let ((gains, delay), crossings) = rayon::join(
        || {
            rayon::join(
                || gain_margins(kind, fmu, scenario, options),
                || delay_margin(kind, fmu, scenario, options),
            )
        },
        || crossovers(kind, fmu, scenario, options),
    );
    let (k_low, k_high, t_gain) = gains?;
    let (delay_margin, t_delay) = delay?;
    let (crossings, t_freq) = crossings?;
    let primary = crossings.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
    let delay_from_phase = crossings
        .iter()
        .filter(|c| c.1 > 0.0)
        .map(|c| c.1.to_radians() / c.0)
        .min_by(f64::total_cmp)
        .unwrap_or(f64::NAN);
    Ok(Margins {
        controller: kind.name().into(),
        k_low,
        k_high,
        delay_margin,
        phase_margin: primary.map_or(f64::NAN, |c| c.1),
        crossover: primary.map_or(f64::NAN, |c| c.0),
        delay_from_phase,
        crossings,
        simulated_time: t_gain + t_delay + t_freq,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The margins of every controller in `kinds` (in parallel), in that order. The PRNN-ABC
/// variants need `fmu`.
pub fn margins_of_all(
    kinds: &[ControllerKind],
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    options: &MarginOptions,
) -> Result<Vec<Margins>> {
    kinds
        .par_iter()
        .map(|&kind| margins(kind, fmu, scenario, options))
        .collect()
}

/// A Markdown table of `rows`: gain limits, gain margins in dB, delay margin, phase margin,
/// crossover frequency and the delay the phase margin predicts.
pub fn table(rows: &[Margins]) -> String {
    let mut out = String::from(
        "| controller | k_low | k_high | GM low (dB) | GM high (dB) | delay margin (ms) | PM (deg) | omega_c (rad/s) | PM/omega_c (ms) |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for m in rows {
        out += &format!(
            "| {} | {:.4} | {:.3} | {:.2} | {:.2} | {:.3} | {:.2} | {:.2} | {:.3} |\n",
            m.controller,
            m.k_low,
            m.k_high,
            20.0 * m.k_low.log10(),
            20.0 * m.k_high.log10(),
            1e3 * m.delay_margin,
            m.phase_margin,
            m.crossover,
            1e3 * m.delay_from_phase,
        );
    }
    out
}
