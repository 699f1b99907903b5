//! Sweeps: many closed-loop runs described by a TOML file, run in parallel, optionally as one
//! shard of a batch job, and the merge of shards.
//!
//! ```toml
//! description = "what the sweep shows"
//! # Without `runs`: a grid, every combination of the lists below (the last key varies fastest).
//! # With `runs` (and `seed`): a seeded random sample of `runs` draws; a list of numbers is then
//! # a uniform choice among its values and { min = .., max = .. } a uniform draw, while a list of
//! # names (controller, plant) is crossed with the sample: every draw runs with each of them.
//! runs = 10000
//! seed = 1
//!
//! [parameters]          # a value (fixed), a list, or { min, max } (samples only)
//! controller = ["prnn-abc", "exact-qp"]
//! plant = "analytic"    # analytic or rapier
//! x1 = { min = -0.5, max = 0.5 }
//!
//! [tuning.lqr]          # optional: fixed values for one controller's runs only
//! lqr_r = 0.949
//! [tuning.prnn-abc]
//! c1 = 3.0
//! c2 = 3.0
//! ```
//!
//! A `[tuning.<controller>]` table replaces, in that controller's runs only, the values of the
//! parameters it names (numbers, not `controller` or `plant`), after the draw: the drawn values
//! of every other parameter are the same as without it, so controllers tuned to different gains
//! still meet the same draws. `runs.csv` shows the values each run used.
//!
//! The parameters, in the order of the columns of `runs.csv`, with their defaults:
//! `controller` (`prnn-abc`, see [`crate::controllers`]), `plant` (`analytic`), `x1` (0.2 rad),
//! `x2` (0 rad/s), `model_error` (0: the controller's `m_c`, `m`, `l` are `1 + model_error`
//! times the plant's), `u_max` (10 N; the bound is `[-u_max, u_max]`), `c1`, `c2` (5 1/s),
//! `prnn_rate` (1000 1/s), `step_size` (0.001 s), `disturbance` (0 rad/s^2: the amplitude of
//! `d = disturbance sin(disturbance_omega t)`), `disturbance_omega` (2 rad/s), `stop_time` (10 s),
//! `analytic_substeps` (4), `model_error_m_c`, `model_error_m`, `model_error_l` (0: each scales
//! one parameter of the controller's model by `1 + e` on top of `model_error`, so that
//! `m/(m_c+m)` is wrong too), `disturbance_constant` (0 rad/s^2: a constant `d` from t = 0; not
//! with `disturbance`), `noise_x1` (0 rad), `noise_x2` (0 rad/s), `noise_x2_dot` (0 rad/s^2: the
//! standard deviations of white Gaussian noise on what the controller measures), `delay` (0: whole
//! communication steps by which the measurement lags) and `acceleration_source` (0: the
//! estimators' finite difference, 1: the measured `x2_dot`), `lqr_r` (0.01 1/N^2: the force
//! weight of the `lqr` and `mpc` baselines, see [`crate::linear::Weights`]), `actuator_lag` (0 s:
//! the time constant of a first-order lag between the command and the force on the cart) and
//! `cart_friction` (0 N: a Coulomb friction force at the cart, smoothed as `F_c tanh(vc / v_s)`
//! with `v_s = 1e-3 m/s`); the last two are dynamics no controller models, on the analytic plant
//! only (the scenario's `plant.actuator_lag` and `plant.cart_friction`, see
//! [`crate::unmodelled`]; a rapier run with either nonzero is an error).
//!
//! The values of a sample's draw are drawn one parameter after the other in this order, one
//! number each whether the parameter varies or not, so a parameter appended at the end leaves
//! every earlier column of every run as it was.
//!
//! The noise of a sample's draw is seeded from `(seed, draw)`, so every controller of a draw sees
//! the same noise sequence; in a grid every run sees the sequence of seed 0.
//!
//! In a sample with `C` combinations of the name lists, run `i` is draw `i / C` with combination
//! `i mod C`; a draw's values come from a generator seeded with `(seed, draw)` only, so a run is
//! the same whichever shard or thread runs it, and every controller sees the same draws. Shard
//! `K/N` holds the runs with `(i + floor(i / N)) mod N = K`: every part gets the same number of
//! runs (to one), and since the assignment shifts by one every `N` ids, a part does not hold
//! one controller only when the number of controllers divides `N`.

use crate::controllers::ControllerKind;
use crate::evaluate::{evaluate, evaluate_pair, Outcome};
use crate::fmi_import::Fmu;
use crate::scenario::{
    DisturbanceKind, DisturbanceSpec, Initial, MeasurementSpec, PlantKind, PlantSpec,
    ReferenceSpec, Scenario, StartValue,
};
use anyhow::{bail, ensure, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The parameters of a run in column order, with their defaults.
pub const PARAMETERS: [(&str, Value); 26] = [
    ("controller", Value::Text("prnn-abc")),
    ("plant", Value::Text("analytic")),
    ("x1", Value::Num(0.2)),
    ("x2", Value::Num(0.0)),
    ("model_error", Value::Num(0.0)),
    ("u_max", Value::Num(10.0)),
    ("c1", Value::Num(5.0)),
    ("c2", Value::Num(5.0)),
    ("prnn_rate", Value::Num(1000.0)),
    ("step_size", Value::Num(0.001)),
    ("disturbance", Value::Num(0.0)),
    ("disturbance_omega", Value::Num(2.0)),
    ("stop_time", Value::Num(10.0)),
    ("analytic_substeps", Value::Num(4.0)),
    ("model_error_m_c", Value::Num(0.0)),
    ("model_error_m", Value::Num(0.0)),
    ("model_error_l", Value::Num(0.0)),
    ("disturbance_constant", Value::Num(0.0)),
    ("noise_x1", Value::Num(0.0)),
    ("noise_x2", Value::Num(0.0)),
    ("noise_x2_dot", Value::Num(0.0)),
    ("delay", Value::Num(0.0)),
    ("acceleration_source", Value::Num(0.0)),
    ("lqr_r", Value::Num(0.01)),
    // Appended after every earlier parameter: each axis draws one number in column order, so a
    // sample's earlier columns keep their values.
    ("actuator_lag", Value::Num(0.0)),
    ("cart_friction", Value::Num(0.0)),
];

/// The metric columns of `runs.csv`, after the parameters.
pub const METRICS: [&str; 10] = [
    "fell",
    "settling_time",
    "overshoot_percent",
    "max_abs_u",
    "time_outside_bound",
    "rms_error_after_5s",
    "integral_u2",
    "max_abs_x1",
    "balance_time",
    "periods",
];

/// A default parameter value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A number.
    Num(f64),
    /// A name.
    Text(&'static str),
}

/// A parameter value of a run.
#[derive(Debug, Clone, PartialEq)]
pub enum RunValue {
    /// A number.
    Num(f64),
    /// A name.
    Text(String),
}

impl std::fmt::Display for RunValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Num(v) => write!(f, "{v:?}"),
            Self::Text(s) => write!(f, "{s}"),
        }
    }
}

/// How one parameter varies.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// One value for every run.
    Fixed(RunValue),
    /// Grid: each value in turn; sample: a uniform choice.
    List(Vec<RunValue>),
    /// Samples only: a uniform draw from `[min, max]`.
    Range(f64, f64),
}

/// A sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// What the sweep shows.
    pub description: String,
    /// `Some((runs, seed))` for a random sample, `None` for a grid.
    pub sample: Option<(usize, u64)>,
    /// One axis per parameter, in [`PARAMETERS`] order.
    pub axes: Vec<Axis>,
    /// Per controller name: the parameters (index in [`PARAMETERS`], value) its runs take
    /// instead of the axes' (the `[tuning.<controller>]` tables).
    pub tuning: BTreeMap<String, Vec<(usize, f64)>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    description: String,
    runs: Option<usize>,
    seed: Option<u64>,
    #[serde(default)]
    parameters: BTreeMap<String, toml::Value>,
    #[serde(default)]
    tuning: BTreeMap<String, BTreeMap<String, toml::Value>>,
}

fn run_value(key: &str, v: &toml::Value) -> Result<RunValue> {
    let text = PARAMETERS
        .iter()
        .any(|(k, d)| *k == key && matches!(d, Value::Text(_)));
    match (v, text) {
        (toml::Value::String(s), true) => Ok(RunValue::Text(s.clone())),
        (toml::Value::Float(x), false) if x.is_finite() => Ok(RunValue::Num(*x)),
        (toml::Value::Integer(x), false) => Ok(RunValue::Num(*x as f64)),
        (_, true) => bail!("parameters.{key}: expected a name, got {v}"),
        (_, false) => bail!("parameters.{key}: expected a finite number, got {v}"),
    }
}

impl Sweep {
    /// Parses a sweep from TOML text.
    pub fn parse(text: &str) -> Result<Self> {
        let f: SweepFile = toml::from_str(text)?;
        for key in f.parameters.keys() {
            if !PARAMETERS.iter().any(|(k, _)| k == key) {
                let names: Vec<_> = PARAMETERS.iter().map(|(k, _)| *k).collect();
                bail!(
                    "parameters.{key}: unknown parameter (known: {})",
                    names.join(", ")
                );
            }
        }
        let sample = match (f.runs, f.seed) {
            (Some(runs), seed) => Some((runs, seed.unwrap_or(0))),
            (None, Some(_)) => bail!("seed: only used with runs (a random sample)"),
            (None, None) => None,
        };
        let mut axes = Vec::new();
        for (key, default) in PARAMETERS {
            let axis = match f.parameters.get(key) {
                None => Axis::Fixed(match default {
                    Value::Num(x) => RunValue::Num(x),
                    Value::Text(s) => RunValue::Text(s.to_string()),
                }),
                Some(toml::Value::Array(values)) => {
                    ensure!(!values.is_empty(), "parameters.{key}: empty list");
                    Axis::List(
                        values
                            .iter()
                            .map(|v| run_value(key, v))
                            .collect::<Result<_>>()?,
                    )
                }
                Some(toml::Value::Table(t)) => {
                    ensure!(
                        sample.is_some(),
                        "parameters.{key}: {{ min, max }} needs runs (a random sample)"
                    );
                    let get = |k: &str| match t.get(k) {
                        Some(v) => match run_value(key, v)? {
                            RunValue::Num(x) => Ok(x),
                            RunValue::Text(_) => bail!("parameters.{key}.{k}: expected a number"),
                        },
                        None => bail!("parameters.{key}: {k} missing"),
                    };
                    ensure!(
                        t.len() == 2,
                        "parameters.{key}: a range has exactly min and max"
                    );
                    let (lo, hi) = (get("min")?, get("max")?);
                    ensure!(lo <= hi, "parameters.{key}: min > max");
                    Axis::Range(lo, hi)
                }
                Some(v) => Axis::Fixed(run_value(key, v)?),
            };
            axes.push(axis);
        }
        let mut tuning = BTreeMap::new();
        for (name, table) in &f.tuning {
            let kind: ControllerKind = name
                .parse()
                .with_context(|| format!("tuning.{name}: not a controller"))?;
            let mut set = Vec::new();
            for (key, v) in table {
                let index = PARAMETERS
                    .iter()
                    .position(|(k, d)| k == key && matches!(d, Value::Num(_)))
                    .with_context(|| {
                        format!("tuning.{name}.{key}: not a numeric parameter of a run")
                    })?;
                match run_value(key, v)
                    .with_context(|| format!("tuning.{name}.{key}: expected a finite number"))?
                {
                    RunValue::Num(x) => set.push((index, x)),
                    RunValue::Text(_) => bail!("tuning.{name}.{key}: expected a number"),
                }
            }
            tuning.insert(kind.name().to_string(), set);
        }
        let sweep = Self {
            description: f.description,
            sample,
            axes,
            tuning,
        };
        // Every name in the controller and plant lists is checked now, not when its run comes.
        for (k, key) in [(0, "controller"), (1, "plant")] {
            let values = match &sweep.axes[k] {
                Axis::List(v) => v.clone(),
                Axis::Fixed(v) => vec![v.clone()],
                Axis::Range(..) => bail!("parameters.{key}: a name, not a range"),
            };
            for v in values {
                let text = match v {
                    RunValue::Text(s) => s,
                    RunValue::Num(x) => x.to_string(),
                };
                let parsed = if k == 0 {
                    text.parse::<ControllerKind>().map(drop)
                } else {
                    text.parse::<PlantKind>().map(drop)
                };
                parsed.with_context(|| format!("parameters.{key}"))?;
            }
        }
        let listed: Vec<String> = match &sweep.axes[0] {
            Axis::List(v) => v.iter().map(|x| x.to_string()).collect(),
            Axis::Fixed(v) => vec![v.to_string()],
            Axis::Range(..) => Vec::new(),
        };
        for name in sweep.tuning.keys() {
            ensure!(
                listed.iter().any(|c| c == name),
                "tuning.{name}: the controller is not in parameters.controller"
            );
        }
        // Every run must make a valid scenario; check the grid's or the sample's first few.
        for i in 0..sweep.len().min(64) {
            sweep.scenario(i).with_context(|| format!("run {i}"))?;
        }
        Ok(sweep)
    }

    /// Reads the sweep in `path`.
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("in sweep {}", path.display()))
    }

    /// The number of runs.
    pub fn len(&self) -> usize {
        match self.sample {
            Some((runs, _)) => runs * self.crossed(),
            None => self
                .axes
                .iter()
                .map(|a| match a {
                    Axis::List(v) => v.len(),
                    _ => 1,
                })
                .product(),
        }
    }

    /// A sample's combinations of the name lists (1 for a grid).
    fn crossed(&self) -> usize {
        self.axes
            .iter()
            .map(|a| match a {
                Axis::List(v) if matches!(v[0], RunValue::Text(_)) && self.sample.is_some() => {
                    v.len()
                }
                _ => 1,
            })
            .product()
    }

    /// Whether the sweep has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The parameter values of run `i`, in [`PARAMETERS`] order (with its controller's
    /// `[tuning]` values).
    pub fn values(&self, i: usize) -> Vec<RunValue> {
        let mut values = self.drawn_values(i);
        if let Some(set) = self.tuning.get(&values[0].to_string()) {
            for &(k, x) in set {
                values[k] = RunValue::Num(x);
            }
        }
        values
    }

    /// The values of run `i` from the axes alone.
    fn drawn_values(&self, i: usize) -> Vec<RunValue> {
        match self.sample {
            None => {
                let mut rest = i;
                let mut values = vec![RunValue::Num(0.0); self.axes.len()];
                for (slot, axis) in values.iter_mut().zip(&self.axes).rev() {
                    *slot = match axis {
                        Axis::Fixed(v) => v.clone(),
                        Axis::List(list) => {
                            let v = list[rest % list.len()].clone();
                            rest /= list.len();
                            v
                        }
                        Axis::Range(lo, _) => RunValue::Num(*lo),
                    };
                }
                values
            }
            Some((_, seed)) => {
                let crossed = self.crossed();
                let (draw, mut combination) = (i / crossed, i % crossed);
                let mut rng = SplitMix64::new(seed, draw as u64);
                let mut values: Vec<RunValue> = self
                    .axes
                    .iter()
                    .map(|axis| {
                        let u = rng.next_unit();
                        match axis {
                            Axis::Fixed(v) => v.clone(),
                            Axis::List(list) if matches!(list[0], RunValue::Text(_)) => {
                                list[0].clone()
                            }
                            Axis::List(list) => {
                                list[((u * list.len() as f64) as usize).min(list.len() - 1)].clone()
                            }
                            Axis::Range(lo, hi) => RunValue::Num(lo + (hi - lo) * u),
                        }
                    })
                    .collect();
                // The crossed name lists, the last one varying fastest.
                for (slot, axis) in values.iter_mut().zip(&self.axes).rev() {
                    if let Axis::List(list) = axis {
                        if matches!(list[0], RunValue::Text(_)) {
                            *slot = list[combination % list.len()].clone();
                            combination /= list.len();
                        }
                    }
                }
                values
            }
        }
    }

    /// The draw of run `i` in a sample (its index in a grid): the runs of one draw share every
    /// drawn value and the noise sequence.
    pub fn draw(&self, i: usize) -> usize {
        match self.sample {
            Some(_) => i / self.crossed(),
            None => i,
        }
    }

    /// The controller, plant and scenario of run `i`.
    pub fn scenario(&self, i: usize) -> Result<(ControllerKind, PlantKind, Scenario)> {
        let (kind, plant, mut scenario) = run_scenario(&self.values(i))?;
        if let Some((_, seed)) = self.sample {
            let draw = (i / self.crossed()) as u64;
            scenario.measurement.seed = SplitMix64::new(seed ^ NOISE_STREAM, draw).next_u64();
        }
        Ok((kind, plant, scenario))
    }
}

/// The controller, plant and scenario for parameter values in [`PARAMETERS`] order.
pub fn run_scenario(values: &[RunValue]) -> Result<(ControllerKind, PlantKind, Scenario)> {
    let text = |i: usize| match &values[i] {
        RunValue::Text(s) => s.clone(),
        RunValue::Num(x) => x.to_string(),
    };
    let num = |i: usize| match &values[i] {
        RunValue::Num(x) => *x,
        RunValue::Text(_) => f64::NAN,
    };
    let controller: ControllerKind = text(0).parse()?;
    let plant: PlantKind = text(1).parse()?;
    let truth = prnn_abc::ModelParams::default();
    let e = num(4);
    ensure!(e > -1.0, "model_error = {e}: must be > -1");
    let (e_mc, e_m, e_l) = (num(14), num(15), num(16));
    for (name, v) in [
        ("model_error_m_c", e_mc),
        ("model_error_m", e_m),
        ("model_error_l", e_l),
    ] {
        ensure!(v > -1.0, "{name} = {v}: must be > -1");
    }
    let constant = num(17);
    let amplitude = num(10);
    ensure!(
        constant == 0.0 || amplitude == 0.0,
        "disturbance = {amplitude} and disturbance_constant = {constant}: give one of them"
    );
    let noise = [
        ("noise_x1", num(18)),
        ("noise_x2", num(19)),
        ("noise_x2_dot", num(20)),
    ];
    for (name, v) in noise {
        ensure!(v >= 0.0, "{name} = {v}: a standard deviation must be >= 0");
    }
    let delay = num(21);
    ensure!(
        (0.0..=1000.0).contains(&delay) && delay.fract() == 0.0,
        "delay = {delay}: a whole number of steps from 0 to 1000"
    );
    let lqr_r = num(23);
    ensure!(lqr_r > 0.0, "lqr_r = {lqr_r}: must be > 0");
    let (actuator_lag, cart_friction) = (num(24), num(25));
    let source = num(22);
    ensure!(
        source == 0.0 || source == 1.0,
        "acceleration_source = {source}: 0 (finite difference) or 1 (measured)"
    );
    let u_max = num(5);
    ensure!(u_max > 0.0, "u_max = {u_max}: must be > 0");
    let substeps = num(13);
    ensure!(
        substeps >= 1.0 && substeps.fract() == 0.0,
        "analytic_substeps = {substeps}: must be a whole number >= 1"
    );
    let mut c = BTreeMap::new();
    for (k, v) in [
        ("u_min", -u_max),
        ("u_max", u_max),
        ("c1", num(6)),
        ("c2", num(7)),
        ("prnn_rate", num(8)),
        ("m_c", truth.m_c * (1.0 + e) * (1.0 + e_mc)),
        ("m", truth.m * (1.0 + e) * (1.0 + e_m)),
        ("l", truth.l * (1.0 + e) * (1.0 + e_l)),
    ] {
        c.insert(k.to_string(), StartValue::Real(v));
    }
    if source == 1.0 {
        c.insert("acceleration_source".into(), StartValue::Integer(1));
    }
    let scenario = Scenario {
        description: String::new(),
        stop_time: num(12),
        step_size: num(9),
        initial: Initial {
            x1: num(2),
            x2: num(3),
            xc: 0.0,
            vc: 0.0,
        },
        reference: ReferenceSpec::default(),
        disturbance: if constant != 0.0 {
            DisturbanceSpec {
                kind: DisturbanceKind::Step,
                amplitude: None,
                omega: None,
                time: Some(0.0),
                value: Some(constant),
            }
        } else if amplitude == 0.0 {
            DisturbanceSpec::default()
        } else {
            DisturbanceSpec {
                kind: DisturbanceKind::Sine,
                amplitude: Some(amplitude),
                omega: Some(num(11)),
                time: None,
                value: None,
            }
        },
        controller: c,
        plant: PlantSpec {
            kind: plant,
            analytic_substeps: substeps as u32,
            actuator_lag,
            cart_friction,
            ..PlantSpec::default()
        },
        measurement: MeasurementSpec {
            noise_x1: num(18),
            noise_x2: num(19),
            noise_x2_dot: num(20),
            delay: delay as u32,
            seed: 0,
        },
        lqr_weights: crate::linear::Weights {
            r: lqr_r,
            ..crate::linear::Weights::default()
        },
    };
    scenario.validate()?;
    scenario
        .plant
        .check_unmodelled_supported(plant, "the rapier plant")?;
    Ok((controller, plant, scenario))
}

/// Mixed into a sample's seed for its noise, so that the noise of a draw is a stream of its own,
/// not the one its values are drawn from.
const NOISE_STREAM: u64 = 0x6e6f_6973_6500_0001;

/// SplitMix64 (Steele, Lea, Flood 2014), seeded from the sweep's seed and the run's index.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64, run: u64) -> Self {
        let mut g = Self(seed ^ 0x6a09_e667_f3bc_c909);
        let s = g.next_u64() ^ run.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        Self(s)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Which part of a sweep to run: the runs with `(id + floor(id / count)) mod count = index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This part, from 0 to `count - 1`.
    pub index: usize,
    /// The number of parts.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        let (k, n) = s
            .split_once('/')
            .with_context(|| format!("--shard {s}: expected K/N"))?;
        Shard::new(k.trim().parse()?, n.trim().parse()?)
    }
}

impl Shard {
    /// Shard `index` of `count`; fails unless `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self> {
        ensure!(
            count >= 1 && index < count,
            "shard {index}/{count}: need 0 <= K < N"
        );
        Ok(Self { index, count })
    }

    /// The shard from the batch system's environment, if any: a Slurm job array
    /// (`SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX` of `count`, given on the command line).
    pub fn from_env(
        env: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Option<Self>> {
        let num = |name: &str| -> Result<Option<usize>> {
            env(name)
                .map(|v| v.trim().parse().with_context(|| format!("{name} = {v}")))
                .transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = match num("SLURM_ARRAY_TASK_COUNT")? {
                Some(n) => n,
                None => count.context(
                    "SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT; give --shards N",
                )?,
            };
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            ensure!(
                id >= min,
                "SLURM_ARRAY_TASK_ID {id} < SLURM_ARRAY_TASK_MIN {min}"
            );
            return Shard::new(id - min, n).map(Some);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let n = count
                .context("JOB_COMPLETION_INDEX is set: give the Job's completions as --shards N")?;
            return Shard::new(index, n).map(Some);
        }
        Ok(None)
    }

    /// Whether run `id` belongs to this shard.
    pub fn contains(&self, id: usize) -> bool {
        (id + id / self.count) % self.count == self.index
    }
}

/// Aggregates of one controller over a sweep.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct ControllerSummary {
    /// Runs.
    pub runs: usize,
    /// Runs in which the pole fell.
    pub fell: usize,
    /// Fraction of runs balanced within 5 s (not fallen, `balance_time <= 5` s).
    pub success_rate: f64,
    /// Mean of `rms_error_after_5s` over the runs in which the pole did not fall, in rad.
    pub mean_rms_error_after_5s: f64,
    /// Largest `rms_error_after_5s` over the runs in which the pole did not fall, in rad.
    pub max_rms_error_after_5s: f64,
    /// Largest `time_outside_bound` of the raw command, in s.
    pub max_time_outside_bound: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// The sweep's description.
    pub description: String,
    /// Runs of the whole sweep.
    pub total_runs: usize,
    /// The part run here (`None`: the whole sweep, or a merge).
    pub shard: Option<Shard>,
    /// Runs in this folder.
    pub runs: usize,
    /// Control periods simulated, in total.
    pub periods: u64,
    /// Wall time in s (a merge: the sum over its parts).
    pub wall_time_s: f64,
    /// Worker threads (a merge: the most of its parts).
    pub threads: usize,
    /// Control periods per second of wall time.
    pub periods_per_second: f64,
    /// Aggregates per controller.
    pub controllers: BTreeMap<String, ControllerSummary>,
}

/// The header of `runs.csv`.
pub fn header() -> Vec<String> {
    std::iter::once("id")
        .chain(PARAMETERS.iter().map(|(k, _)| *k))
        .chain(METRICS)
        .map(String::from)
        .collect()
}

fn row(id: usize, values: &[RunValue], o: &Outcome) -> Vec<String> {
    let mut r = vec![id.to_string()];
    r.extend(values.iter().map(|v| v.to_string()));
    // `{:?}` of an f64 is its shortest round-trip form, with an exponent for small and large
    // magnitudes.
    r.extend([
        o.fell.to_string(),
        format!("{:?}", o.settling_time),
        format!("{:?}", o.overshoot_percent),
        format!("{:?}", o.max_abs_u),
        format!("{:?}", o.time_outside_bound),
        format!("{:?}", o.rms_error_after_5s),
        format!("{:?}", o.integral_u2),
        format!("{:?}", o.max_abs_x1),
        format!("{:?}", o.balance_time),
        o.periods.to_string(),
    ]);
    r
}

/// The per-controller aggregates of `runs.csv` rows.
pub fn aggregate(
    header: &[String],
    rows: &[Vec<String>],
) -> Result<BTreeMap<String, ControllerSummary>> {
    let col = |name: &str| {
        header
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("runs.csv has no column {name}"))
    };
    let (c, fell, bal, rms, out) = (
        col("controller")?,
        col("fell")?,
        col("balance_time")?,
        col("rms_error_after_5s")?,
        col("time_outside_bound")?,
    );
    // (summary, balanced runs, sum and count of the RMS errors of the runs that did not fall)
    let mut map: BTreeMap<String, (ControllerSummary, usize, f64, usize)> = BTreeMap::new();
    for r in rows {
        let f = |i: usize| r[i].parse::<f64>().unwrap_or(f64::NAN);
        let entry = map.entry(r[c].clone()).or_default();
        entry.0.runs += 1;
        let fallen = r[fell] == "true";
        entry.0.fell += usize::from(fallen);
        entry.0.max_time_outside_bound = entry.0.max_time_outside_bound.max(f(out));
        if !fallen && f(bal) <= 5.0 {
            entry.1 += 1;
        }
        let e = f(rms);
        if !fallen && e.is_finite() {
            entry.2 += e;
            entry.3 += 1;
            entry.0.max_rms_error_after_5s = entry.0.max_rms_error_after_5s.max(e);
        }
    }
    Ok(map
        .into_iter()
        .map(|(k, (mut s, ok, sum, n))| {
            s.success_rate = ok as f64 / s.runs as f64;
            s.mean_rms_error_after_5s = if n > 0 { sum / n as f64 } else { f64::NAN };
            (k, s)
        })
        .collect())
}

fn write_rows(path: &Path, header: &[String], rows: &[Vec<String>]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record(header)?;
    for r in rows {
        w.write_record(r)?;
    }
    w.flush()?;
    Ok(())
}

/// Reads `runs.csv`: its header and rows.
pub fn read_rows(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = r.headers()?.iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| Ok(rec?.iter().map(String::from).collect()))
        .collect::<Result<Vec<Vec<String>>>>()
        .with_context(|| format!("reading {}", path.display()))?;
    Ok((header, rows))
}

fn write_summary(path: &Path, s: &Summary) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(s)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct Options {
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// The part to run (`None`: all of it).
    pub shard: Option<Shard>,
    /// The packaged FMU for the PRNN-ABC rows (needed only if the sweep has them).
    pub fmu: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
}

/// The parameter values and the outcome of each run.
pub type RunOutcomes = Vec<(Vec<RunValue>, Outcome)>;

/// The outcomes of the runs `ids` of `sweep`, in parallel on `threads` workers (each worker
/// runs its runs one after another, each with its own FMU instance). `fmu` is needed for the
/// PRNN-ABC runs.
pub fn run_ids(
    sweep: &Sweep,
    ids: &[usize],
    fmu: Option<&Fmu>,
    threads: Option<usize>,
    progress: Option<&ProgressBar>,
) -> Result<RunOutcomes> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    // Runs go in pairs, each pair in lockstep on one thread (evaluate_pair: the two plants'
    // integrators overlap in the processor); every run's figures are those it gives alone.
    let pairs: Vec<RunOutcomes> = pool.install(|| {
        ids.par_chunks(2)
            .map(|pair| {
                let runs = pair
                    .iter()
                    .map(|&id| {
                        // The scenario of the run, its noise seeded from the draw.
                        let (kind, plant, scenario) =
                            sweep.scenario(id).with_context(|| format!("run {id}"))?;
                        Ok((id, kind, plant, scenario))
                    })
                    .collect::<Result<Vec<_>>>()?;
                let outcomes = match runs.as_slice() {
                    [(ia, ka, pa, sa), (ib, kb, pb, sb)] => {
                        let (a, b) = evaluate_pair((*ka, sa, *pa), (*kb, sb, *pb), fmu, true)
                            .with_context(|| format!("runs {ia} and {ib}"))?;
                        vec![a, b]
                    }
                    runs => runs
                        .iter()
                        .map(|(id, kind, plant, scenario)| {
                            evaluate(*kind, fmu, scenario, *plant, true, &mut |_| {})
                                .with_context(|| format!("run {id}"))
                        })
                        .collect::<Result<Vec<_>>>()?,
                };
                if let Some(p) = progress {
                    p.inc(pair.len() as u64);
                }
                Ok(pair
                    .iter()
                    .map(|&id| sweep.values(id))
                    .zip(outcomes)
                    .collect())
            })
            .collect::<Result<_>>()
    })?;
    Ok(pairs.into_iter().flatten().collect())
}

/// Runs `sweep` (or its shard) and writes `out/runs.csv` and `out/summary.json`.
pub fn run(sweep: &Sweep, out: &Path, options: &Options) -> Result<Summary> {
    run_with_outcomes(sweep, out, options).map(|(summary, _)| summary)
}

/// [`run`], also returning every run's values and outcome in run order.
pub fn run_with_outcomes(
    sweep: &Sweep,
    out: &Path,
    options: &Options,
) -> Result<(Summary, RunOutcomes)> {
    let ids: Vec<usize> = (0..sweep.len())
        .filter(|&i| options.shard.is_none_or(|s| s.contains(i)))
        .collect();
    let needs_fmu = (0..sweep.len())
        .any(|i| run_scenario(&sweep.values(i)).is_ok_and(|(k, _, _)| k.rls_mode().is_some()));
    let fmu = match (&options.fmu, needs_fmu) {
        (Some(p), true) => Some(Fmu::load(p)?),
        (None, true) => bail!("the sweep has PRNN-ABC runs: give the packaged FMU"),
        _ => None,
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let bar = options.progress.then(|| {
        let b = ProgressBar::new(ids.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
                .expect("a valid template"),
        );
        b
    });
    let started = Instant::now();
    let threads = options.threads.unwrap_or_else(rayon::current_num_threads);
    let outcomes = run_ids(sweep, &ids, fmu.as_ref(), Some(threads), bar.as_ref())?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let header = header();
    let rows: Vec<Vec<String>> = ids
        .iter()
        .zip(&outcomes)
        .map(|(&id, (values, o))| row(id, values, o))
        .collect();
    write_rows(&out.join("runs.csv"), &header, &rows)?;
    let periods: u64 = outcomes.iter().map(|(_, o)| o.periods).sum();
    let summary = Summary {
        description: sweep.description.clone(),
        total_runs: sweep.len(),
        shard: options.shard,
        runs: rows.len(),
        periods,
        wall_time_s: wall,
        threads,
        periods_per_second: periods as f64 / wall,
        controllers: aggregate(&header, &rows)?,
    };
    write_summary(&out.join("summary.json"), &summary)?;
    Ok((summary, outcomes))
}

/// Joins the shards in `dirs` (each with `runs.csv` and `summary.json`) into `out`; fails on a
/// missing or repeated run, or on shards of different sweeps.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Summary> {
    ensure!(!dirs.is_empty(), "sweep-merge: no folders given");
    let mut header: Option<Vec<String>> = None;
    let mut by_id: BTreeMap<usize, (Vec<String>, usize)> = BTreeMap::new();
    let mut total = None;
    let (mut periods, mut wall, mut threads) = (0u64, 0.0, 0usize);
    let mut description = String::new();
    for (n, dir) in dirs.iter().enumerate() {
        let text = std::fs::read_to_string(dir.join("summary.json"))
            .with_context(|| format!("reading {}", dir.join("summary.json").display()))?;
        let s: Summary = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", dir.join("summary.json").display()))?;
        match total {
            None => total = Some(s.total_runs),
            Some(t) => ensure!(
                t == s.total_runs,
                "{}: a sweep of {} runs, the first folder's has {t}",
                dir.display(),
                s.total_runs
            ),
        }
        description = s.description.clone();
        periods += s.periods;
        wall += s.wall_time_s;
        threads = threads.max(s.threads);
        let (h, rows) = read_rows(&dir.join("runs.csv"))?;
        match &header {
            None => header = Some(h),
            Some(first) => ensure!(
                *first == h,
                "{}: runs.csv has other columns than {}",
                dir.display(),
                dirs[0].display()
            ),
        }
        for r in rows {
            let id: usize = r
                .first()
                .and_then(|v| v.parse().ok())
                .with_context(|| format!("{}: a row without an id", dir.display()))?;
            if let Some((_, other)) = by_id.insert(id, (r, n)) {
                bail!(
                    "run {id} appears twice: in {} and in {}",
                    dirs[other].display(),
                    dir.display()
                );
            }
        }
    }
    let total = total.expect("at least one folder");
    let present: BTreeSet<usize> = by_id.keys().copied().collect();
    let missing: Vec<usize> = (0..total).filter(|i| !present.contains(i)).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        bail!(
            "{} of {total} runs are missing (first: {})",
            missing.len(),
            shown.join(", ")
        );
    }
    if let Some(&extra) = present.iter().find(|&&i| i >= total) {
        bail!("run {extra} is not part of a sweep of {total} runs");
    }
    let header = header.expect("at least one folder");
    let rows: Vec<Vec<String>> = by_id.into_values().map(|(r, _)| r).collect();
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
    write_rows(&out.join("runs.csv"), &header, &rows)?;
    let summary = Summary {
        description,
        total_runs: total,
        shard: None,
        runs: rows.len(),
        periods,
        wall_time_s: wall,
        threads,
        periods_per_second: periods as f64 / wall,
        controllers: aggregate(&header, &rows)?,
    };
    write_summary(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
