//! One closed-loop run of any [`ControlLaw`] with a plant, and the figures the sweeps and the
//! report give for it.
//!
//! Semantics as in [`crate::master`]: at each communication point `t = k h` the controller sees
//! the plant, its command is held on the plant over `[t, t + h]`, then both advance. With a
//! scenario's [`MeasurementSpec`] the controller sees the plant's state through a sensor (noise,
//! a delay of whole steps); the figures are always those of the true state.
//!
//! Every law is told the force held on the plant over each step ([`ControlLaw::applied`]): a
//! PRNN-ABC variant whose scenario sets `force_source = input` passes it to the FMU's input
//! `u_applied` at the next point (exact, never through the sensor; see
//! [`crate::controllers::FmuLaw`]). That force is the FMU's own `u` of the previous point, so the
//! run is bit-identical to the one with `force_source = command`.

use crate::controllers::ControlLaw;
use crate::controllers::{make_law, Command, ControllerKind, Measurement};
use crate::fmi_import::Fmu;
use crate::run::{analytic_plant, make_plant};
use crate::scenario::{MeasurementSpec, PlantKind, Scenario, StartValue};
use anyhow::{Context, Result};
use prnn_abc::backstepping::Reference;
use prnn_abc::model::CartPoleState;
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::sim::MetricsAccumulator;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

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
pub struct Sample {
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

/// Runs `scenario` with controller `kind` on `plant`. The PRNN-ABC variants need `fmu`. With
/// `stop_on_fall` the run ends at the first point where the pole has fallen. `observe` sees every
/// point.
pub fn evaluate(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    plant: PlantKind,
    stop_on_fall: bool,
    observe: &mut dyn FnMut(&Sample),
) -> Result<Outcome> {
    let mut trial = Trial::new(kind, fmu, scenario, plant, stop_on_fall)?;
    while trial.control(observe)? {
        trial.plant.get_mut().step(trial.h);
        trial.advance()?;
    }
    Ok(trial.outcome())
}

/// Runs two evaluations (as [`evaluate`] each, with nothing observed) in lockstep, period by
/// period, and steps their plants together where both are analytic with the same substeps
/// ([`AnalyticPlant::step_pair`]): the two integrators' chains of dependent operations then
/// overlap in the processor. Every figure is the one [`evaluate`] gives for each run alone, to
/// the bit; one run that ends first leaves the other to go on alone.
pub fn evaluate_pair(
    first: (ControllerKind, &Scenario, PlantKind),
    second: (ControllerKind, &Scenario, PlantKind),
    fmu: Option<&Fmu>,
    stop_on_fall: bool,
) -> Result<(Outcome, Outcome)> {
    let mut a = Trial::new(first.0, fmu, first.1, first.2, stop_on_fall)?;
    let mut b = Trial::new(second.0, fmu, second.1, second.2, stop_on_fall)?;
    let mut a_on = true;
    let mut b_on = true;
    while a_on || b_on {
        a_on = a_on && a.control(&mut |_| {})?;
        b_on = b_on && b.control(&mut |_| {})?;
        match (a_on, b_on, &mut a.plant, &mut b.plant) {
            (true, true, TrialPlant::Analytic(pa), TrialPlant::Analytic(pb)) if a.h == b.h => {
                AnalyticPlant::step_pair(pa, pb, a.h);
            }
            _ => {
                if a_on {
                    a.plant.get_mut().step(a.h);
                }
                if b_on {
                    b.plant.get_mut().step(b.h);
                }
            }
        }
        if a_on {
            a.advance()?;
        }
        if b_on {
            b.advance()?;
        }
    }
    Ok((a.outcome(), b.outcome()))
}

/// The plant of a [`Trial`]: the analytic plant by value, so that two trials can step theirs
/// together, any other (also the analytic plant with unmodelled dynamics) behind the [`Plant`]
/// interface.
enum TrialPlant {
    /// The analytic model (RK4).
    Analytic(AnalyticPlant),
    /// Any other plant.
    Other(Box<dyn Plant>),
}

impl TrialPlant {
    /// The plant of `kind` for `scenario` ([`make_plant`]); the analytic plant by value unless it
    /// has unmodelled dynamics ([`crate::unmodelled::UnmodelledPlant`], stepped on its own).
    fn new(scenario: &Scenario, kind: PlantKind) -> Result<Self> {
        Ok(match kind {
            PlantKind::Analytic if !scenario.plant.has_unmodelled_dynamics() => {
                Self::Analytic(analytic_plant(scenario))
            }
            _ => Self::Other(make_plant(scenario, kind)?),
        })
    }

    fn get(&self) -> &dyn Plant {
        match self {
            Self::Analytic(p) => p,
            Self::Other(p) => p.as_ref(),
        }
    }

    fn get_mut(&mut self) -> &mut dyn Plant {
        match self {
            Self::Analytic(p) => p,
            Self::Other(p) => p.as_mut(),
        }
    }
}

/// One evaluation in progress: the plant, the law, the sensor and the figures so far.
struct Trial<'a> {
    kind: ControllerKind,
    scenario: &'a Scenario,
    plant: TrialPlant,
    law: Box<dyn ControlLaw + 'a>,
    sensor: Sensor,
    /// The first measurement, which the law was set up with and sees at `t = 0`.
    first: Option<Measurement>,
    wants_x2_dot: bool,
    stop_on_fall: bool,
    h: f64,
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
}

impl<'a> Trial<'a> {
    fn new(
        kind: ControllerKind,
        fmu: Option<&'a Fmu>,
        scenario: &'a Scenario,
        plant: PlantKind,
        stop_on_fall: bool,
    ) -> Result<Self> {
        let plant = TrialPlant::new(scenario, plant)?;
        let h = scenario.step_size;
        // The measured acceleration costs a model evaluation per period; only an estimator with
        // `acceleration_source = 1` reads it (the FMU's, a baseline's disturbance observer),
        // every other controller gets 0.
        let wants_x2_dot = (kind.rls_mode().is_some() || kind.estimates_disturbance())
            && match scenario.controller.get("acceleration_source") {
                Some(StartValue::Integer(1)) => true,
                Some(StartValue::Item(name)) => name == "measured",
                _ => false,
            };
        let mut sensor = Sensor::new(&scenario.measurement);
        let bounds = crate::controllers::BaselineSettings::of(scenario)?;
        let first = sensor.read(measure(plant.get(), scenario, wants_x2_dot, 0.0));
        let law = make_law(kind, fmu, scenario, &first)
            .with_context(|| format!("setting up {}", kind.name()))?;
        Ok(Self {
            kind,
            scenario,
            plant,
            law,
            sensor,
            first: Some(first),
            wants_x2_dot,
            stop_on_fall,
            h,
            steps: scenario.steps(),
            u_min: bounds.u_min,
            u_max: bounds.u_max,
            acc: MetricsAccumulator::new(h, 5.0, (bounds.u_min, bounds.u_max)),
            outside: 0.0,
            fell: false,
            last_unbalanced: None,
            t_end: 0.0,
            k: 0,
        })
    }

    /// The communication point `k h`: measures, asks the law, records the figures and sets the
    /// plant's inputs. Returns whether the plant is to be stepped (the run goes on).
    fn control(&mut self, observe: &mut dyn FnMut(&Sample)) -> Result<bool> {
        let (k, h) = (self.k, self.h);
        let t = k as f64 * h;
        let m = measure(self.plant.get(), self.scenario, self.wants_x2_dot, t);
        let seen = match self.first.take() {
            Some(seen) => seen,
            None => self.sensor.read(m),
        };
        let command = self
            .law
            .control(&seen)
            .with_context(|| format!("{} at t = {t} s", self.kind.name()))?;
        let disturbance = self.scenario.disturbance.at(t);
        observe(&Sample {
            t,
            reference: m.reference,
            state: m.state,
            disturbance,
            command,
        });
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

    /// After the plant's step: advances the law from the point of [`Trial::control`].
    fn advance(&mut self) -> Result<()> {
        let t = self.k as f64 * self.h;
        self.law
            .advance(t, self.h)
            .with_context(|| format!("{} at t = {t} s", self.kind.name()))?;
        self.k += 1;
        Ok(())
    }

    /// The figures of the run.
    fn outcome(self) -> Outcome {
        let (fell, h, t_end) = (self.fell, self.h, self.t_end);
        let metrics = self.acc.finish(t_end);
        let balance_time = match self.last_unbalanced {
            _ if fell => f64::INFINITY,
            None => 0.0,
            Some(t) if t >= t_end => f64::INFINITY,
            Some(t) => t + h,
        };
        Outcome {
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
        }
    }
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
