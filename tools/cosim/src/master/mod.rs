//! The co-simulation master's one closed loop: a controller behind [`ControlLaw`] (the
//! controller FMU, a PRNN-ABC variant through it, or a baseline) with a [`Plant`], used by
//! `run`, `demo`, `sweep` and `report` alike ([`ClosedLoop`], [`simulate`]).
//!
//! Lifecycle, as the loop drives it: the controller's start values are decoded once by the
//! FMU's variable table ([`Controller::params`]), the first measurement is taken and the law set
//! up with it (an FMU is instantiated, its start values set, its inputs set to the first
//! measurement and its initialization ended); then at each communication point `t = k h`
//! (integer step count `k`, the conversion to seconds is the only rounding) the law sees the
//! plant through the sensor, its command is held on the plant over `[t, t + h]`, the plant steps,
//! then the law advances over the same step. An error from the controller stops the run and is
//! returned with its message. With a scenario's [`MeasurementSpec`] the controller sees the
//! plant's state through a sensor (noise, a delay of whole steps); the figures are always those
//! of the true state.
//!
//! Every law is told the force held on the plant over each step ([`ControlLaw::applied`]): a
//! PRNN-ABC controller whose start values set `force_source = input` passes it to the FMU's
//! input `u_applied` at the next point (exact, never through the sensor; 0 N at the first point;
//! see [`crate::baselines::SlaveLaw`]). That force is the FMU's own `u` of the previous point,
//! so the run is bit-identical to the one with `force_source = command`.

pub mod evaluate;
pub mod open_loop;
pub mod output;
pub mod run;
pub mod ssp;
pub mod unmodelled;

pub use crate::baselines::ControllerPorts;
use crate::baselines::{make_controller, Command, ControlLaw, Controller, Measurement};
pub use crate::import::Slave;
use crate::master::unmodelled::{analytic_plant, make_plant};
use crate::scenario::{MeasurementSpec, PlantKind, Scenario};
use anyhow::{Context, Result};
use prnn_abc::backstepping::Reference;
use prnn_abc::controller::AccelerationSource;
use prnn_abc::model::CartPoleState;
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::sim::{Metrics, MetricsAccumulator};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};

/// The pole counts as fallen once `|x1|` reaches this angle, in rad (horizontal).
pub const FALL_ANGLE: f64 = std::f64::consts::FRAC_PI_2;
/// Half-width of the band `|x1 - x1d|` in which the pole counts as balanced, in rad.
pub const BALANCE_BAND: f64 = 0.02;
/// A raw command counts as outside the bound when it exceeds it by more than this, in N (the
/// MPC's interior-point solution meets the bound to solver precision only).
pub const BOUND_TOLERANCE: f64 = 1e-6;

/// The figures of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Whether `|x1|` reached [`FALL_ANGLE`] (or the state became non-finite).
    pub fell: bool,
    /// 2 % settling time of `x1 - x1d` in s (relative to the initial error; infinite if it
    /// never settles or the pole fell, NaN for a zero initial error).
    pub settling_time: f64,
    /// Overshoot past the reference in % of the initial error.
    pub overshoot_percent: f64,
    /// Largest applied `|u|` in N.
    pub max_abs_u: f64,
    /// Time in s during which the raw command (before any clipping) lay outside the bound by
    /// more than [`BOUND_TOLERANCE`].
    pub time_outside_bound: f64,
    /// RMS of `x1 - x1d` after 5 s in rad (NaN if the run ended before).
    pub rms_error_after_5s: f64,
    /// Integral of the applied `u^2` in N^2 s.
    pub integral_u2: f64,
    /// Largest `|x1|` in rad.
    pub max_abs_x1: f64,
    /// First time in s after which `|x1 - x1d|` stays within [`BALANCE_BAND`] (infinite if
    /// never, or if the pole fell).
    pub balance_time: f64,
    /// Control periods simulated.
    pub periods: u64,
}

/// One communication point, for recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a> {
    /// Time in s.
    pub t: f64,
    /// The reference at `t`.
    pub reference: Reference,
    /// The plant's state at `t`.
    pub state: CartPoleState,
    /// The disturbance over the next step in rad/s^2.
    pub disturbance: f64,
    /// The controller's command.
    pub command: Command,
    /// The outputs the run records, in the order of [`ClosedLoop::output_names`]: the
    /// command's `u` and `u_raw`, or the FMU's outputs when it records them all.
    pub outputs: &'a [f64],
}

/// What the controller sees of the plant: the measurement `delay` steps old, with white Gaussian
/// noise on the state and the acceleration (the reference and the time are exact).
struct Sensor {
    spec: MeasurementSpec,
    rng: ChaCha8Rng,
    /// The last `delay + 1` exact measurements, oldest first.
    queue: VecDeque<Measurement>,
}

impl Sensor {
    fn new(spec: &MeasurementSpec) -> Self {
        Self {
            spec: *spec,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            queue: VecDeque::new(),
        }
    }

    /// The measurement the controller gets at the point whose exact measurement is `m`.
    fn read(&mut self, m: Measurement) -> Measurement {
        if self.spec.is_exact() {
            return m;
        }
        self.queue.push_back(m);
        // Until `delay` steps have passed the controller sees the first measurement.
        while self.queue.len() > self.spec.delay as usize + 1 {
            self.queue.pop_front();
        }
        let old = self.queue[0];
        let mut noise = |sd: f64| {
            if sd == 0.0 {
                0.0
            } else {
                sd * self.rng.sample::<f64, _>(StandardNormal)
            }
        };
        let mut seen = old;
        seen.state.x1 += noise(self.spec.noise_x1);
        seen.state.x2 += noise(self.spec.noise_x2);
        seen.x2_dot += noise(self.spec.noise_x2_dot);
        seen.t = m.t;
        seen.reference = m.reference;
        seen
    }
}

/// The plant of a [`ClosedLoop`]: the analytic plant by value, so that two loops can step theirs
/// together ([`crate::master::evaluate::evaluate_pair`]), any other (also the analytic plant with
/// unmodelled dynamics) behind the [`Plant`] interface, owned or borrowed (a plant FMU whose
/// error the caller reads after the run).
pub enum LoopPlant<'a> {
    /// The analytic model (RK4).
    Analytic(AnalyticPlant),
    /// Any other plant.
    Other(Box<dyn Plant + 'a>),
    /// A plant the caller keeps.
    Borrowed(&'a mut dyn Plant),
}

impl LoopPlant<'_> {
    /// The plant of `kind` for `scenario` ([`make_plant`]); the analytic plant by value unless it
    /// has unmodelled dynamics ([`crate::master::unmodelled::UnmodelledPlant`], stepped on its own).
    pub fn new(scenario: &Scenario, kind: PlantKind) -> Result<Self> {
        Ok(match kind {
            PlantKind::Analytic if !scenario.plant.has_unmodelled_dynamics() => {
                Self::Analytic(analytic_plant(scenario))
            }
            _ => Self::Other(make_plant(scenario, kind)?),
        })
    }

    /// The plant.
    pub fn get(&self) -> &dyn Plant {
        match self {
            Self::Analytic(p) => p,
            Self::Other(p) => p.as_ref(),
            Self::Borrowed(p) => &**p,
        }
    }

    /// The plant, to set and step.
    pub fn get_mut(&mut self) -> &mut dyn Plant {
        match self {
            Self::Analytic(p) => p,
            Self::Other(p) => p.as_mut(),
            Self::Borrowed(p) => &mut **p,
        }
    }
}

/// The one closed loop in progress: the plant, the law, the sensor and the figures so far.
/// [`simulate`] runs it to the end; [`crate::master::evaluate::evaluate_pair`] runs two in lockstep
/// ([`ClosedLoop::control`], stepping the plants, [`ClosedLoop::advance`]).
pub struct ClosedLoop<'a> {
    name: &'static str,
    scenario: &'a Scenario,
    /// The plant.
    pub plant: LoopPlant<'a>,
    law: Box<dyn ControlLaw + 'a>,
    sensor: Sensor,
    /// The first measurement, which the law was set up with and sees at `t = 0`.
    first: Option<Measurement>,
    wants_x2_dot: bool,
    stop_on_fall: bool,
    /// The communication step in s.
    pub h: f64,
    steps: u64,
    u_min: f64,
    u_max: f64,
    acc: MetricsAccumulator,
    outside: f64,
    fell: bool,
    last_unbalanced: Option<f64>,
    t_end: f64,
    /// The index of the next communication point: also the number of periods stepped.
    k: u64,
    /// The wall-clock time by which the run must have ended ([`ClosedLoop::within`]).
    deadline: Option<(std::time::Instant, std::time::Duration)>,
}

impl<'a> ClosedLoop<'a> {
    /// Sets up `controller` for `scenario` on `plant`: decodes the controller's start values
    /// ([`Controller::params`]), takes the first measurement and sets the law up with it. With
    /// `stop_on_fall` the run ends at the first point where the pole has fallen.
    pub fn new(
        controller: Controller<'a>,
        scenario: &'a Scenario,
        plant: LoopPlant<'a>,
        stop_on_fall: bool,
    ) -> Result<Self> {
        let params = controller.params(scenario)?;
        // The measured acceleration costs a model evaluation per period; only an estimator with
        // `acceleration_source = measured` reads it (the FMU's, a baseline's disturbance
        // observer), every other controller gets 0.
        let wants_x2_dot = controller.reads_acceleration()
            && params.acceleration_source == AccelerationSource::Measured;
        Self::with_law(
            controller.name(),
            &mut |first| make_controller(controller, scenario, &params, first),
            (params.u_min, params.u_max),
            wants_x2_dot,
            scenario,
            plant,
            stop_on_fall,
        )
    }

    /// The loop of the law `make` sets up with the first measurement, called `name` in
    /// messages, with the force bounds `bounds` (N) its figures count against; the law is given
    /// the measured acceleration if `wants_x2_dot` (else 0). [`ClosedLoop::new`] is this for
    /// one of the master's controllers.
    pub fn with_law(
        name: &'static str,
        make: &mut dyn FnMut(&Measurement) -> Result<Box<dyn ControlLaw + 'a>>,
        bounds: (f64, f64),
        wants_x2_dot: bool,
        scenario: &'a Scenario,
        plant: LoopPlant<'a>,
        stop_on_fall: bool,
    ) -> Result<Self> {
        let h = scenario.step_size;
        let mut sensor = Sensor::new(&scenario.measurement);
        let first = sensor.read(measure(plant.get(), scenario, wants_x2_dot, 0.0));
        let law = make(&first).with_context(|| format!("setting up {name}"))?;
        let (u_min, u_max) = bounds;
        Ok(Self {
            name,
            scenario,
            plant,
            law,
            sensor,
            first: Some(first),
            wants_x2_dot,
            stop_on_fall,
            h,
            steps: scenario.steps(),
            u_min,
            u_max,
            acc: MetricsAccumulator::new(h, 5.0, bounds),
            outside: 0.0,
            fell: false,
            last_unbalanced: None,
            t_end: 0.0,
            k: 0,
            deadline: None,
        })
    }

    /// The loop, ended with an error by [`ClosedLoop::control`] once it has run longer than
    /// `limit` of wall-clock time from now (checked every [`DEADLINE_CHECK`] periods: a call
    /// into an FMU that never returns is not ended by this).
    pub fn within(mut self, limit: std::time::Duration) -> Self {
        self.deadline = Some((std::time::Instant::now() + limit, limit));
        self
    }

    /// The names of the outputs every [`Sample`] carries ([`ControlLaw::output_names`]).
    pub fn output_names(&self) -> Vec<String> {
        self.law.output_names()
    }

    /// The force bounds `(u_min, u_max)` of the controller, in N.
    pub fn bounds(&self) -> (f64, f64) {
        (self.u_min, self.u_max)
    }

    /// The communication point `k h`: measures, asks the law, records the figures and sets the
    /// plant's inputs. Returns whether the plant is to be stepped (the run goes on); an error of
    /// `observe` (e.g. writing the point) ends the run with that error.
    pub fn control(&mut self, observe: &mut dyn FnMut(&Sample<'_>) -> Result<()>) -> Result<bool> {
        let (k, h) = (self.k, self.h);
        let t = k as f64 * h;
        if let Some((deadline, limit)) = self.deadline {
            if k % DEADLINE_CHECK == 0 && std::time::Instant::now() > deadline {
                anyhow::bail!(
                    "{}: ran longer than the run timeout of {} s (at t = {t} s of {} s)",
                    self.name,
                    limit.as_secs_f64(),
                    self.steps as f64 * h
                );
            }
        }
        let m = measure(self.plant.get(), self.scenario, self.wants_x2_dot, t);
        let seen = match self.first.take() {
            Some(seen) => seen,
            None => self.sensor.read(m),
        };
        let command = self
            .law
            .control(&seen)
            .with_context(|| format!("{} at t = {t} s", self.name))?;
        let disturbance = self.scenario.disturbance.at(t);
        let own = [command.u, command.u_raw];
        observe(&Sample {
            t,
            reference: m.reference,
            state: m.state,
            disturbance,
            command,
            outputs: self.law.outputs().unwrap_or(&own),
        })?;
        let error = m.state.x1 - m.reference.x1d;
        self.acc.add(t, error, m.state.x1, command.u);
        if command.u_raw < self.u_min - BOUND_TOLERANCE
            || command.u_raw > self.u_max + BOUND_TOLERANCE
            || command.u_raw.is_nan()
        {
            self.outside += h;
        }
        if error.abs() > BALANCE_BAND || !error.is_finite() {
            self.last_unbalanced = Some(t);
        }
        self.t_end = t;
        let state_finite = [m.state.x1, m.state.x2].iter().all(|v| v.is_finite());
        if m.state.x1.abs() >= FALL_ANGLE || !state_finite {
            self.fell = true;
            if self.stop_on_fall {
                return Ok(false);
            }
        }
        if k == self.steps {
            return Ok(false);
        }
        let plant = self.plant.get_mut();
        plant.set_force(command.u);
        plant.set_disturbance(disturbance);
        self.law.applied(command.u);
        Ok(true)
    }

    /// After the plant's step: advances the law from the point of [`ClosedLoop::control`].
    pub fn advance(&mut self) -> Result<()> {
        let t = self.k as f64 * self.h;
        self.law
            .advance(t, self.h)
            .with_context(|| format!("{} at t = {t} s", self.name))?;
        self.k += 1;
        Ok(())
    }

    /// The figures of the run: the outcome, and the metrics of the applied command over the
    /// run (settling, overshoot, effort, the time the applied force lay outside the bound).
    pub fn finish(self) -> (Outcome, Metrics) {
        let (fell, h, t_end) = (self.fell, self.h, self.t_end);
        let metrics = self.acc.finish(t_end);
        let balance_time = match self.last_unbalanced {
            _ if fell => f64::INFINITY,
            None => 0.0,
            Some(t) if t >= t_end => f64::INFINITY,
            Some(t) => t + h,
        };
        let outcome = Outcome {
            fell,
            settling_time: if fell {
                f64::INFINITY
            } else {
                metrics.settling_time
            },
            overshoot_percent: metrics.overshoot_percent,
            max_abs_u: metrics.max_abs_u,
            time_outside_bound: self.outside,
            rms_error_after_5s: metrics.rms_error,
            integral_u2: metrics.integral_u2,
            max_abs_x1: metrics.max_abs_x1,
            balance_time,
            periods: self.k,
        };
        (outcome, metrics)
    }

    /// Runs the loop to its end: at each point [`ClosedLoop::control`] (`observe` sees the
    /// point), the plant's step, [`ClosedLoop::advance`]. Returns the figures
    /// ([`ClosedLoop::finish`]).
    pub fn run(
        mut self,
        observe: &mut dyn FnMut(&Sample<'_>) -> Result<()>,
    ) -> Result<(Outcome, Metrics)> {
        while self.control(observe)? {
            self.plant.get_mut().step(self.h);
            self.advance()?;
        }
        Ok(self.finish())
    }

    /// The outcome of the run ([`ClosedLoop::finish`]).
    pub fn outcome(self) -> Outcome {
        self.finish().0
    }
}

/// How many periods go between two looks at the clock of a run with a deadline
/// ([`ClosedLoop::within`]).
pub const DEADLINE_CHECK: u64 = 256;

/// Runs `controller` on `scenario` with `plant` to the end (the stop time, or with
/// `stop_on_fall` the first point where the pole has fallen); `observe` sees every point. Returns
/// the figures ([`ClosedLoop::finish`]).
pub fn simulate<'a>(
    controller: Controller<'a>,
    scenario: &'a Scenario,
    plant: LoopPlant<'a>,
    stop_on_fall: bool,
    observe: &mut dyn FnMut(&Sample<'_>),
) -> Result<(Outcome, Metrics)> {
    ClosedLoop::new(controller, scenario, plant, stop_on_fall)?.run(&mut |s| {
        observe(s);
        Ok(())
    })
}

/// What the controller would see of `plant` at `t` without a sensor: the state, the
/// acceleration if it is read, the reference.
fn measure(plant: &dyn Plant, scenario: &Scenario, wants_x2_dot: bool, t: f64) -> Measurement {
    Measurement {
        t,
        state: plant.state(),
        x2_dot: if wants_x2_dot { plant.x2_dot() } else { 0.0 },
        reference: scenario.reference.at(t),
    }
}

/// Values set on a mock slave, by value reference.
pub type MockValues = HashMap<u32, f64>;
/// Computes a mock output from its value reference and the values set so far.
pub type MockOutput = Box<dyn FnMut(u32, &MockValues) -> Result<f64>>;
/// Called by a mock's `do_step(t, h)` with the values set so far.
pub type MockStep = Box<dyn FnMut(f64, f64, &MockValues) -> Result<()>>;

/// A slave made of closures, for testing the master without an FMU.
pub struct MockSlave {
    /// The Real values set so far, by value reference.
    pub values: MockValues,
    /// Computes an output from the values set so far.
    pub output: MockOutput,
    /// Called by `do_step(t, h)` with the values set so far.
    pub step: MockStep,
}

impl Slave for MockSlave {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        for (vr, v) in vrs.iter().zip(values) {
            self.values.insert(*vr, *v);
        }
        Ok(())
    }

    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            *v = (self.output)(*vr, &self.values)?;
        }
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        (self.step)(t, h, &self.values)
    }
}
