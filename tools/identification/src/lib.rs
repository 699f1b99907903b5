//! The estimator's studies on the prnn-abc controller (std; the law crate `prnn-abc` stays
//! `no_std` without them): the closed-loop cases that measure what an estimator identifies, on
//! any [`Plant`] (a step of the disturbance without excitation, sensor noise, a model half or
//! one and a half times the plant's), the seeded draws of the estimator's robustness sweep
//! ([`SweepDraw`], run by `prnn-cosim estimator-sweep`), a plant with a noisy acceleration
//! sensor ([`NoisyAcceleration`]), and the open-loop replay of a recorded loop ([`replay`]).
//! This crate's tests run the cases on the analytic plant, the rapier plant's tests on the
//! rigid-body one, and the estimator table of docs/estimator.md comes from them.
//!
//! Every case starts the controller's model from the plant's parameters scaled by
//! [`EstimatorCase::model_scale`]; the plant is always the default one ([`ModelParams`]
//! defaults). Estimate errors are relative to the plant's `theta2 = 1/l` and
//! `theta3 = 1/(l (m_c + m))`.
#![warn(missing_docs)]

pub mod replay;

use prnn_abc::backstepping::Reference;
use prnn_abc::controller::ControllerParams;
use prnn_abc::math;
use prnn_abc::model::{CartPoleState, ModelParams, Theta};
use prnn_abc::observer::AccelerationSource;
use prnn_abc::plant::Plant;
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, MetricsAccumulator, Record, ReferenceSignal};
use prnn_abc::Controller;

/// Control period of every case in s.
pub const STEP: f64 = 1e-3;

/// The slow tracking reference of the adaptation cases, `(pi/30) sin t` (rad).
pub const SLOW_SINE: ReferenceSignal = ReferenceSignal::Sine {
    amplitude: core::f64::consts::PI / 30.0,
    omega: 1.0,
};

/// One closed-loop case of the estimator's targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimatorCase {
    /// Upright hold from 0.1 rad with the exact model, a 10 N bound and a 2 rad/s^2 step of `d`
    /// at 2 s, 10 s (the scenario `step-disturbance-adaptive`): no excitation after the step.
    StepDisturbance,
    /// Tracking [`SLOW_SINE`] from 0.2 rad with the exact model, a 4 N bound and
    /// `d = 0.1 sin 2t`, the estimator fed the measured acceleration with Gaussian noise of
    /// 0.5 rad/s^2 (and told so: `rls_noise = 0.5`), 20 s.
    NoisyExactModel,
    /// Tracking [`SLOW_SINE`] from 0.2 rad with m_c, m and l of the model half the plant's, a
    /// 4 N bound and a constant `d = 1` rad/s^2 from 3 s, 20 s.
    SmallModelStep,
    /// Tracking [`SLOW_SINE`] from 0.2 rad with m_c, m and l of the model 1.5 times the plant's,
    /// a 4 N bound and `d = 0.1 sin 2t`, 20 s.
    LargeModelSine,
    /// [`EstimatorCase::LargeModelSine`] with the measured acceleration and its noise of
    /// [`EstimatorCase::NoisyExactModel`].
    LargeModelNoisy,
}

impl EstimatorCase {
    /// Every case, in the order of the table of docs/estimator.md.
    pub const ALL: [Self; 5] = [
        Self::StepDisturbance,
        Self::NoisyExactModel,
        Self::SmallModelStep,
        Self::LargeModelSine,
        Self::LargeModelNoisy,
    ];

    /// A short name for tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::StepDisturbance => "step disturbance, exact model",
            Self::NoisyExactModel => "exact model, noisy acceleration",
            Self::SmallModelStep => "model 0.5x, d = 1 from 3 s",
            Self::LargeModelSine => "model 1.5x, d = 0.1 sin 2t",
            Self::LargeModelNoisy => "model 1.5x, noisy acceleration",
        }
    }

    /// The factor of the controller's m_c, m and l against the plant's.
    pub fn model_scale(self) -> f64 {
        match self {
            Self::StepDisturbance | Self::NoisyExactModel => 1.0,
            Self::SmallModelStep => 0.5,
            Self::LargeModelSine | Self::LargeModelNoisy => 1.5,
        }
    }

    /// Standard deviation of the noise on the measured acceleration in rad/s^2 (0: none).
    pub fn noise(self) -> f64 {
        match self {
            Self::NoisyExactModel | Self::LargeModelNoisy => 0.5,
            _ => 0.0,
        }
    }

    /// The time of the disturbance's step in s, if it has one.
    pub fn step_time(self) -> Option<f64> {
        match self {
            Self::StepDisturbance => Some(2.0),
            Self::SmallModelStep => Some(3.0),
            _ => None,
        }
    }

    /// The disturbance `d(t)` in rad/s^2 at time `t` in s.
    pub fn disturbance(self, t: f64) -> f64 {
        match self {
            Self::StepDisturbance => {
                if t >= 2.0 {
                    2.0
                } else {
                    0.0
                }
            }
            Self::SmallModelStep => {
                if t >= 3.0 {
                    1.0
                } else {
                    0.0
                }
            }
            _ => 0.1 * math::sin(2.0 * t),
        }
    }

    /// The reference.
    pub fn reference(self) -> ReferenceSignal {
        match self {
            Self::StepDisturbance => ReferenceSignal::Constant(0.0),
            _ => SLOW_SINE,
        }
    }

    /// The plant's initial state.
    pub fn initial_state(self) -> CartPoleState {
        CartPoleState {
            x1: match self {
                Self::StepDisturbance => 0.1,
                _ => 0.2,
            },
            ..CartPoleState::default()
        }
    }

    /// Length of the run in s.
    pub fn stop_time(self) -> f64 {
        match self {
            Self::StepDisturbance => 10.0,
            _ => 20.0,
        }
    }

    /// The controller's parameters for estimator `mode`: the scaled model, the case's bound, and
    /// for the noisy cases the measured acceleration and `rls_noise` set to the noise.
    pub fn params(self, mode: RlsMode) -> ControllerParams {
        let plant = ModelParams::default();
        let k = self.model_scale();
        let bound = match self {
            Self::StepDisturbance => 10.0,
            _ => 4.0,
        };
        let mut p = ControllerParams {
            u_min: -bound,
            u_max: bound,
            model: ModelParams {
                m_c: plant.m_c * k,
                m: plant.m * k,
                l: plant.l * k,
                ..plant
            },
            ..ControllerParams::default()
        };
        p.rls.mode = mode;
        if self.noise() > 0.0 {
            p.acceleration_source = AccelerationSource::Measured;
            p.rls.noise = self.noise();
        }
        p
    }
}

/// The SplitMix64 generator (Steele, Lea and Flood, OOPSLA 2014): uniform doubles in (0, 1).
#[derive(Debug, Clone, Copy)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// A plant whose measured acceleration carries Gaussian noise of standard deviation `sd`
/// (rad/s^2), a new draw after every step, from a fixed-seed SplitMix64 generator and the
/// Box-Muller transform.
#[derive(Debug, Clone)]
pub struct NoisyAcceleration<P> {
    /// The plant.
    pub plant: P,
    /// Standard deviation in rad/s^2.
    pub sd: f64,
    generator: SplitMix64,
    noise: f64,
}

impl<P: Plant> NoisyAcceleration<P> {
    /// `plant` with noise `sd` (rad/s^2) from generator seed `seed`.
    pub fn new(plant: P, sd: f64, seed: u64) -> Self {
        let mut s = Self {
            plant,
            sd,
            generator: SplitMix64(seed),
            noise: 0.0,
        };
        s.draw();
        s
    }

    fn draw(&mut self) {
        let (a, b) = (self.generator.next(), self.generator.next());
        self.noise =
            self.sd * math::sqrt(-2.0 * math::ln(a)) * math::cos(core::f64::consts::TAU * b);
    }
}

impl<P: Plant> Plant for NoisyAcceleration<P> {
    fn set_force(&mut self, u: f64) {
        self.plant.set_force(u);
    }
    fn set_disturbance(&mut self, d: f64) {
        self.plant.set_disturbance(d);
    }
    fn step(&mut self, h: f64) {
        self.plant.step(h);
        self.draw();
    }
    fn x1(&self) -> f64 {
        self.plant.x1()
    }
    fn x2(&self) -> f64 {
        self.plant.x2()
    }
    fn x2_dot(&self) -> f64 {
        self.plant.x2_dot() + self.noise
    }
    fn cart_position(&self) -> f64 {
        self.plant.cart_position()
    }
    fn cart_velocity(&self) -> f64 {
        self.plant.cart_velocity()
    }
}

/// The figures of one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseRun {
    /// RMS of `x1 - x1d` after 5 s in rad.
    pub rms_error: f64,
    /// Relative errors of `theta2`, `theta3` at the end.
    pub final_errors: [f64; 2],
    /// The largest relative error of `theta2` or `theta3` from the disturbance's step on (from
    /// the start for a case without a step).
    pub worst_error_after_step: f64,
    /// Largest `|S1|` over the last 2 s in rad: the steady offset.
    pub steady_offset: f64,
    /// The law's disturbance estimate at the end in rad/s^2.
    pub d_hat: f64,
    /// Largest `|x1|` in rad (above pi/2 the pole has fallen).
    pub max_abs_x1: f64,
    /// Whether every estimate stayed physical (`0 < theta1 < 1`, `theta2, theta3 > 0`).
    pub physical: bool,
    /// The time in s from which on both estimate errors stay below 5 % (0 if they always were,
    /// infinite if they end above it).
    pub within_five_percent_from: f64,
}

impl CaseRun {
    /// The larger of the two final estimate errors.
    pub fn final_error(&self) -> f64 {
        self.final_errors[0].max(self.final_errors[1])
    }
}

/// Runs `case` with the controller's `params` on `plant`, which must start at
/// [`EstimatorCase::initial_state`] with the default parameters (pass
/// [`EstimatorCase::params`] for the case's own settings).
pub fn run_case(case: EstimatorCase, params: ControllerParams, plant: &mut dyn Plant) -> CaseRun {
    run_case_observed(case, params, plant, &mut |_| {})
}

/// [`run_case`], with `observe` seeing every communication point of the closed loop (the
/// controller's inputs as it received them, its outputs, the plant's state).
pub fn run_case_observed(
    case: EstimatorCase,
    params: ControllerParams,
    plant: &mut dyn Plant,
    observe: &mut dyn FnMut(&Record),
) -> CaseRun {
    let spec = Spec {
        reference: case.reference(),
        disturbance: &|t| case.disturbance(t),
        noise: case.noise(),
        stop_time: case.stop_time(),
        noise_seed: 2024,
        step_time: case.step_time().unwrap_or(0.0),
    };
    run_spec(&spec, params, plant, observe)
}

/// What a closed-loop run of an estimator needs beyond the controller's parameters.
struct Spec<'a> {
    reference: ReferenceSignal,
    disturbance: &'a dyn Fn(f64) -> f64,
    noise: f64,
    noise_seed: u64,
    stop_time: f64,
    step_time: f64,
}

fn run_spec(
    spec: &Spec<'_>,
    params: ControllerParams,
    plant: &mut dyn Plant,
    observe: &mut dyn FnMut(&Record),
) -> CaseRun {
    let mut controller = Controller::new(params).expect("the case's parameters are valid");
    let truth = ModelParams::default().theta();
    let relative = |th: &Theta, i: usize| ((th[i] - truth[i]) / truth[i]).abs();
    let t_end = spec.stop_time;
    let mut acc = MetricsAccumulator::new(STEP, 5.0, (params.u_min, params.u_max));
    let mut run = CaseRun {
        rms_error: 0.0,
        final_errors: [0.0; 2],
        worst_error_after_step: 0.0,
        steady_offset: 0.0,
        d_hat: 0.0,
        max_abs_x1: 0.0,
        physical: true,
        within_five_percent_from: 0.0,
    };
    let reference = spec.reference;
    let mut noisy = NoisyAcceleration::new(PlantRef(plant), spec.noise, spec.noise_seed);
    run_closed_loop(
        &mut controller,
        &mut noisy,
        STEP,
        (t_end / STEP + 0.5) as u64,
        |t| -> Reference { reference.at(t) },
        spec.disturbance,
        |r| {
            observe(r);
            acc.add(r.t, r.outputs.terms.s1, r.state.x1, r.outputs.u);
            let th = r.outputs.theta;
            run.physical &= th[0] > 0.0 && th[0] < 1.0 && th[1] > 0.0 && th[2] > 0.0;
            run.final_errors = [relative(&th, 1), relative(&th, 2)];
            if run.final_errors[0] >= 0.05 || run.final_errors[1] >= 0.05 {
                run.within_five_percent_from = r.t + STEP;
            }
            if r.t >= spec.step_time {
                run.worst_error_after_step = run
                    .worst_error_after_step
                    .max(run.final_errors[0])
                    .max(run.final_errors[1]);
            }
            if r.t >= t_end - 2.0 {
                run.steady_offset = run.steady_offset.max(r.outputs.terms.s1.abs());
            }
            run.d_hat = r.outputs.d_hat;
        },
    );
    let metrics = acc.finish(t_end);
    run.rms_error = metrics.rms_error;
    run.max_abs_x1 = metrics.max_abs_x1;
    if run.within_five_percent_from > t_end {
        run.within_five_percent_from = f64::INFINITY;
    }
    run
}

/// The disturbance of a [`SweepDraw`], in rad/s^2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DrawnDisturbance {
    /// `d = 0`.
    None,
    /// A constant `d` from the start.
    Constant(f64),
    /// `d` steps from 0 to `value` at `time` (s).
    Step {
        /// Time of the step in s.
        time: f64,
        /// The value after the step in rad/s^2.
        value: f64,
    },
    /// `d = amplitude sin(omega t)`.
    Sine {
        /// Amplitude in rad/s^2.
        amplitude: f64,
        /// Angular frequency in rad/s.
        omega: f64,
    },
}

impl DrawnDisturbance {
    /// The disturbance at time `t` in s.
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Self::None => 0.0,
            Self::Constant(v) => v,
            Self::Step { time, value } => {
                if t >= time {
                    value
                } else {
                    0.0
                }
            }
            Self::Sine { amplitude, omega } => amplitude * math::sin(omega * t),
        }
    }

    /// The kind's name: none, constant, step or sine.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Constant(_) => "constant",
            Self::Step { .. } => "step",
            Self::Sine { .. } => "sine",
        }
    }
}

/// One draw of the estimator's robustness sweep: the controller's m_c, m and l each
/// `(1 + e)` times the plant's with `e` uniform in [-0.5, 0.5] on its own (so m/(m_c+m), which
/// the estimators hold, is wrong too); a disturbance of one of four kinds with equal
/// probability (none; constant, uniform in [-2, 2] rad/s^2; a step of that size at a time
/// uniform in [2, 15] s; a sine of amplitude uniform in [0, A] rad/s^2, `A` the sweep's
/// setting, and angular frequency in [0.5, 5] rad/s); in half the draws noise on the measured acceleration with a standard
/// deviation uniform in [0.1, 0.5] rad/s^2, which the estimator uses and is told
/// (`rls_noise`), in the others the finite difference; an initial angle uniform in
/// [-0.3, 0.3] rad; tracking [`SLOW_SINE`] with a 10 N bound for 20 s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepDraw {
    /// The relative errors `e` of the controller's m_c, m and l.
    pub model_errors: [f64; 3],
    /// The disturbance.
    pub disturbance: DrawnDisturbance,
    /// Standard deviation of the measured acceleration's noise in rad/s^2 (0: the finite
    /// difference, no noise).
    pub noise: f64,
    /// Initial angle in rad.
    pub x1: f64,
    /// Seed of the noise generator.
    pub noise_seed: u64,
}

/// Length of a sweep run in s.
pub const SWEEP_STOP_TIME: f64 = 20.0;

impl SweepDraw {
    /// Draw `index` of the sweep with `seed` (a SplitMix64 stream per draw, so any draw can be
    /// rerun alone), with sine disturbances of amplitude up to `sine_amplitude` rad/s^2.
    pub fn new(seed: u64, index: u64, sine_amplitude: f64) -> Self {
        let mut g = SplitMix64(seed ^ index.wrapping_mul(0xd1b5_4a32_d192_ed03));
        let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * g.next();
        let model_errors = [uniform(-0.5, 0.5), uniform(-0.5, 0.5), uniform(-0.5, 0.5)];
        let kind = uniform(0.0, 4.0);
        let size = uniform(-2.0, 2.0);
        let time = uniform(2.0, 15.0);
        let amplitude = uniform(0.0, sine_amplitude);
        let omega = uniform(0.5, 5.0);
        let disturbance = match kind as u32 {
            0 => DrawnDisturbance::None,
            1 => DrawnDisturbance::Constant(size),
            2 => DrawnDisturbance::Step { time, value: size },
            _ => DrawnDisturbance::Sine { amplitude, omega },
        };
        let noisy = uniform(0.0, 1.0) < 0.5;
        let noise = uniform(0.1, 0.5);
        let x1 = uniform(-0.3, 0.3);
        Self {
            model_errors,
            disturbance,
            noise: if noisy { noise } else { 0.0 },
            x1,
            noise_seed: seed.wrapping_add(index),
        }
    }

    /// The plant's initial state.
    pub fn initial_state(&self) -> CartPoleState {
        CartPoleState {
            x1: self.x1,
            ..CartPoleState::default()
        }
    }

    /// The controller's parameters with estimator `mode`.
    pub fn params(&self, mode: RlsMode) -> ControllerParams {
        let plant = ModelParams::default();
        let [e_mc, e_m, e_l] = self.model_errors;
        let mut p = ControllerParams {
            u_min: -10.0,
            u_max: 10.0,
            model: ModelParams {
                m_c: plant.m_c * (1.0 + e_mc),
                m: plant.m * (1.0 + e_m),
                l: plant.l * (1.0 + e_l),
                ..plant
            },
            ..ControllerParams::default()
        };
        p.rls.mode = mode;
        if self.noise > 0.0 {
            p.acceleration_source = AccelerationSource::Measured;
            p.rls.noise = self.noise;
        }
        p
    }

    /// The relative errors of the prior (the controller's model) in `theta2`, `theta3`.
    pub fn prior_errors(&self) -> [f64; 2] {
        let truth = ModelParams::default().theta();
        let prior = self.params(RlsMode::Off).model.theta();
        [1, 2].map(|i| ((prior[i] - truth[i]) / truth[i]).abs())
    }
}

/// One run of a [`SweepDraw`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawRun {
    /// The figures of the run.
    pub run: CaseRun,
    /// The relative errors of the prior in `theta2`, `theta3`.
    pub prior_errors: [f64; 2],
}

impl DrawRun {
    /// Whether the pole fell (|x1| reached pi/2).
    pub fn fell(&self) -> bool {
        self.run.max_abs_x1 >= core::f64::consts::FRAC_PI_2
    }

    /// Whether the final estimates are closer to the truth than the prior: the Euclidean norm
    /// of the relative errors of `theta2`, `theta3`, and the pole up.
    pub fn closer_than_prior(&self) -> bool {
        let norm = |e: [f64; 2]| math::sqrt(e[0] * e[0] + e[1] * e[1]);
        !self.fell() && norm(self.run.final_errors) < norm(self.prior_errors)
    }
}

/// Runs `draw` with the controller's `params` on `plant`, which must start at
/// [`SweepDraw::initial_state`] with the default parameters (pass [`SweepDraw::params`] for the
/// draw's own settings).
pub fn run_draw(draw: &SweepDraw, params: ControllerParams, plant: &mut dyn Plant) -> DrawRun {
    let spec = Spec {
        reference: SLOW_SINE,
        disturbance: &|t| draw.disturbance.at(t),
        noise: draw.noise,
        stop_time: SWEEP_STOP_TIME,
        noise_seed: draw.noise_seed,
        step_time: match draw.disturbance {
            DrawnDisturbance::Step { time, .. } => time,
            _ => 0.0,
        },
    };
    DrawRun {
        run: run_spec(&spec, params, plant, &mut |_| {}),
        prior_errors: draw.prior_errors(),
    }
}

/// A borrowed plant as a [`Plant`], so that [`NoisyAcceleration`] can wrap the caller's.
struct PlantRef<'a>(&'a mut dyn Plant);

impl Plant for PlantRef<'_> {
    fn set_force(&mut self, u: f64) {
        self.0.set_force(u);
    }
    fn set_disturbance(&mut self, d: f64) {
        self.0.set_disturbance(d);
    }
    fn step(&mut self, h: f64) {
        self.0.step(h);
    }
    fn x1(&self) -> f64 {
        self.0.x1()
    }
    fn x2(&self) -> f64 {
        self.0.x2()
    }
    fn x2_dot(&self) -> f64 {
        self.0.x2_dot()
    }
    fn cart_position(&self) -> f64 {
        self.0.cart_position()
    }
    fn cart_velocity(&self) -> f64 {
        self.0.cart_velocity()
    }
}
