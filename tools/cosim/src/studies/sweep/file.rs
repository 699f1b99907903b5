//! The sweep file: its parameters and metrics, grids and seeded samples, and the scenario of a run.

use crate::baselines::ControllerKind;
use crate::scenario::{
    DisturbanceKind, DisturbanceSpec, Initial, MeasurementSpec, PlantKind, PlantSpec,
    ReferenceSpec, Scenario, StartValue,
};
use anyhow::{bail, ensure, Context, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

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
    /// A hash of the sweep's definition (description, sample, axes, tunings; FNV-1a 64 over
    /// their debug text), recorded in each shard's summary and partial rows: shards and partial
    /// rows of different sweeps are told apart by it.
    pub fn hash(&self) -> u64 {
        let text = format!(
            "{:?}",
            (&self.description, &self.sample, &self.axes, &self.tuning)
        );
        text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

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
        lqr_weights: crate::baselines::linear::Weights {
            r: lqr_r,
            ..crate::baselines::linear::Weights::default()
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
