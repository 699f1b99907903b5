//! One scenario run: a fresh controller instance from an FMU, a plant, the closed loop, the
//! recorded columns and the metrics.
//!
//! When the controller's start values (the scenario's, then the overrides) set
//! `force_source = input` and the FMU has an input `u_applied`, the master sets `u_applied` at
//! every communication point to the force it held on the plant over the step that just ended
//! ([`crate::master::ControllerPorts::u_applied`]); otherwise it never sets it. With an actuator
//! lag ([`crate::unmodelled`]) that is the command, not the lagged force on the cart.

use crate::fmi_import::Fmu;
use crate::master::{run_closed_loop, set_controller_inputs, ControllerPorts, Experiment};
use crate::scenario::{is_force_source_input_text, PlantKind, Scenario};
use crate::unmodelled::UnmodelledPlant;
use anyhow::{Context, Result};
use plant_rapier::RapierCartPole;
use prnn_abc::model::CartPoleState;
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::sim::MetricsAccumulator;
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
    /// One row per communication point.
    pub rows: Vec<Vec<f64>>,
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

/// The plant of `kind` for `scenario`: for the analytic plant [`AnalyticPlant`] itself
/// ([`analytic_plant`]) unless the scenario has an actuator lag or a Coulomb friction, then
/// [`UnmodelledPlant`]. Fails for the rapier plant with unmodelled dynamics, which it does not
/// have.
pub fn make_plant(scenario: &Scenario, kind: PlantKind) -> Result<Box<dyn Plant>> {
    let spec = &scenario.plant;
    spec.check_unmodelled_supported(kind, "the rapier plant")?;
    Ok(match kind {
        PlantKind::Analytic if spec.has_unmodelled_dynamics() => {
            Box::new(unmodelled_plant(scenario))
        }
        PlantKind::Analytic => Box::new(analytic_plant(scenario)),
        PlantKind::Rapier => Box::new(RapierCartPole::new(
            spec.params.model(),
            initial_state(scenario),
            spec.rapier.settings(),
        )),
    })
}

/// The analytic plant of `scenario` (its model, initial state and RK4 substeps) without its
/// unmodelled dynamics (`plant.actuator_lag`, `plant.cart_friction`): [`make_plant`] adds them,
/// and callers check [`crate::scenario::PlantSpec::has_unmodelled_dynamics`] before using this.
pub fn analytic_plant(scenario: &Scenario) -> AnalyticPlant {
    AnalyticPlant::new(
        scenario.plant.params.model(),
        initial_state(scenario),
        scenario.plant.analytic_substeps,
    )
}

/// The analytic plant of `scenario` with its actuator lag and Coulomb friction (both may be 0).
pub fn unmodelled_plant(scenario: &Scenario) -> UnmodelledPlant {
    let spec = &scenario.plant;
    UnmodelledPlant::new(
        spec.params.model(),
        initial_state(scenario),
        spec.analytic_substeps,
        spec.actuator_lag,
        spec.cart_friction,
    )
}

/// The initial state of `scenario`'s plant.
fn initial_state(scenario: &Scenario) -> CartPoleState {
    let i = scenario.initial;
    CartPoleState {
        x1: i.x1,
        x2: i.x2,
        xc: i.xc,
        vc: i.vc,
    }
}

/// Runs `scenario` with a new instance `name` of `fmu` against the plant `kind`. `overrides`
/// are start values (name, text) applied after the scenario's own.
pub fn run_scenario(
    fmu: &Fmu,
    scenario: &Scenario,
    name: &str,
    kind: PlantKind,
    overrides: &[(String, String)],
    echo_log: bool,
) -> Result<RunResult> {
    let mut plant = make_plant(scenario, kind)?;
    run_with_plant(
        fmu,
        scenario,
        name,
        kind,
        plant.as_mut(),
        overrides,
        echo_log,
    )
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
    overrides: &[(String, String)],
    echo_log: bool,
) -> Result<RunResult> {
    scenario
        .plant
        .check_unmodelled_supported(PlantKind::Rapier, "a plant FMU")?;
    let mut plant = FmuPlant::new(plant_fmu, scenario, echo_log)?;
    let result = run_with_plant(fmu, scenario, name, kind, &mut plant, overrides, echo_log);
    if let Some(e) = plant.error.take() {
        return Err(e.context("the plant FMU"));
    }
    result
}

/// A plant FMU behind the [`Plant`] trait: the force and disturbance are set as its inputs `u`
/// and `d` before each step, and its outputs are read after it. The first error of the FMU is
/// kept in `error` (the trait's methods cannot return one) and the plant then reads NaN.
pub struct FmuPlant<'a> {
    instance: crate::fmi_import::Instance<'a>,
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
        let mut starts: Vec<(&str, String)> = vec![
            ("g", p.g.to_string()),
            ("m_c", p.m_c.to_string()),
            ("m", p.m.to_string()),
            ("l", p.l.to_string()),
            ("x1_0", i.x1.to_string()),
            ("x2_0", i.x2.to_string()),
            ("x_0", i.xc.to_string()),
            ("v_0", i.vc.to_string()),
        ];
        if fmu.variable("dt").is_ok() {
            starts.push(("dt", r.dt.to_string()));
            starts.push(("substeps", r.substeps.to_string()));
            starts.push(("cart_friction", r.cart_friction.to_string()));
            starts.push(("joint_damping", r.joint_damping.to_string()));
            if let Some([lo, hi]) = r.rail_limits {
                starts.push(("rail_limits", "true".into()));
                starts.push(("rail_min", lo.to_string()));
                starts.push(("rail_max", hi.to_string()));
            }
        } else if fmu.variable("substeps").is_ok() {
            starts.push(("substeps", scenario.plant.analytic_substeps.to_string()));
        }
        for (key, value) in &starts {
            instance
                .set_start_value(key, value)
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

/// The value reference of the controller FMU's input `u_applied` if the run feeds it the
/// measured force: `fmu` has that input and the last start value of `force_source` (the
/// scenario's, then `overrides`) is `input`.
pub fn measured_force_input(
    fmu: &Fmu,
    scenario: &Scenario,
    overrides: &[(String, String)],
) -> Option<u32> {
    let input = match overrides.iter().rev().find(|(k, _)| k == "force_source") {
        Some((_, value)) => is_force_source_input_text(value),
        None => scenario.measured_force(),
    };
    let var = fmu.variable("u_applied").ok()?;
    (input && var.causality == "input").then_some(var.vr)
}

fn run_with_plant(
    fmu: &Fmu,
    scenario: &Scenario,
    name: &str,
    kind: PlantKind,
    plant: &mut dyn Plant,
    overrides: &[(String, String)],
    echo_log: bool,
) -> Result<RunResult> {
    let mut instance = fmu.instantiate(name, echo_log)?;
    instance.enter_initialization(0.0, Some(scenario.stop_time))?;
    for (key, value) in &scenario.controller {
        instance
            .set_start_value(key, &value.to_string())
            .with_context(|| format!("scenario key controller.{key}"))?;
    }
    for (key, value) in overrides {
        instance
            .set_start_value(key, value)
            .with_context(|| format!("--start {key}={value}"))?;
    }
    let outputs: Vec<String> = fmu
        .with_causality("output")
        .map(|v| v.name.clone())
        .collect();
    let mut ports = ControllerPorts::resolve(|n| Ok(fmu.variable(n)?.vr), &outputs)?;
    if let Some(vr) = measured_force_input(fmu, scenario, overrides) {
        ports = ports.with_u_applied(vr);
    }
    set_controller_inputs(&mut instance, &ports, plant, &scenario.reference.at(0.0))?;
    instance.exit_initialization()?;
    let mut bounds = [0.0; 2];
    let bound_vrs = [fmu.variable("u_min")?.vr, fmu.variable("u_max")?.vr];
    instance.get_real(&bound_vrs, &mut bounds)?;

    let mut columns = vec!["time".to_string()];
    columns.extend(outputs.iter().cloned());
    columns.extend(
        ["x1d", "d", "plant.x1", "plant.x2", "plant.xc", "plant.vc"]
            .iter()
            .map(|s| s.to_string()),
    );
    let steps = scenario.steps();
    let mut rows = Vec::with_capacity(steps as usize + 1);
    let mut acc = MetricsAccumulator::new(scenario.step_size, 5.0, (bounds[0], bounds[1]));
    let u_index = ports.u_index;
    let reference = |t: f64| scenario.reference.at(t);
    let disturbance = |t: f64| scenario.disturbance.at(t);
    let experiment = Experiment {
        start_time: 0.0,
        step_size: scenario.step_size,
        steps,
        reference: &reference,
        disturbance: &disturbance,
    };
    run_closed_loop(&mut instance, &ports, plant, &experiment, &mut |p| {
        let mut row = Vec::with_capacity(columns.len());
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
        rows.push(row);
        acc.add(
            p.t,
            p.state.x1 - p.reference.x1d,
            p.state.x1,
            p.outputs[u_index],
        );
    })?;
    let m = acc.finish(steps as f64 * scenario.step_size);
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
        bounds: (bounds[0], bounds[1]),
        true_theta,
    })
}
