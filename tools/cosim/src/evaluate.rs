//! One closed-loop run of any [`ControlLaw`] with a plant, and the figures the sweeps and the
//! report give for it.
//!
//! Semantics as in [`crate::master`]: at each communication point `t = k h` the controller sees
//! the plant, its command is held on the plant over `[t, t + h]`, then both advance. With a
//! scenario's [`MeasurementSpec`] the controller sees the plant's state through a sensor (noise,
//! a delay of whole steps); the figures are always those of the true state.

use crate::controllers::{make_law, Command, ControllerKind, Measurement};
use crate::fmi_import::Fmu;
use crate::run::make_plant;
use crate::scenario::{MeasurementSpec, PlantKind, Scenario, StartValue};
use anyhow::{Context, Result};
use prnn_abc::backstepping::Reference;
use prnn_abc::model::CartPoleState;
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
    let mut plant = make_plant(scenario, plant);
    let h = scenario.step_size;
    let steps = scenario.steps();
    // The measured acceleration costs a model evaluation per period; only an estimator with
    // `acceleration_source = 1` reads it (the FMU's, a baseline's disturbance observer), every
    // other controller gets 0.
    let wants_x2_dot = (kind.rls_mode().is_some() || kind.estimates_disturbance())
        && match scenario.controller.get("acceleration_source") {
            Some(StartValue::Integer(1)) => true,
            Some(StartValue::Item(name)) => name == "measured",
            _ => false,
        };
    let measure = |plant: &dyn prnn_abc::Plant, t: f64| Measurement {
        t,
        state: plant.state(),
        x2_dot: if wants_x2_dot { plant.x2_dot() } else { 0.0 },
        reference: scenario.reference.at(t),
    };
    let mut sensor = Sensor::new(&scenario.measurement);
    let bounds = crate::controllers::BaselineSettings::of(scenario)?;
    let (u_min, u_max) = (bounds.u_min, bounds.u_max);
    let first = sensor.read(measure(plant.as_ref(), 0.0));
    let mut law = make_law(kind, fmu, scenario, &first)
        .with_context(|| format!("setting up {}", kind.name()))?;
    let mut first = Some(first);
    let mut acc = MetricsAccumulator::new(h, 5.0, (u_min, u_max));
    let mut outside = 0.0;
    let mut fell = false;
    let mut last_unbalanced: Option<f64> = None;
    let mut periods = 0;
    let mut t_end = 0.0;
    for k in 0..=steps {
        let t = k as f64 * h;
        let m = measure(plant.as_ref(), t);
        let seen = match first.take() {
            Some(seen) => seen,
            None => sensor.read(m),
        };
        let command = law
            .control(&seen)
            .with_context(|| format!("{} at t = {t} s", kind.name()))?;
        let disturbance = scenario.disturbance.at(t);
        observe(&Sample {
            t,
            reference: m.reference,
            state: m.state,
            disturbance,
            command,
        });
        let error = m.state.x1 - m.reference.x1d;
        acc.add(t, error, m.state.x1, command.u);
        if command.u_raw < u_min - BOUND_TOLERANCE
            || command.u_raw > u_max + BOUND_TOLERANCE
            || command.u_raw.is_nan()
        {
            outside += h;
        }
        if error.abs() > BALANCE_BAND || !error.is_finite() {
            last_unbalanced = Some(t);
        }
        t_end = t;
        let state_finite = [m.state.x1, m.state.x2].iter().all(|v| v.is_finite());
        if m.state.x1.abs() >= FALL_ANGLE || !state_finite {
            fell = true;
            if stop_on_fall {
                break;
            }
        }
        if k == steps {
            break;
        }
        plant.set_force(command.u);
        plant.set_disturbance(disturbance);
        plant.step(h);
        law.advance(t, h)
            .with_context(|| format!("{} at t = {t} s", kind.name()))?;
        periods += 1;
    }
    let metrics = acc.finish(t_end);
    let balance_time = match last_unbalanced {
        _ if fell => f64::INFINITY,
        None => 0.0,
        Some(t) if t >= t_end => f64::INFINITY,
        Some(t) => t + h,
    };
    Ok(Outcome {
        fell,
        settling_time: if fell {
            f64::INFINITY
        } else {
            metrics.settling_time
        },
        overshoot_percent: metrics.overshoot_percent,
        max_abs_u: metrics.max_abs_u,
        time_outside_bound: outside,
        rms_error_after_5s: metrics.rms_error,
        integral_u2: metrics.integral_u2,
        max_abs_x1: metrics.max_abs_x1,
        balance_time,
        periods,
    })
}
