//! The data the report writes as JSON (`results.json`, `cost.json`, `lag.json`, `tuning.json`,
//! `margins.json`, `robustness.json`, `delay.json`, `sensitivity.json`), and `Data`, everything
//! the text is written from.

use crate::master::evaluate::Outcome;
use crate::studies::roa::RoaMap;
pub use crate::studies::samples::{ControllerStats, Paired, SampleReport, SampleTuning};
use anyhow::Result;
use serde::Serialize;
use std::path::Path;

/// One row of `results.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    /// The shipped scenario's file stem.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// What the controller knows ([`crate::baselines::Knowledge::title`]).
    pub group: String,
    /// The plant's name.
    pub plant: String,
    /// Whether the pole fell (|x1| reached pi/2).
    pub fell: bool,
    /// 2 % settling time in s (null: never settled).
    pub settling_time: f64,
    /// Overshoot in % of the initial error.
    pub overshoot_percent: f64,
    /// Largest applied |u| in N.
    pub max_abs_u: f64,
    /// Time in s with the raw command, before any clipping, outside the bound.
    pub time_outside_bound: f64,
    /// RMS of x1 - x1d after 5 s in rad.
    pub rms_error_after_5s: f64,
    /// Integral of u^2 in N^2 s.
    pub integral_u2: f64,
    /// Largest |x1| in rad.
    pub max_abs_x1: f64,
    /// Time in s after which |x1 - x1d| stays within 0.02 rad (null: never).
    pub balance_time: f64,
}

/// One point of the network-lag study.
#[derive(Debug, Clone, Serialize)]
pub struct LagPoint {
    /// `prnn-abc-no-rls` or `exact-qp`.
    pub controller: String,
    /// Network rate in 1/s.
    pub prnn_rate: f64,
    /// Communication step in s.
    pub step_size: f64,
    /// The run's figures.
    pub outcome: Outcome,
}

/// One run of the tuning sweep on `regulation-0.2`.
#[derive(Debug, Clone, Serialize)]
pub struct TuningPoint {
    /// The controller's name.
    pub controller: String,
    /// `c1 = c2` (1/s) for the backstepping family, `r` (1/N^2) for LQR and MPC.
    pub gain_name: String,
    /// The gain's value.
    pub gain: f64,
    /// 2 % settling time in s.
    pub settling_time: f64,
    /// Integral of u^2 in N^2 s.
    pub integral_u2: f64,
    /// Whether the pole fell.
    pub fell: bool,
}

/// `tuning.json`: the Pareto fronts and the comparison at matched settling time.
#[derive(Debug, Clone, Serialize)]
pub struct Tuning {
    /// The settling time every controller is tuned to: `prnn-abc`'s at its default gains, in s.
    pub target_settling_time: f64,
    /// The gain sweep.
    pub points: Vec<TuningPoint>,
    /// Each controller tuned to the target within 2 % (absent if no gain in the searched range
    /// reaches it).
    pub matched: Vec<TuningPoint>,
    /// The faster target: the default `lqr`'s settling time, in s.
    pub fast_target_settling_time: f64,
    /// Each controller tuned to the faster target within 2 %.
    pub matched_fast: Vec<TuningPoint>,
}

/// One point of the network-rate sensitivity of `prnn-abc`.
#[derive(Debug, Clone, Serialize)]
pub struct SensitivityPoint {
    /// The robustness sample's variant.
    pub variant: String,
    /// Network rate in 1/s.
    pub prnn_rate: f64,
    /// Runs.
    pub runs: usize,
    /// Share balanced within 5 s.
    pub balanced_share: f64,
    /// Mean RMS error after 5 s of the runs that did not fall, in rad.
    pub mean_rms: f64,
    /// Its 95 % bootstrap interval.
    pub mean_rms_ci: [f64; 2],
}

/// The cost of one controller's period in this run.
#[derive(Debug, Clone, Serialize)]
pub struct Cost {
    /// The controller's name.
    pub controller: String,
    /// Wall time per period of `regulation-0.2` on one thread, the analytic plant's step and
    /// the master included, in ns (median of 3).
    pub ns_per_period: f64,
}

/// `value` as pretty-printed JSON with a final newline, in `path`.
pub(super) fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    crate::master::output::write_whole(
        path,
        (serde_json::to_string_pretty(value)? + "\n").as_bytes(),
    )
}

/// The margins of every loop at one tuning (`margins.json`).
#[derive(Debug, Clone, Serialize)]
pub struct MarginsAt {
    /// The tuning's name ([`SampleTuning::name`]).
    pub tuning: String,
    /// One entry per controller, in the report's order.
    pub controllers: Vec<crate::studies::margins::Margins>,
}

/// One point of the delay sweep.
#[derive(Debug, Clone, Serialize)]
pub struct DelayPoint {
    /// The tuning's name ([`SampleTuning::name`]).
    pub tuning: String,
    /// The measurement delay in s (whole communication steps of 1 ms).
    pub delay_s: f64,
    /// The same in ms.
    pub delay_ms: f64,
    /// Draws of the robustness sample (its first ones).
    pub draws: usize,
    /// Every controller's statistics at this delay.
    pub controllers: Vec<ControllerStats>,
}

/// Everything the text is written from: the settings it names and every study's data.
pub(super) struct Data<'a> {
    pub(super) quick: bool,
    pub(super) scenarios: &'a Path,
    pub(super) robustness: &'a Path,
    pub(super) fmu: &'a Path,
    pub(super) rows: &'a [ResultRow],
    pub(super) maps: &'a [RoaMap],
    pub(super) lag_rate: &'a [LagPoint],
    pub(super) lag_step: &'a [LagPoint],
    pub(super) samples: &'a [SampleReport],
    pub(super) tuning: &'a Tuning,
    pub(super) sensitivity: &'a [SensitivityPoint],
    pub(super) costs: &'a [Cost],
    pub(super) front: &'a [ControllerStats],
    pub(super) delays: &'a [DelayPoint],
    pub(super) margins: &'a [MarginsAt],
}

impl Data<'_> {
    pub(super) fn sample(&self, name: &str) -> Option<&SampleReport> {
        self.samples.iter().find(|s| s.name == name)
    }
    pub(super) fn stats(&self, sample: &str, c: &str) -> Option<&ControllerStats> {
        self.sample(sample)?
            .controllers
            .iter()
            .find(|s| s.controller == c)
    }
    pub(super) fn map(&self, c: &str, e: f64, d: f64) -> Option<&RoaMap> {
        self.maps
            .iter()
            .find(|m| m.controller == c && m.model_error == e && m.disturbance == d)
    }
    pub(super) fn result(&self, s: &str, c: &str, p: &str) -> Option<&ResultRow> {
        self.rows
            .iter()
            .find(|r| r.scenario == s && r.controller == c && r.plant == p)
    }
    pub(super) fn matched(&self, c: &str) -> Option<&TuningPoint> {
        self.tuning.matched.iter().find(|p| p.controller == c)
    }
    pub(super) fn matched_fast(&self, c: &str) -> Option<&TuningPoint> {
        self.tuning.matched_fast.iter().find(|p| p.controller == c)
    }
}
