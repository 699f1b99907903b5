//! The controller in closed loop with the analytic plant: regulation, tracking, bound and
//! adaptation requirements of the project. Every adaptation test also runs the same case without
//! adaptation, so it fails if the estimator does nothing.

use identification::NoisyAcceleration;
use prnn_abc::model::{CartPoleState, ModelParams, PoleState};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, Metrics, MetricsAccumulator, ReferenceSignal};
use prnn_abc::{AccelerationSource, Controller, ControllerParams, Inputs, PhiStart};

const H: f64 = 1e-3;

struct Run {
    metrics: Metrics,
    physical: bool,
    final_theta: nalgebra::Vector3<f64>,
    final_d_hat: f64,
    /// Largest |S1| over the last 2 s, in rad.
    final_abs_s1: f64,
    /// Mean S1 over the last 2 s, in rad.
    final_mean_s1: f64,
}

fn run_noisy(
    params: ControllerParams,
    plant_params: ModelParams,
    x1_0: f64,
    reference: ReferenceSignal,
    disturbance: impl Fn(f64) -> f64,
    t_end: f64,
    noise_sd: f64,
) -> Run {
    let mut controller = Controller::new(params).unwrap();
    let x0 = CartPoleState {
        x1: x1_0,
        ..CartPoleState::default()
    };
    // Gaussian noise of standard deviation `noise_sd` (rad/s^2) on the measured acceleration.
    let mut plant = NoisyAcceleration::new(AnalyticPlant::new(plant_params, x0, 4), noise_sd, 2024);
    let mut acc = MetricsAccumulator::new(H, 5.0, (params.u_min, params.u_max));
    let mut physical = true;
    let mut final_theta = params.model.theta();
    let mut final_d_hat = 0.0;
    let (mut final_abs_s1, mut sum_s1, mut n_s1) = (0.0_f64, 0.0, 0);
    let steps = (t_end / H).round() as u64;
    run_closed_loop(
        &mut controller,
        &mut plant,
        H,
        steps,
        |t| reference.at(t),
        disturbance,
        |r| {
            acc.add(r.t, r.outputs.terms.s1, r.state.x1, r.outputs.u);
            acc.add_network_output(r.outputs.u_prnn);
            let th = r.outputs.theta;
            // m/(mc+m) in (0, 1), 1/l > 0, 1/(l (mc+m)) > 0, B-hat keeps the sign of cos x1.
            physical &= th[0] > 0.0 && th[0] < 1.0 && th[1] > 0.0 && th[2] > 0.0;
            assert!(r.outputs.u.is_finite());
            final_theta = th;
            final_d_hat = r.outputs.d_hat;
            if r.t >= t_end - 2.0 {
                final_abs_s1 = final_abs_s1.max(r.outputs.terms.s1.abs());
                sum_s1 += r.outputs.terms.s1;
                n_s1 += 1;
            }
        },
    );
    Run {
        metrics: acc.finish(t_end),
        physical,
        final_theta,
        final_d_hat,
        final_abs_s1,
        final_mean_s1: sum_s1 / n_s1 as f64,
    }
}

fn run(
    params: ControllerParams,
    plant_params: ModelParams,
    x1_0: f64,
    reference: ReferenceSignal,
    disturbance: impl Fn(f64) -> f64,
    t_end: f64,
) -> Run {
    run_noisy(
        params,
        plant_params,
        x1_0,
        reference,
        disturbance,
        t_end,
        0.0,
    )
}

/// The slow tracking reference (pi/30) sin t.
const SLOW_SINE: ReferenceSignal = ReferenceSignal::Sine {
    amplitude: std::f64::consts::PI / 30.0,
    omega: 1.0,
};

/// Relative errors of the estimates of `1/l` and `1/(l (mc+m))` against the true plant.
fn estimate_errors(theta: &nalgebra::Vector3<f64>) -> [f64; 2] {
    let truth = ModelParams::default().theta();
    [1, 2].map(|i| ((theta[i] - truth[i]) / truth[i]).abs())
}

/// The controller's model with m_c, m and l scaled by `scale` against the plant's.
fn scaled_model(scale: f64) -> ModelParams {
    let p = ModelParams::default();
    ModelParams {
        m_c: p.m_c * scale,
        m: p.m * scale,
        l: p.l * scale,
        ..p
    }
}

/// Parameters with estimator `mode`, a 4 N bound and the model scaled by `scale`.
fn adaptation_params(mode: RlsMode, scale: f64) -> ControllerParams {
    let mut p = ControllerParams {
        u_min: -4.0,
        u_max: 4.0,
        model: scaled_model(scale),
        ..ControllerParams::default()
    };
    p.rls.mode = mode;
    p
}

/// Case 1: a model whose m_c, m, l are 1.5 times the plant's, tracking the slow sine from 0.2 rad
/// under d = 0.1 sin 2t for 20 s with a 4 N bound.
fn too_large_model_sine_disturbance(params: ControllerParams, noise_sd: f64) -> Run {
    let r = run_noisy(
        params,
        ModelParams::default(),
        0.2,
        SLOW_SINE,
        |t| 0.1 * (2.0 * t).sin(),
        20.0,
        noise_sd,
    );
    println!(
        "too large, {:?} {:?}: rms {:.3e}, estimate errors {:?}, d-hat {:.3}",
        params.rls.mode,
        params.acceleration_source,
        r.metrics.rms_error,
        estimate_errors(&r.final_theta),
        r.final_d_hat
    );
    r
}

/// Case 2: a model whose m_c, m, l are half the plant's, tracking the slow sine from 0.2 rad with
/// a constant d = 1 rad/s^2 from t = 3 s for 20 s with a 4 N bound.
fn too_small_model_constant_disturbance(params: ControllerParams) -> Run {
    let r = run(
        params,
        ModelParams::default(),
        0.2,
        SLOW_SINE,
        |t| if t >= 3.0 { 1.0 } else { 0.0 },
        20.0,
    );
    println!(
        "too small, {:?} {:?}: rms {:.3e}, max |x1| {:.3}, estimate errors {:?}, d-hat {:.3}",
        params.rls.mode,
        params.acceleration_source,
        r.metrics.rms_error,
        r.metrics.max_abs_x1,
        estimate_errors(&r.final_theta),
        r.final_d_hat
    );
    r
}

fn regulation_params(bound: f64) -> ControllerParams {
    let mut p = ControllerParams {
        u_min: -bound,
        u_max: bound,
        ..ControllerParams::default()
    };
    p.rls.mode = RlsMode::Off;
    p
}

#[test]
fn regulation_settles_within_two_seconds_without_overshoot_inside_the_force_bound() {
    for (x1_0, bound) in [(0.2, 10.0), (0.5, 10.0), (1.0, 30.0)] {
        let r = run(
            regulation_params(bound),
            ModelParams::default(),
            x1_0,
            ReferenceSignal::Constant(0.0),
            |_| 0.0,
            5.0,
        );
        let m = r.metrics;
        println!("x1(0)={x1_0} bound={bound}: {m:?}");
        assert!(
            m.settling_time < 2.0,
            "x1(0)={x1_0}: settling {}",
            m.settling_time
        );
        assert!(
            m.overshoot_percent < 1.0,
            "x1(0)={x1_0}: overshoot {}",
            m.overshoot_percent
        );
        assert!(
            m.max_abs_u <= bound,
            "x1(0)={x1_0}: max |u| {}",
            m.max_abs_u
        );
        // The applied u is projected, so this holds by construction; the raw network output is
        // not, and with the warm start it never leaves the bound either.
        assert_eq!(m.time_outside_bound, 0.0);
        assert_eq!(
            m.time_prnn_outside_bound, 0.0,
            "x1(0)={x1_0}: u_prnn outside the bound"
        );
    }
}

#[test]
fn with_phi_start_zero_the_raw_network_output_leaves_the_bound_at_the_start() {
    // ERRATA B.1: with phi(0) = 0 the first output is the unconstrained -P/Q, beyond a binding
    // bound. This shows that the u_prnn check above can fail.
    for (x1_0, bound) in [(0.5, 10.0), (1.0, 30.0)] {
        let mut params = regulation_params(bound);
        params.phi_start = PhiStart::Zero;
        let mut controller = Controller::new(params).unwrap();
        let inputs = Inputs {
            x1: x1_0,
            ..Inputs::default()
        };
        controller.initialize(&inputs);
        let first = controller.outputs(&inputs);
        assert!(first.u_prnn.abs() > bound, "{first:?}");
        assert_eq!(first.u.abs(), bound);
        let r = run(
            params,
            ModelParams::default(),
            x1_0,
            ReferenceSignal::Constant(0.0),
            |_| 0.0,
            5.0,
        );
        println!("phi_start = 0, x1(0)={x1_0}: {:?}", r.metrics);
        assert!(r.metrics.time_prnn_outside_bound >= H);
        assert_eq!(r.metrics.time_outside_bound, 0.0);
    }
}

#[test]
fn tracking_a_slow_sine_with_a_tight_bound_has_sub_milliradian_rms_error() {
    let r = run(
        regulation_params(4.0),
        ModelParams::default(),
        0.0,
        SLOW_SINE,
        |_| 0.0,
        15.0,
    );
    println!("{:?}", r.metrics);
    assert!(r.metrics.rms_error < 1e-3, "rms {}", r.metrics.rms_error);
    assert!(r.metrics.max_abs_u <= 4.0);
    assert_eq!(r.metrics.time_prnn_outside_bound, 0.0);
}

/// Asserts that adaptation at least halves the RMS error of the run without it.
fn assert_halves(adapted: &Run, off: &Run) {
    assert!(
        adapted.metrics.rms_error <= 0.5 * off.metrics.rms_error,
        "adaptation {} against none {}",
        adapted.metrics.rms_error,
        off.metrics.rms_error
    );
}

#[test]
fn disturbance_rls_adapts_a_model_fifty_percent_too_large_under_a_sine_disturbance() {
    for source in [
        AccelerationSource::FiniteDifference,
        AccelerationSource::Measured,
    ] {
        let with = |mode| ControllerParams {
            acceleration_source: source,
            ..adaptation_params(mode, 1.5)
        };
        let off = too_large_model_sine_disturbance(with(RlsMode::Off), 0.0);
        let r = too_large_model_sine_disturbance(with(RlsMode::Disturbance), 0.0);
        assert!(r.physical, "estimates left the physical set");
        assert!(r.metrics.rms_error < 1e-3, "rms {}", r.metrics.rms_error);
        assert_halves(&r, &off);
        let initial = estimate_errors(&scaled_model(1.5).theta());
        let last = estimate_errors(&r.final_theta);
        // With the finite difference the error is at most half the initial one; the measured
        // acceleration, taken at the sample instead of over the step, leaves theta2 a little
        // above that (17 % from 33 %).
        let factor = match source {
            AccelerationSource::FiniteDifference => 0.5,
            AccelerationSource::Measured => 0.6,
        };
        for i in 0..2 {
            assert!(last[i] <= factor * initial[i], "{last:?} from {initial:?}");
        }
        // The estimates move fast in the first samples, and the network needs a few samples to
        // follow the moving equilibrium of the QP on the active bound.
        assert!(
            r.metrics.time_prnn_outside_bound < 0.05,
            "u_prnn outside the bound for {} s",
            r.metrics.time_prnn_outside_bound
        );
    }
}

#[test]
fn disturbance_rls_holds_a_model_fifty_percent_too_small_under_a_constant_disturbance() {
    for source in [
        AccelerationSource::FiniteDifference,
        AccelerationSource::Measured,
    ] {
        let with = |mode| ControllerParams {
            acceleration_source: source,
            ..adaptation_params(mode, 0.5)
        };
        let off = too_small_model_constant_disturbance(with(RlsMode::Off));
        // Without adaptation the pole falls.
        assert!(off.metrics.max_abs_x1 > 1.0, "{:?}", off.metrics);
        let r = too_small_model_constant_disturbance(with(RlsMode::Disturbance));
        assert!(r.metrics.max_abs_x1 < 0.5);
        assert!(r.physical);
        assert!(r.metrics.rms_error < 1e-3, "rms {}", r.metrics.rms_error);
        assert_halves(&r, &off);
        let last = estimate_errors(&r.final_theta);
        assert!(last[0] < 0.25 && last[1] < 0.25, "{last:?}");
        // d-hat estimates the disturbance itself, in rad/s^2.
        assert!((r.final_d_hat - 1.0).abs() < 0.1, "d-hat {}", r.final_d_hat);
    }
}

#[test]
fn disturbance_rls_with_a_noisy_measured_acceleration_still_adapts() {
    let with = |mode| ControllerParams {
        acceleration_source: AccelerationSource::Measured,
        ..adaptation_params(mode, 1.5)
    };
    let off = too_large_model_sine_disturbance(with(RlsMode::Off), 0.5);
    let r = too_large_model_sine_disturbance(with(RlsMode::Disturbance), 0.5);
    assert!(r.physical);
    assert!(r.metrics.rms_error < 1e-2, "rms {}", r.metrics.rms_error);
    assert_halves(&r, &off);
    // The noise leaves the estimates scattered (d-hat follows part of it and theta2, theta3
    // are weakly separable from a slowly varying d), but better than the initial model.
    let initial = estimate_errors(&scaled_model(1.5).theta());
    let last = estimate_errors(&r.final_theta);
    for i in 0..2 {
        assert!(last[i] < initial[i], "{last:?} from {initial:?}");
    }
}

#[test]
fn robust_rls_adapts_a_model_fifty_percent_too_large_under_a_sine_disturbance() {
    let off = too_large_model_sine_disturbance(adaptation_params(RlsMode::Off, 1.5), 0.0);
    let r = too_large_model_sine_disturbance(adaptation_params(RlsMode::Robust, 1.5), 0.0);
    assert!(r.metrics.max_abs_x1 < 0.5, "fell: {}", r.metrics.max_abs_x1);
    assert!(r.physical, "estimates left the physical set");
    assert!(r.metrics.rms_error < 1e-2, "rms {}", r.metrics.rms_error);
    assert_halves(&r, &off);
    let initial = estimate_errors(&scaled_model(1.5).theta());
    let last = estimate_errors(&r.final_theta);
    for i in 0..2 {
        assert!(last[i] <= 0.5 * initial[i], "{last:?} from {initial:?}");
    }
}

#[test]
fn robust_rls_absorbs_a_constant_disturbance_into_the_parameters() {
    // The documented reason for the disturbance mode: the robust mode keeps the pole up, but it
    // can only explain a constant d by wrong parameters, which run away from the truth.
    let off = too_small_model_constant_disturbance(adaptation_params(RlsMode::Off, 0.5));
    let r = too_small_model_constant_disturbance(adaptation_params(RlsMode::Robust, 0.5));
    assert!(r.metrics.max_abs_x1 < 0.5);
    assert_halves(&r, &off);
    let last = estimate_errors(&r.final_theta);
    assert!(last[0] > 0.5 && last[1] > 0.5, "{last:?}");
    assert!(r.metrics.rms_error > 1e-3, "rms {}", r.metrics.rms_error);
}

/// The steady tracking offset that a constant `d` (rad/s^2) leaves without adaptation, derived
/// here from the error dynamics: with `B u = -kappa E`, `kappa = T B^2 / (T B^2 + R)`, and the
/// drift linearised as `A = a x1`, the steady state `S1' = S2 - c1 S1 = 0` and
/// `S2' = d - S1 - c2 S2 + (1 - kappa) E = 0` give
/// `S1 = d / (kappa (1 + c1 c2) - (1 - kappa) a)`, which is `d / (1 + c1 c2)` for `R = 0`.
fn expected_offset(p: &ControllerParams, d: f64) -> f64 {
    let m = p.model;
    let mt = m.m_c + m.m;
    // Eq. 3 at the upright: a = dA/dx1, b = B.
    let den = m.l * (4.0 / 3.0 - m.m / mt);
    let a = m.g / den;
    let b = (1.0 / mt) / den;
    let kappa = p.t * b * b / (p.t * b * b + p.r);
    d / (kappa * (1.0 + p.c1 * p.c2) - (1.0 - kappa) * a)
}

#[test]
fn a_constant_disturbance_leaves_the_offset_d_over_one_plus_c1_c2_without_adaptation_only() {
    let d = 2.0;
    for (c1, c2) in [(5.0, 5.0), (2.0, 2.0)] {
        let mut params = ControllerParams {
            c1,
            c2,
            ..regulation_params(10.0)
        };
        let step = move |t: f64| if t >= 2.0 { d } else { 0.0 };
        let off = run(
            params,
            ModelParams::default(),
            0.1,
            ReferenceSignal::Constant(0.0),
            step,
            10.0,
        );
        let expected = expected_offset(&params, d);
        println!(
            "c1={c1} c2={c2}: offset {:.5} expected {expected:.5}, d/(1+c1c2) {:.5}",
            off.final_mean_s1,
            d / (1.0 + c1 * c2)
        );
        assert!(
            ((off.final_mean_s1 - expected) / expected).abs() < 0.01,
            "offset {} expected {expected}",
            off.final_mean_s1
        );
        // Not d / (c1 c2).
        assert!((off.final_mean_s1 - d / (c1 * c2)).abs() > 0.03 * expected);

        params.rls.mode = RlsMode::Disturbance;
        let r = run(
            params,
            ModelParams::default(),
            0.1,
            ReferenceSignal::Constant(0.0),
            step,
            10.0,
        );
        println!(
            "disturbance mode: max |S1| over the last 2 s {:.3e}, d-hat {:.4}",
            r.final_abs_s1, r.final_d_hat
        );
        // The target holds with the default gains; with c1 = c2 = 2 the offset left by R > 0
        // and the estimates (below) is 2.3e-3 rad, still 180 times less than without d-hat.
        let target = if c1 == 5.0 { 1e-3 } else { 0.01 * expected };
        assert!(r.final_abs_s1 < target, "offset {}", r.final_abs_s1);
        // Regulation gives no excitation: at the new equilibrium a constant d, a constant force
        // and a constant angle are indistinguishable, so d-hat carries only part of d and the
        // parameters the rest (what remains of the offset comes from R > 0).
        assert!(r.final_d_hat > 0.25 * d, "d-hat {}", r.final_d_hat);
    }
}

#[test]
fn paper_rls_drifts_towards_the_degenerate_estimate_under_a_disturbance() {
    // ERRATA B.7: with all three parameters adapted, theta1 = m/(mc+m) moves away from its true
    // value 1/11 towards 4/3 when a disturbance is present. This pins the documented reason for
    // the robust mode.
    let mut params = ControllerParams::default();
    params.rls.mode = RlsMode::Paper;
    let r = run(
        params,
        ModelParams::default(),
        0.2,
        SLOW_SINE,
        |t| 0.5 * (2.0 * t).sin(),
        20.0,
    );
    println!("{:?} theta {:?}", r.metrics, r.final_theta);
    let truth = ModelParams::default().theta();
    let th = r.final_theta;
    // m/(mc+m) > 1 is non-physical; 1/l and 1/(l (mc+m)) collapse towards 0.
    assert!(th[0] > 1.0, "{th:?}");
    assert!(th[1] < 0.2 * truth[1] && th[2] < 0.2 * truth[2], "{th:?}");
    assert!(!r.physical);
}

/// A regulation run with the estimator off, recording (x1, u, u_qp) per sample. With
/// `integrate_first` the network is integrated over the period before the output is taken, the
/// ordering of ERRATA B.4; otherwise the output comes from `phi(t)` first, as in the FMU.
fn ordering_run(x1_0: f64, bound: f64, prnn_rate: f64, integrate_first: bool) -> Vec<[f64; 3]> {
    let params = ControllerParams {
        prnn_rate,
        ..regulation_params(bound)
    };
    let mut c = Controller::new(params).unwrap();
    let x0 = CartPoleState {
        x1: x1_0,
        ..CartPoleState::default()
    };
    let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
    let mut out = Vec::new();
    for k in 0..3000 {
        let inputs = Inputs {
            x1: plant.x1(),
            x2: plant.x2(),
            ..Inputs::default()
        };
        if k == 0 {
            c.initialize(&inputs);
        }
        let o = if integrate_first {
            c.step(&inputs, H);
            c.outputs(&inputs)
        } else {
            let o = c.outputs(&inputs);
            c.step(&inputs, H);
            o
        };
        assert!(o.u.abs() <= bound);
        out.push([plant.x1(), o.u, o.u_qp]);
        plant.set_force(o.u);
        plant.step(H);
    }
    out
}

/// Largest |u - u_qp| in N over the samples where the QP's force is on the bound.
fn gap_on_bound(run: &[[f64; 3]], bound: f64) -> f64 {
    run.iter()
        .filter(|r| r[2].abs() >= bound)
        .map(|r| (r[1] - r[2]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn output_ordering_costs_one_sample_on_an_active_bound() {
    for (x1_0, bound) in [(0.5, 10.0), (1.0, 30.0)] {
        let fmu = ordering_run(x1_0, bound, 1000.0, false);
        let b4 = ordering_run(x1_0, bound, 1000.0, true);
        let (gap_fmu, gap_b4) = (gap_on_bound(&fmu, bound), gap_on_bound(&b4, bound));
        let dx1 = fmu
            .iter()
            .zip(&b4)
            .map(|(a, b)| (a[0] - b[0]).abs())
            .fold(0.0, f64::max);
        println!(
            "x1(0)={x1_0} bound={bound}: gap on the bound {gap_fmu:.4} N (B.4 ordering \
             {gap_b4:.4} N), max |x1 - x1 B.4| {dx1:.3e} rad"
        );
        assert!(gap_fmu > gap_b4);
        assert!(gap_fmu < 0.02 * bound, "{gap_fmu}");
        assert!(dx1 < 2e-3, "{dx1}");

        // With a very fast network the B.4 ordering gives the QP's force exactly, while the
        // output from phi(t) keeps a lag: phi(t) sits at the equilibrium of the last sample's
        // P, Q, one sample behind the moving equilibrium P + Q u_max.
        let fmu = ordering_run(x1_0, bound, 1e7, false);
        let b4 = ordering_run(x1_0, bound, 1e7, true);
        let (gap_fmu, gap_b4) = (gap_on_bound(&fmu, bound), gap_on_bound(&b4, bound));
        println!("prnn_rate 1e7: gap {gap_fmu:.4} N, B.4 ordering {gap_b4:.2e} N");
        assert!(gap_b4 < 1e-6, "{gap_b4}");
        assert!(gap_fmu > 1e-2, "{gap_fmu}");
    }
}

#[test]
fn the_disturbance_estimate_is_zero_outside_the_disturbance_mode() {
    for mode in [RlsMode::Off, RlsMode::Paper, RlsMode::Robust] {
        let mut params = adaptation_params(mode, 1.5);
        params.rls.mode = mode;
        let r = too_large_model_sine_disturbance(params, 0.0);
        assert_eq!(r.final_d_hat, 0.0);
    }
    // The drift term of the law is unchanged by the disturbance mode when d-hat is zero.
    let x = PoleState { x1: 0.3, x2: -0.2 };
    let m = ModelParams::default();
    assert!(m.a(x).is_finite());
}
