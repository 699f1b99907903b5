//! One scenario run with recording: any controller (the controller FMU as the scenario sets it,
//! a PRNN-ABC variant, a baseline) on the master's one closed loop ([`crate::master`]) with a
//! built-in plant or a plant FMU, the recorded columns and the metrics.
//!
//! When the controller's start values (the scenario's, then the overrides) set
//! `force_source = input` and the FMU has an input `u_applied`, the loop sets `u_applied` at
//! every communication point to the force it held on the plant over the step that just ended
//! ([`crate::baselines::ControllerPorts::u_applied`]); otherwise it never sets it. With an
//! actuator lag ([`crate::master::unmodelled`]) that is the command, not the lagged force on the cart.

use crate::baselines::{check_controller_start, Controller, FmuOptions};
use crate::import::Fmu;
use crate::master::{ClosedLoop, LoopPlant};
use crate::scenario::{PlantKind, Scenario, StartValue};
use anyhow::{Context, Result};
use prnn_abc::plant::Plant;
use serde::Serialize;

/// The figures reported for a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunMetrics {
    /// 2 % settling time in s (infinite if the error never stays in the band).
    pub settling_time: f64,
    /// Overshoot in % of the initial error.
    pub overshoot_percent: f64,
    /// Largest |u| in N.
    pub max_abs_u: f64,
    /// Time with u outside [u_min, u_max] in s (must be 0).
    pub time_outside_bound: f64,
    /// RMS of x1 - x1d after 5 s in rad.
    pub rms_error_after_5s: f64,
    /// Integral of u^2 in N^2 s.
    pub integral_u2: f64,
    /// Largest relative error of the final estimates against the plant's true theta, in %.
    pub final_estimate_error_percent: f64,
    /// Largest |x1| in rad.
    pub max_abs_x1: f64,
}

/// The record of one run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Which plant ran.
    pub plant: PlantKind,
    /// Column names: time, every FMU output, x1d, d, and the plant's state.
    pub columns: Vec<String>,
    /// One row per communication point; of a streamed run ([`RowSink`]), evenly spaced rows
    /// (the first and the last among them), at most [`RowSink::keep`].
    pub rows: Vec<Vec<f64>>,
    /// The first communication point at which the pole had fallen (|x1| reached pi/2, or the
    /// state was no longer finite), in s; of every point, streamed or not.
    pub fell_at: Option<f64>,
    /// Figures of the run.
    pub metrics: RunMetrics,
    /// The force bounds the controller used, in N.
    pub bounds: (f64, f64),
    /// The plant's true regression parameters.
    pub true_theta: [f64; 3],
}

impl RunResult {
    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

pub use super::unmodelled::{analytic_plant, make_plant, unmodelled_plant};

/// Where the rows of a streamed run go as they are made, so that a run of any length needs no
/// memory for them (`prnn-cosim run` writes them to its CSV files).
pub struct RowSink<'s> {
    /// Called once with the columns, before the first row.
    pub start: &'s mut dyn FnMut(&[String]) -> Result<()>,
    /// Called with each row; an error ends the run with it.
    pub row: &'s mut dyn FnMut(&[f64]) -> Result<()>,
    /// How many rows, evenly spaced, the [`RunResult`] keeps (for a plot).
    pub keep: usize,
}

/// `scenario` with the start values `overrides` (of `--start`) after its own: each checked on
/// its own by the controller's variable table ([`check_controller_start`], the message naming
/// `--start NAME=VALUE`), then joining the scenario's `[controller]` table, where it replaces
/// the scenario's value.
pub fn with_starts(scenario: &Scenario, overrides: &[(String, StartValue)]) -> Result<Scenario> {
    let mut sc = scenario.clone();
    for (key, value) in overrides {
        check_controller_start(key, value).with_context(|| format!("--start {key}={value}"))?;
        sc.controller.insert(key.clone(), value.clone());
    }
    Ok(sc)
}

/// Runs `scenario` with a new instance `name` of `fmu` (the controller FMU as the scenario sets
/// it, every output recorded) against the plant `kind`. `overrides` are start values applied
/// after the scenario's own ([`with_starts`]).
pub fn run_scenario(
    fmu: &Fmu,
    scenario: &Scenario,
    name: &str,
    kind: PlantKind,
    overrides: &[(String, StartValue)],
    echo_log: bool,
) -> Result<RunResult> {
    let sc = with_starts(scenario, overrides)?;
    run_controller(fmu_controller(fmu, name, echo_log), &sc, kind)
}

/// The controller FMU as the scenario sets it, instantiated as `name`, every output recorded.
pub fn fmu_controller<'a>(fmu: &'a Fmu, name: &'a str, echo_log: bool) -> Controller<'a> {
    Controller::Fmu(
        fmu,
        FmuOptions {
            instance: name,
            echo_log,
            all_outputs: true,
        },
    )
}

/// Runs `scenario` with `controller` (the FMU as the scenario sets it, a PRNN-ABC variant or a
/// baseline) against the built-in plant `kind` on the master's one closed loop, recording every
/// point.
pub fn run_controller<'a>(
    controller: Controller<'a>,
    scenario: &'a Scenario,
    kind: PlantKind,
) -> Result<RunResult> {
    let plant = LoopPlant::new(scenario, kind)?;
    record(controller, scenario, kind, plant, None)
}

/// [`run_controller`] with its rows streamed to `sink`.
pub fn run_controller_into<'a>(
    controller: Controller<'a>,
    scenario: &'a Scenario,
    kind: PlantKind,
    sink: &mut RowSink<'_>,
) -> Result<RunResult> {
    let plant = LoopPlant::new(scenario, kind)?;
    record(controller, scenario, kind, plant, Some(sink))
}

/// Runs `scenario` as [`run_scenario`] does, with the plant FMU `plant_fmu` (CartPole,
/// CartPoleRapier or any FMU with their inputs `u`, `d` and outputs `x1`, `x2`, `x2_dot`, `x`,
/// `v`) instead of a built-in plant. The scenario's plant parameters, initial state and the
/// plant settings the FMU has (`substeps` of CartPole: `plant.analytic_substeps`; `dt`,
/// `substeps`, `rail_limits`, `rail_min`, `rail_max`, `cart_friction`, `joint_damping` of
/// CartPoleRapier: `plant.rapier`) are its start values. The coupling is the built-in loop's:
/// at each communication point the plant's outputs go to the controller, the controller's `u`
/// at the same point goes to the plant, then both step. `kind` only labels the result. The plant
/// FMUs have no actuator lag or Coulomb friction: a scenario with either is refused.
pub fn run_scenario_with_plant_fmu(
    fmu: &Fmu,
    plant_fmu: &Fmu,
    scenario: &Scenario,
    name: &str,
    kind: PlantKind,
    overrides: &[(String, StartValue)],
    echo_log: bool,
) -> Result<RunResult> {
    let sc = with_starts(scenario, overrides)?;
    run_controller_with_plant_fmu(fmu_controller(fmu, name, echo_log), plant_fmu, &sc, kind)
}

/// Runs `scenario` with `controller` as [`run_controller`] does, with the plant FMU
/// `plant_fmu` (see [`run_scenario_with_plant_fmu`]).
pub fn run_controller_with_plant_fmu(
    controller: Controller<'_>,
    plant_fmu: &Fmu,
    scenario: &Scenario,
    kind: PlantKind,
) -> Result<RunResult> {
    with_plant_fmu(controller, plant_fmu, scenario, kind, None)
}

/// [`run_controller_with_plant_fmu`] with its rows streamed to `sink`.
pub fn run_controller_with_plant_fmu_into(
    controller: Controller<'_>,
    plant_fmu: &Fmu,
    scenario: &Scenario,
    kind: PlantKind,
    sink: &mut RowSink<'_>,
) -> Result<RunResult> {
    with_plant_fmu(controller, plant_fmu, scenario, kind, Some(sink))
}

fn with_plant_fmu(
    controller: Controller<'_>,
    plant_fmu: &Fmu,
    scenario: &Scenario,
    kind: PlantKind,
    sink: Option<&mut RowSink<'_>>,
) -> Result<RunResult> {
    scenario
        .plant
        .check_unmodelled_supported(PlantKind::Rapier, "a plant FMU")?;
    let echo_log = matches!(controller, Controller::Fmu(_, o) if o.echo_log);
    let mut plant = FmuPlant::new(plant_fmu, scenario, echo_log)?;
    let result = record(
        controller,
        scenario,
        kind,
        LoopPlant::Borrowed(&mut plant),
        sink,
    );
    if let Some(e) = plant.error.take() {
        return Err(e.context("the plant FMU"));
    }
    result
}

/// A plant FMU behind the [`Plant`] trait: the force and disturbance are set as its inputs `u`
/// and `d` before each step, and its outputs are read after it. The first error of the FMU is
/// kept in `error` (the trait's methods cannot return one) and the plant then reads NaN.
pub struct FmuPlant<'a> {
    instance: crate::import::Instance<'a>,
    /// Value references of `u`, `d`.
    inputs: [u32; 2],
    /// Value references of `x1`, `x2`, `x2_dot`, `x`, `v`.
    outputs: [u32; 5],
    /// The last values read of `x1` (rad), `x2` (rad/s), `x2_dot` (rad/s^2), `x` (m), `v` (m/s).
    values: [f64; 5],
    /// `u` (N) and `d` (rad/s^2) held over the next step.
    held: [f64; 2],
    /// Communication points passed (time = `steps * h`).
    steps: u64,
    /// The first error the FMU returned.
    pub error: Option<anyhow::Error>,
}

impl<'a> FmuPlant<'a> {
    /// Instantiates `fmu`, sets the scenario's plant as start values and initializes it at
    /// t = 0 with the scenario's stop time.
    pub fn new(fmu: &'a Fmu, scenario: &Scenario, echo_log: bool) -> Result<Self> {
        let mut instance = fmu.instantiate("plant", echo_log)?;
        instance.enter_initialization(0.0, Some(scenario.stop_time))?;
        let p = scenario.plant.params;
        let i = scenario.initial;
        let r = scenario.plant.rapier;
        let real = StartValue::Real;
        let whole = |n: u64| StartValue::Integer(n as i64);
        let mut starts: Vec<(&str, StartValue)> = vec![
            ("g", real(p.g)),
            ("m_c", real(p.m_c)),
            ("m", real(p.m)),
            ("l", real(p.l)),
            ("x1_0", real(i.x1)),
            ("x2_0", real(i.x2)),
            ("x_0", real(i.xc)),
            ("v_0", real(i.vc)),
        ];
        if fmu.variable("dt").is_ok() {
            starts.push(("dt", real(r.dt)));
            starts.push(("substeps", whole(r.substeps as u64)));
            starts.push(("cart_friction", real(r.cart_friction)));
            starts.push(("joint_damping", real(r.joint_damping)));
            if let Some([lo, hi]) = r.rail_limits {
                starts.push(("rail_limits", StartValue::Boolean(true)));
                starts.push(("rail_min", real(lo)));
                starts.push(("rail_max", real(hi)));
            }
        } else if fmu.variable("substeps").is_ok() {
            starts.push((
                "substeps",
                whole(u64::from(scenario.plant.analytic_substeps)),
            ));
        }
        for (key, value) in &starts {
            instance
                .set_start(key, value)
                .with_context(|| format!("plant FMU start value {key}"))?;
        }
        instance.exit_initialization()?;
        let vr = |n: &str| -> Result<u32> { Ok(fmu.variable(n)?.vr) };
        let mut plant = Self {
            instance,
            inputs: [vr("u")?, vr("d")?],
            outputs: [vr("x1")?, vr("x2")?, vr("x2_dot")?, vr("x")?, vr("v")?],
            values: [0.0; 5],
            held: [0.0; 2],
            steps: 0,
            error: None,
        };
        let outputs = plant.outputs;
        plant.instance.get_real(&outputs, &mut plant.values)?;
        Ok(plant)
    }

    fn try_step(&mut self, h: f64) -> Result<()> {
        self.instance.set_real(&self.inputs, &self.held)?;
        self.instance.do_step(self.steps as f64 * h, h)?;
        self.steps += 1;
        self.instance.get_real(&self.outputs, &mut self.values)
    }
}

impl Plant for FmuPlant<'_> {
    fn set_force(&mut self, u: f64) {
        self.held[0] = u;
    }
    fn set_disturbance(&mut self, d: f64) {
        self.held[1] = d;
    }
    fn step(&mut self, h: f64) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.try_step(h) {
            self.error = Some(e);
            self.values = [f64::NAN; 5];
        }
    }
    fn x1(&self) -> f64 {
        self.values[0]
    }
    fn x2(&self) -> f64 {
        self.values[1]
    }
    fn x2_dot(&self) -> f64 {
        self.values[2]
    }
    fn cart_position(&self) -> f64 {
        self.values[3]
    }
    fn cart_velocity(&self) -> f64 {
        self.values[4]
    }
}

/// Runs the master's one closed loop of `controller` with `plant` and records every point: the
/// time, the law's outputs ([`ClosedLoop::output_names`]), `x1d`, `d` and the plant's state;
/// kept whole, or streamed to `sink`.
fn record<'a>(
    controller: Controller<'a>,
    scenario: &'a Scenario,
    kind: PlantKind,
    plant: LoopPlant<'a>,
    mut sink: Option<&mut RowSink<'_>>,
) -> Result<RunResult> {
    let run = ClosedLoop::new(controller, scenario, plant, false)?;
    let mut columns = vec!["time".to_string()];
    columns.extend(run.output_names());
    columns.extend(
        ["x1d", "d", "plant.x1", "plant.x2", "plant.xc", "plant.vc"]
            .iter()
            .map(|s| s.to_string()),
    );
    let bounds = run.bounds();
    let points = scenario.steps() + 1;
    // Every `stride`-th row is kept (all of them without a sink), and the last one.
    let stride = match &sink {
        Some(s) => points.div_ceil(s.keep.max(2) as u64 - 1).max(1),
        None => 1,
    };
    if let Some(s) = sink.as_mut() {
        (s.start)(&columns)?;
    }
    let mut rows = Vec::with_capacity((points / stride + 1) as usize);
    let mut row = Vec::with_capacity(columns.len());
    let mut last_kept = true;
    let mut fell_at = None;
    let mut k = 0u64;
    let (_, m) = run.run(&mut |p| {
        row.clear();
        row.push(p.t);
        row.extend_from_slice(p.outputs);
        row.extend([
            p.reference.x1d,
            p.disturbance,
            p.state.x1,
            p.state.x2,
            p.state.xc,
            p.state.vc,
        ]);
        if fell_at.is_none()
            && (!p.state.x1.is_finite() || p.state.x1.abs() >= super::evaluate::FALL_ANGLE)
        {
            fell_at = Some(p.t);
        }
        if let Some(s) = sink.as_mut() {
            (s.row)(&row)?;
        }
        last_kept = k % stride == 0;
        if last_kept {
            rows.push(row.clone());
        }
        k += 1;
        Ok(())
    })?;
    if !last_kept {
        rows.push(row);
    }
    let truth = scenario.plant.params.model().theta();
    let true_theta = [truth[0], truth[1], truth[2]];
    let last = rows.last().expect("at least one row");
    let estimate_error = ["theta1_hat", "theta2_hat", "theta3_hat"]
        .iter()
        .zip(true_theta)
        .filter_map(|(name, truth)| {
            let i = columns.iter().position(|c| c == name)?;
            Some(((last[i] - truth) / truth).abs() * 100.0)
        })
        .fold(0.0, f64::max);
    Ok(RunResult {
        plant: kind,
        columns,
        rows,
        fell_at,
        metrics: RunMetrics {
            settling_time: m.settling_time,
            overshoot_percent: m.overshoot_percent,
            max_abs_u: m.max_abs_u,
            time_outside_bound: m.time_outside_bound,
            rms_error_after_5s: m.rms_error,
            integral_u2: m.integral_u2,
            final_estimate_error_percent: estimate_error,
            max_abs_x1: m.max_abs_x1,
        },
        bounds,
        true_theta,
    })
}
