//! Scenario files (TOML): initial state, reference, disturbance, controller start values, plant
//! and its parameters, stop time and step size. Unknown keys and bad values are errors that name
//! the key.
//!
//! ```toml
//! description = "Regulation from 0.2 rad with a 10 N bound"
//! stop_time = 5.0        # s
//! step_size = 0.001      # s
//!
//! [initial]              # plant state at t = 0
//! x1 = 0.2               # rad
//!
//! [reference]            # constant, or sine: amplitude (rad) and omega (rad/s)
//! kind = "constant"
//! value = 0.0
//!
//! [disturbance]          # none, sine (amplitude rad/s^2, omega rad/s), or step (time s, value rad/s^2)
//! kind = "none"
//!
//! [controller]           # start values of any FMU variable, by name
//! u_min = -10.0
//! u_max = 10.0
//! rls_mode = 0
//!
//! [plant]                # the plant `run` uses by default: analytic or rapier
//! kind = "analytic"
//! analytic_substeps = 4  # RK4 substeps per step
//! actuator_lag = 0.0     # s, first-order lag of the force on the cart (0: none)
//! cart_friction = 0.0    # N, Coulomb friction at the cart (0: none)
//! [plant.rapier]         # rapier settings
//! dt = 0.001
//! substeps = 4
//! [plant.params]         # physical parameters of the plant (model error against the controller)
//! m_c = 1.0
//! ```
//!
//! `plant.actuator_lag` (tau, in s) and `plant.cart_friction` (F_c, in N) are dynamics that no
//! controller models, for the analytic plant only ([`crate::master::unmodelled`]): the force on the cart
//! is `u_a - F_c tanh(vc / v_s)` with `du_a/dt = (u - u_a) / tau`, `u_a(0) = 0`, and `v_s` =
//! [`FRICTION_VELOCITY`] (1e-3 m/s), a smooth Coulomb friction. Both default
//! to 0 (today's plant, to the bit), must be finite and >= 0, and must leave the RK4 substep
//! `dt = step_size / analytic_substeps` within [`STIFFNESS`]: `dt <= 2 tau`
//! unless `tau = 0`, and `F_c dt <= 2 v_s m_c`. The rapier plant and plant FMUs refuse nonzero
//! values (`plant.rapier.cart_friction` is rapier's own viscous friction, in N s/m).

use anyhow::{bail, Context, Result};
use plant_rapier::RapierSettings;
use prnn_abc::backstepping::Reference;
use prnn_abc::model::ModelParams;
use prnn_abc::sim::ReferenceSignal;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

pub use fmi_import::start::{StartValue, ValueKind};

/// A scenario as written in its file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// One line on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Stop time in s.
    pub stop_time: f64,
    /// Communication step size in s.
    #[serde(default = "default_step")]
    pub step_size: f64,
    /// Initial plant state.
    #[serde(default)]
    pub initial: Initial,
    /// Reference signal.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Disturbance in rad/s^2.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Controller start values by FMU variable name.
    #[serde(default)]
    pub controller: BTreeMap<String, StartValue>,
    /// Plant choice and settings.
    #[serde(default)]
    pub plant: PlantSpec,
    /// What the controller's sensors add to the plant's state: set by sweeps (the parameters
    /// `noise_x1`, `noise_x2`, `noise_x2_dot`, `delay`), not by scenario files, and applied by
    /// [`crate::master::evaluate::evaluate`] only.
    #[serde(skip)]
    pub measurement: MeasurementSpec,
    /// The stage weights of the `lqr` and `mpc` baselines (set by sweeps with the parameter
    /// `lqr_r`; [`Weights::default`] otherwise).
    #[serde(skip)]
    pub lqr_weights: Weights,
}

/// Sensor noise and delay between the plant and the controller.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasurementSpec {
    /// Standard deviation of white Gaussian noise on the measured angle, in rad.
    pub noise_x1: f64,
    /// Standard deviation of white Gaussian noise on the measured rate, in rad/s.
    pub noise_x2: f64,
    /// Standard deviation of white Gaussian noise on the measured acceleration, in rad/s^2.
    pub noise_x2_dot: f64,
    /// Whole communication steps by which the measurement lags the plant (0: none).
    pub delay: u32,
    /// Seed of the noise sequence.
    pub seed: u64,
}

impl MeasurementSpec {
    /// Whether the controller sees the plant's state exactly.
    pub fn is_exact(&self) -> bool {
        self.noise_x1 == 0.0 && self.noise_x2 == 0.0 && self.noise_x2_dot == 0.0 && self.delay == 0
    }
}

fn default_step() -> f64 {
    1e-3
}

/// Initial plant state.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Pole angle in rad.
    #[serde(default)]
    pub x1: f64,
    /// Pole angular velocity in rad/s.
    #[serde(default)]
    pub x2: f64,
    /// Cart position in m.
    #[serde(default)]
    pub xc: f64,
    /// Cart velocity in m/s.
    #[serde(default)]
    pub vc: f64,
}

/// The kind of a reference signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceKind {
    /// A constant angle `value`.
    #[default]
    Constant,
    /// `amplitude sin(omega t)`.
    Sine,
}

/// The reference `x1d(t)`: `kind = "constant"` with `value` (rad), or `kind = "sine"` with
/// `amplitude` (rad) and `omega` (rad/s).
#[derive(Debug, Clone, Copy, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// The kind of signal.
    #[serde(default)]
    pub kind: ReferenceKind,
    /// Constant angle in rad.
    pub value: Option<f64>,
    /// Sine amplitude in rad.
    pub amplitude: Option<f64>,
    /// Sine angular frequency in rad/s.
    pub omega: Option<f64>,
}

impl ReferenceSpec {
    /// The signal in the controller core's terms (after [`Scenario::validate`]).
    pub fn signal(&self) -> ReferenceSignal {
        match self.kind {
            ReferenceKind::Constant => ReferenceSignal::Constant(self.value.unwrap_or(0.0)),
            ReferenceKind::Sine => ReferenceSignal::Sine {
                amplitude: self.amplitude.unwrap_or(0.0),
                omega: self.omega.unwrap_or(0.0),
            },
        }
    }

    /// The reference at `t` (s).
    pub fn at(&self, t: f64) -> Reference {
        self.signal().at(t)
    }

    fn validate(&self) -> Result<()> {
        let (needed, unused): (&[Field], &[Field]) = match self.kind {
            ReferenceKind::Constant => {
                (&[], &[("amplitude", self.amplitude), ("omega", self.omega)])
            }
            ReferenceKind::Sine => (
                &[("amplitude", self.amplitude), ("omega", self.omega)],
                &[("value", self.value)],
            ),
        };
        check_fields("reference", self.kind_name(), needed, unused)?;
        finite_opt("reference.value", self.value)
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            ReferenceKind::Constant => "constant",
            ReferenceKind::Sine => "sine",
        }
    }
}

/// The kind of a disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DisturbanceKind {
    /// No disturbance.
    #[default]
    None,
    /// `amplitude sin(omega t)`.
    Sine,
    /// `value` from `time` on.
    Step,
}

/// The disturbance `d(t)` in rad/s^2: `kind = "none"`, `kind = "sine"` with `amplitude`
/// (rad/s^2) and `omega` (rad/s), or `kind = "step"` with `time` (s) and `value` (rad/s^2).
#[derive(Debug, Clone, Copy, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// The kind of disturbance.
    #[serde(default)]
    pub kind: DisturbanceKind,
    /// Sine amplitude in rad/s^2.
    pub amplitude: Option<f64>,
    /// Sine angular frequency in rad/s.
    pub omega: Option<f64>,
    /// Step time in s.
    pub time: Option<f64>,
    /// Step value in rad/s^2.
    pub value: Option<f64>,
}

impl DisturbanceSpec {
    /// The disturbance at `t` (s) in rad/s^2 (after [`Scenario::validate`]).
    pub fn at(&self, t: f64) -> f64 {
        match self.kind {
            DisturbanceKind::None => 0.0,
            DisturbanceKind::Sine => {
                // The law's sine (libm), so that a run does not depend on the host's C library.
                self.amplitude.unwrap_or(0.0) * prnn_abc::math::sin(self.omega.unwrap_or(0.0) * t)
            }
            DisturbanceKind::Step => {
                if t >= self.time.unwrap_or(0.0) {
                    self.value.unwrap_or(0.0)
                } else {
                    0.0
                }
            }
        }
    }

    fn validate(&self) -> Result<()> {
        let sine = [("amplitude", self.amplitude), ("omega", self.omega)];
        let step = [("time", self.time), ("value", self.value)];
        let all = [sine, step].concat();
        let (needed, unused, kind): (&[Field], &[Field], &str) = match self.kind {
            DisturbanceKind::None => (&[], &all, "none"),
            DisturbanceKind::Sine => (&sine, &step, "sine"),
            DisturbanceKind::Step => (&step, &sine, "step"),
        };
        check_fields("disturbance", kind, needed, unused)
    }
}

/// An optional numeric field of a table: its key and value.
type Field<'a> = (&'a str, Option<f64>);

/// Checks that the fields a kind needs are present and finite and that no other is given.
fn check_fields(table: &str, kind: &str, needed: &[Field], unused: &[Field]) -> Result<()> {
    for (name, v) in needed {
        match v {
            None => bail!("{table}.{name}: required for kind = \"{kind}\""),
            Some(x) => finite(&format!("{table}.{name}"), *x)?,
        }
    }
    for (name, v) in unused {
        if v.is_some() {
            bail!("{table}.{name}: not used by kind = \"{kind}\"");
        }
    }
    Ok(())
}

fn finite_opt(key: &str, v: Option<f64>) -> Result<()> {
    v.map_or(Ok(()), |x| finite(key, x))
}

/// Which plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// The analytic model integrated by RK4.
    #[default]
    Analytic,
    /// The rapier2d rigid-body plant.
    Rapier,
}

impl PlantKind {
    /// Both plants.
    pub const ALL: [PlantKind; 2] = [PlantKind::Analytic, PlantKind::Rapier];

    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Analytic => "analytic",
            Self::Rapier => "rapier",
        }
    }
}

impl std::str::FromStr for PlantKind {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "analytic" => Ok(Self::Analytic),
            "rapier" => Ok(Self::Rapier),
            _ => bail!("unknown plant {s:?}: use analytic or rapier"),
        }
    }
}

/// The plant's settings.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// The plant used when none is chosen on the command line.
    #[serde(default)]
    pub kind: PlantKind,
    /// RK4 substeps per step of the analytic plant.
    #[serde(default = "default_substeps")]
    pub analytic_substeps: u32,
    /// Time constant `tau` of a first-order lag between the command and the force on the cart,
    /// in s (0: no lag). Analytic plant only ([`crate::master::unmodelled`]).
    #[serde(default)]
    pub actuator_lag: f64,
    /// Coulomb friction force `F_c` at the cart, in N, smoothed as `F_c tanh(vc / v_s)` (0:
    /// none). Analytic plant only ([`crate::master::unmodelled`]).
    #[serde(default)]
    pub cart_friction: f64,
    /// Settings of the rapier plant.
    #[serde(default)]
    pub rapier: RapierSpec,
    /// Physical parameters of the plant.
    #[serde(default)]
    pub params: PlantParams,
}

fn default_substeps() -> u32 {
    4
}

impl PlantSpec {
    /// Whether the plant has an actuator lag or a Coulomb friction (either nonzero): the analytic
    /// plant is then [`crate::master::unmodelled::UnmodelledPlant`], and the other plants refuse it.
    pub fn has_unmodelled_dynamics(&self) -> bool {
        self.actuator_lag != 0.0 || self.cart_friction != 0.0
    }

    /// Fails if the plant has unmodelled dynamics and `kind` is not the analytic plant (`which`
    /// names the plant in the message).
    pub fn check_unmodelled_supported(&self, kind: PlantKind, which: &str) -> Result<()> {
        if kind != PlantKind::Analytic && self.has_unmodelled_dynamics() {
            bail!(
                "plant.actuator_lag = {} s and plant.cart_friction = {} N: only the analytic plant \
                 has them, not {which}; set both to 0",
                self.actuator_lag,
                self.cart_friction
            );
        }
        Ok(())
    }
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            kind: PlantKind::default(),
            analytic_substeps: default_substeps(),
            actuator_lag: 0.0,
            cart_friction: 0.0,
            rapier: RapierSpec::default(),
            params: PlantParams::default(),
        }
    }
}

/// Rapier settings as written in a scenario (see [`RapierSettings`]).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RapierSpec {
    /// Rapier time step in s.
    #[serde(default = "default_step")]
    pub dt: f64,
    /// Solver substeps.
    #[serde(default = "default_rapier_substeps")]
    pub substeps: usize,
    /// Cart travel limits in m.
    #[serde(default)]
    pub rail_limits: Option<[f64; 2]>,
    /// Viscous cart friction in N s/m.
    #[serde(default)]
    pub cart_friction: f64,
    /// Viscous pivot damping in N m s/rad.
    #[serde(default)]
    pub joint_damping: f64,
}

fn default_rapier_substeps() -> usize {
    4
}

impl Default for RapierSpec {
    fn default() -> Self {
        let s = RapierSettings::default();
        Self {
            dt: s.dt,
            substeps: s.substeps,
            rail_limits: s.rail_limits,
            cart_friction: s.cart_friction,
            joint_damping: s.joint_damping,
        }
    }
}

impl RapierSpec {
    /// As rapier settings.
    pub fn settings(&self) -> RapierSettings {
        RapierSettings {
            dt: self.dt,
            substeps: self.substeps,
            rail_limits: self.rail_limits,
            cart_friction: self.cart_friction,
            joint_damping: self.joint_damping,
        }
    }
}

/// Physical plant parameters; each defaults to the controller's default model.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// Gravity in m/s^2.
    #[serde(default = "d_g")]
    pub g: f64,
    /// Cart mass in kg.
    #[serde(default = "d_mc")]
    pub m_c: f64,
    /// Pole mass in kg.
    #[serde(default = "d_m")]
    pub m: f64,
    /// Pivot to centre of mass in m.
    #[serde(default = "d_l")]
    pub l: f64,
}

fn d_g() -> f64 {
    ModelParams::default().g
}
fn d_mc() -> f64 {
    ModelParams::default().m_c
}
fn d_m() -> f64 {
    ModelParams::default().m
}
fn d_l() -> f64 {
    ModelParams::default().l
}

impl Default for PlantParams {
    fn default() -> Self {
        let p = ModelParams::default();
        Self {
            g: p.g,
            m_c: p.m_c,
            m: p.m,
            l: p.l,
        }
    }
}

impl PlantParams {
    /// As model parameters.
    pub fn model(&self) -> ModelParams {
        ModelParams {
            g: self.g,
            m_c: self.m_c,
            m: self.m,
            l: self.l,
        }
    }
}

fn positive(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bail!("{key} = {v}: must be a finite number > 0")
    }
}

fn finite(key: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        bail!("{key} = {v}: must be finite")
    }
}

impl Scenario {
    /// Parses and checks a scenario from TOML text.
    pub fn parse(text: &str) -> Result<Self> {
        let s: Scenario = toml::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Reads and checks the scenario in `path`.
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("in scenario {}", path.display()))
    }

    /// Checks the values that serde cannot: positive times and sizes, finite numbers.
    pub fn validate(&self) -> Result<()> {
        positive("stop_time", self.stop_time)?;
        positive("step_size", self.step_size)?;
        if self.step_size > self.stop_time {
            bail!(
                "step_size = {}: must not exceed stop_time = {}",
                self.step_size,
                self.stop_time
            );
        }
        whole_steps(self.stop_time, self.step_size)?;
        let i = &self.initial;
        for (k, v) in [
            ("initial.x1", i.x1),
            ("initial.x2", i.x2),
            ("initial.xc", i.xc),
            ("initial.vc", i.vc),
        ] {
            finite(k, v)?;
        }
        self.reference.validate()?;
        self.disturbance.validate()?;
        for (k, v) in &self.controller {
            if let StartValue::Real(x) = v {
                finite(&format!("controller.{k}"), *x)?;
            }
        }
        let p = &self.plant;
        if p.analytic_substeps == 0 {
            bail!("plant.analytic_substeps = 0: must be >= 1");
        }
        positive("plant.rapier.dt", p.rapier.dt)?;
        if p.rapier.substeps == 0 {
            bail!("plant.rapier.substeps = 0: must be >= 1");
        }
        if let Some([lo, hi]) = p.rapier.rail_limits {
            if !(lo.is_finite() && hi.is_finite() && lo < hi && (lo..=hi).contains(&i.xc)) {
                bail!(
                    "plant.rapier.rail_limits = [{lo}, {hi}]: must be finite, increasing and contain initial.xc"
                );
            }
        }
        for (k, v) in [
            ("plant.rapier.cart_friction", p.rapier.cart_friction),
            ("plant.rapier.joint_damping", p.rapier.joint_damping),
        ] {
            finite(k, v)?;
            if v < 0.0 {
                bail!("{k} = {v}: must be >= 0");
            }
        }
        self.validate_unmodelled()?;
        positive("plant.params.g", p.params.g)?;
        positive("plant.params.m_c", p.params.m_c)?;
        positive("plant.params.m", p.params.m)?;
        positive("plant.params.l", p.params.l)?;
        Ok(())
    }

    /// Checks `plant.actuator_lag` and `plant.cart_friction`: finite, >= 0, and within the RK4
    /// substep's stiffness limit ([`STIFFNESS`]).
    fn validate_unmodelled(&self) -> Result<()> {
        let p = &self.plant;
        for (k, v) in [
            ("plant.actuator_lag", p.actuator_lag),
            ("plant.cart_friction", p.cart_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("{k} = {v}: must be a finite number >= 0");
            }
        }
        let dt = self.step_size / f64::from(p.analytic_substeps);
        if p.actuator_lag > 0.0 && dt > STIFFNESS * p.actuator_lag {
            bail!(
                "plant.actuator_lag = {} s: shorter than half the RK4 substep step_size / \
                 analytic_substeps = {dt} s, which RK4 cannot follow; use 0 (no lag), a longer \
                 lag or more substeps",
                p.actuator_lag
            );
        }
        let m_c = p.params.m_c;
        if p.cart_friction * dt > STIFFNESS * FRICTION_VELOCITY * m_c {
            bail!(
                "plant.cart_friction = {} N: too stiff for the RK4 substep step_size / \
                 analytic_substeps = {dt} s (needs cart_friction * dt <= {STIFFNESS} * \
                 {FRICTION_VELOCITY} m/s * m_c = {} N s); use more substeps",
                p.cart_friction,
                STIFFNESS * FRICTION_VELOCITY * m_c
            );
        }
        Ok(())
    }

    /// Number of steps of the run (a whole number: [`Scenario::validate`] checks it).
    pub fn steps(&self) -> u64 {
        (self.stop_time / self.step_size).round() as u64
    }
}

/// Splits a `NAME=VALUE` assignment (of `--start`) into its trimmed name and value text.
pub fn split_assignment(s: &str) -> Result<(String, String)> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => bail!("--start {s}: expected NAME=VALUE"),
    }
}

/// Checks that `duration` (s) is a whole number of communication steps `step` (s), to 1e-9
/// relative: the communication points are `t0 + n h` and the last one is the stop time, never
/// a shorter step the user did not ask for. Returns the number of steps.
pub fn whole_steps(duration: f64, step: f64) -> Result<u64> {
    let n = duration / step;
    let whole = n.round();
    if !(whole >= 1.0 && (n - whole).abs() <= 1e-9 * whole) {
        bail!(
            "stop time {duration} s is {n} steps of {step} s, not a whole number: choose a step \
             size that divides it (e.g. {})",
            duration / n.ceil()
        );
    }
    Ok(whole as u64)
}

/// The quadratic stage cost `z' Q z + r u^2` of the `lqr` and `mpc` baselines.
///
/// The defaults are Bryson's rule for a tolerated angle error of 0.1 rad (`q_angle = 1/0.1^2`),
/// a tolerated rate error of 1 rad/s (`q_rate = 1`) and a tolerated force of 10 N, the project's
/// usual bound (`r = 1/10^2`). With the default model and a 1 ms step the gain is
/// `K = [110 N/rad, 15.8 N s/rad]` and the closed-loop poles lie at `-11.6 +- 3.5j` 1/s: about
/// twice as fast as the backstepping law with `c1 = c2 = 5` (error poles `-5 +- 1j` 1/s), with
/// four times its angle gain (28.5 N/rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Weight of the squared angle error, in 1/rad^2.
    pub q_angle: f64,
    /// Weight of the squared rate error, in 1/(rad/s)^2.
    pub q_rate: f64,
    /// Weight of the squared force, in 1/N^2.
    pub r: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            q_angle: 100.0,
            q_rate: 1.0,
            r: 0.01,
        }
    }
}

impl Weights {
    /// `Q = diag(q_angle, q_rate)`.
    pub fn q(&self) -> nalgebra::Matrix2<f64> {
        nalgebra::Matrix2::new(self.q_angle, 0.0, 0.0, self.q_rate)
    }
}

/// The velocity scale `v_s` of the smooth Coulomb friction `F_c tanh(vc / v_s)`, in m/s.
pub const FRICTION_VELOCITY: f64 = 1e-3;

/// The largest `dt / tau` and `F_c dt / (v_s m_c)` (dimensionless, `dt` the RK4 substep in s)
/// that a scenario may ask of the integrator (see the module documentation).
pub const STIFFNESS: f64 = 2.0;

#[cfg(test)]
mod whole_steps_tests {
    use super::whole_steps;

    #[test]
    fn a_step_that_divides_the_stop_time_gives_its_count() {
        assert_eq!(whole_steps(10.0, 1e-3).unwrap(), 10_000);
        assert_eq!(whole_steps(3.0, 0.1).unwrap(), 30);
        assert_eq!(whole_steps(1.0, 1.0).unwrap(), 1);
    }

    #[test]
    fn a_step_that_does_not_divide_it_is_refused_with_a_divisor() {
        let e = whole_steps(3.0, 0.7).unwrap_err().to_string();
        assert!(e.contains("not a whole number") && e.contains("0.6"), "{e}");
        assert!(whole_steps(10.0, 0.003).is_err());
        assert!(whole_steps(0.5, 1.0).is_err());
    }
}
