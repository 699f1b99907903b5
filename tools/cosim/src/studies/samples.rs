//! The report's Monte-Carlo samples: a sweep file run with every controller on the same draws,
//! at a stated tuning, and its statistics.
//!
//! A sample is compared in pairs: every controller runs every draw. The tuning of a sample is
//! part of its identity ([`SampleTuning`]): every controller at its default gains, or every
//! controller tuned to one settling time on `regulation-0.2` (the report's tuning stage finds
//! the gains; the sweep's `[tuning.<controller>]` tables apply them, so the draws stay the
//! same). Means are given twice: over the runs that stayed up, and over every run with a fallen
//! run counted at [`FALL_PENALTY`]; the falls are counted beside them.

use crate::baselines::ControllerKind;
use crate::master::evaluate::{Outcome, FALL_ANGLE};
use crate::studies::stats::{
    bootstrap_mean_ci, bootstrap_median_ci, mean, median, sign_test, wilson,
};
use crate::studies::sweep::{RunOutcomes, RunValue, Sweep, PARAMETERS};
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;

/// The RMS error after 5 s in rad that a run counts with once the pole has fallen: the fall
/// angle, the error of a pole lying at it (a bound on what a run that stays up can have).
pub const FALL_PENALTY: f64 = FALL_ANGLE;

/// Bootstrap resamples of every interval.
pub const RESAMPLES: usize = 2000;
/// The seed of the bootstrap's generator.
pub const BOOTSTRAP_SEED: u64 = 0x5eed;

/// The sensor variants of the robustness sample: name, the sweep parameters they set, and what
/// they mean.
pub const VARIANTS: [(&str, &str, &str); 3] = [
    ("nominal", "", "the sweep file as it is"),
    (
        "noise",
        "noise_x1 = 0.001\nnoise_x2 = 0.01\nnoise_x2_dot = 0.5\nacceleration_source = 1\n",
        "white Gaussian noise of 1 mrad on x1, 0.01 rad/s on x2 and 0.5 rad/s^2 on a measured acceleration, which the estimators use (acceleration_source = 1)",
    ),
    (
        "delay",
        "delay = 1\n",
        "the controller sees the state of the previous communication point (one period of delay)",
    ),
];

/// The backstepping family is tuned by `c1 = c2`, the linear-quadratic one by `r`.
pub fn tuned_by_r(kind: ControllerKind) -> bool {
    matches!(
        kind,
        ControllerKind::Lqr
            | ControllerKind::Mpc
            | ControllerKind::LqrDob
            | ControllerKind::MpcDob
            | ControllerKind::LqrAdaptive
    )
}

/// The name of `kind`'s gain: `c1 = c2` (1/s) or `r` (1/N^2).
pub fn gain_name(kind: ControllerKind) -> &'static str {
    if tuned_by_r(kind) {
        "r"
    } else {
        "c1 = c2"
    }
}

/// `kind`'s gain in a run's parameter values.
fn gain_of(kind: ControllerKind, values: &[RunValue]) -> f64 {
    let key = if tuned_by_r(kind) { "lqr_r" } else { "c1" };
    let k = PARAMETERS
        .iter()
        .position(|(name, _)| *name == key)
        .expect("a sweep parameter");
    match values[k] {
        RunValue::Num(x) => x,
        RunValue::Text(_) => f64::NAN,
    }
}

/// The tuning a sample runs at.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleTuning {
    /// `defaults`, or the controller whose settling time every controller is tuned to
    /// (`prnn-abc-speed`, `lqr-speed`).
    pub name: String,
    /// In words.
    pub description: String,
    /// The settling time on `regulation-0.2` every controller is tuned to, in s (NaN at the
    /// defaults).
    pub target_settling_time: f64,
}

/// A paired comparison of `prnn-abc` with another controller on the same draws, by the RMS
/// error after 5 s (a fallen run counts with [`FALL_PENALTY`]).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Paired {
    /// Draws on which `prnn-abc` has the lower error.
    pub prnn_abc_better: usize,
    /// Draws on which the other controller has the lower error.
    pub other_better: usize,
    /// Draws with equal errors (both fell).
    pub ties: usize,
    /// Two-sided p-value of the exact sign test (ties left out).
    pub p_value: f64,
    /// The median over the draws of the ratio of the errors, other / `prnn-abc` (above 1: the
    /// other controller's error is the larger), the effect size beside the p-value.
    pub median_ratio: f64,
    /// Its 95 % percentile-bootstrap interval ([`RESAMPLES`] resamples of the draws).
    pub median_ratio_ci: [f64; 2],
}

/// One controller over a sample.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerStats {
    /// The controller's name.
    pub controller: String,
    /// What it knows.
    pub group: String,
    /// Its gain's name ([`gain_name`]).
    pub gain_name: String,
    /// The gain its runs used (`c1 = c2` in 1/s, or `r` in 1/N^2).
    pub gain: f64,
    /// Runs (one per draw).
    pub runs: usize,
    /// Runs in which the pole fell.
    pub fell: usize,
    /// The 95 % Wilson interval of the share that fell.
    pub fell_ci: [f64; 2],
    /// Runs balanced within 5 s.
    pub balanced: usize,
    /// `balanced / runs`.
    pub balanced_share: f64,
    /// The 95 % Wilson interval of `balanced_share`.
    pub balanced_ci: [f64; 2],
    /// Mean RMS error after 5 s over the runs that did not fall, in rad.
    pub mean_rms: f64,
    /// Its 95 % bootstrap interval, in rad.
    pub mean_rms_ci: [f64; 2],
    /// Mean RMS error after 5 s over every run, a fallen run counted at [`FALL_PENALTY`], in
    /// rad.
    pub mean_rms_all: f64,
    /// Its 95 % bootstrap interval, in rad.
    pub mean_rms_all_ci: [f64; 2],
    /// Mean integral of the applied u^2 over the runs that did not fall, in N^2 s.
    pub mean_integral_u2: f64,
    /// Longest time the raw command lay outside the bound, in s.
    pub max_time_outside_bound: f64,
    /// Largest applied |u| over the runs, in N.
    pub max_abs_u: f64,
    /// Against `prnn-abc` on the same draws (none for `prnn-abc` itself, or when the sample
    /// has no `prnn-abc`).
    pub versus_prnn_abc: Option<Paired>,
}

/// One sample: the sweep file with a variant, at a tuning.
#[derive(Debug, Clone, Serialize)]
pub struct SampleReport {
    /// `nominal`, `noise` or `delay` at the defaults; `<variant>-<tuning>` otherwise.
    pub name: String,
    /// The variant's name (`nominal`, `noise`, `delay`, ...).
    pub variant_name: String,
    /// What the variant adds to the sweep file.
    pub variant: String,
    /// The tuning every controller runs at.
    pub tuning: SampleTuning,
    /// The sweep's description.
    pub description: String,
    /// Draws (each run with every controller).
    pub draws: usize,
    /// Wall time of the sample in s.
    pub wall_time_s: f64,
    /// One entry per controller, in the report's order.
    pub controllers: Vec<ControllerStats>,
}

/// The robustness sweep file's text with a variant's parameters set, each controller of
/// `tuning` at its gain (and no other controller), and in quick mode `runs` cut to `draws`.
pub fn variant_text(
    base: &str,
    parameters: &str,
    draws: Option<usize>,
    tuning: Option<&[(ControllerKind, f64)]>,
) -> Result<String> {
    let mut doc: toml::Table = toml::from_str(base)?;
    let extra: toml::Table = toml::from_str(parameters)?;
    let params = doc
        .entry("parameters")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(t) = params {
        for (k, v) in extra {
            t.insert(k, v);
        }
        if let Some(gains) = tuning {
            // Only the tuned controllers, in the file's order.
            if let Some(toml::Value::Array(list)) = t.get("controller").cloned() {
                let kept: Vec<toml::Value> = list
                    .into_iter()
                    .filter(|v| {
                        v.as_str()
                            .is_some_and(|name| gains.iter().any(|(k, _)| k.name() == name))
                    })
                    .collect();
                t.insert("controller".into(), toml::Value::Array(kept));
            }
        }
    }
    if let Some(gains) = tuning {
        let mut table = toml::Table::new();
        for &(kind, g) in gains {
            let mut set = toml::Table::new();
            if tuned_by_r(kind) {
                set.insert("lqr_r".into(), toml::Value::Float(g));
            } else {
                set.insert("c1".into(), toml::Value::Float(g));
                set.insert("c2".into(), toml::Value::Float(g));
            }
            table.insert(kind.name().into(), toml::Value::Table(set));
        }
        doc.insert("tuning".into(), toml::Value::Table(table));
    }
    if let Some(n) = draws {
        doc.insert("runs".into(), toml::Value::Integer(n as i64));
    }
    Ok(toml::to_string(&doc)?)
}

/// Whether a run balanced within 5 s.
pub fn balanced(o: &Outcome) -> bool {
    !o.fell && o.balance_time <= 5.0
}

/// A run's error for the comparisons over every run: the RMS error after 5 s, or
/// [`FALL_PENALTY`] once the pole fell (or the error is undefined).
pub fn penalised_error(o: &Outcome) -> f64 {
    if o.fell || !o.rms_error_after_5s.is_finite() {
        FALL_PENALTY
    } else {
        o.rms_error_after_5s
    }
}

/// The statistics of one sample from its runs: per controller, the share balanced, the falls,
/// the mean errors and the paired comparison with `prnn-abc` on the same draws.
pub fn sample_stats(sw: &Sweep, outcomes: &RunOutcomes) -> Vec<ControllerStats> {
    let mut by: BTreeMap<String, BTreeMap<usize, (Outcome, f64)>> = BTreeMap::new();
    for (i, (values, o)) in outcomes.iter().enumerate() {
        let name = values[0].to_string();
        let gain = name
            .parse::<ControllerKind>()
            .map_or(f64::NAN, |k| gain_of(k, values));
        by.entry(name).or_default().insert(sw.draw(i), (*o, gain));
    }
    let reference = by.get(ControllerKind::PrnnAbc.name()).cloned();
    ControllerKind::ALL
        .iter()
        .filter_map(|&kind| {
            let runs = by.get(kind.name())?;
            let n = runs.len();
            let fell = runs.values().filter(|(o, _)| o.fell).count();
            let ok = runs.values().filter(|(o, _)| balanced(o)).count();
            let standing: Vec<&Outcome> = runs
                .values()
                .map(|(o, _)| o)
                .filter(|o| !o.fell && o.rms_error_after_5s.is_finite())
                .collect();
            let rms: Vec<f64> = standing.iter().map(|o| o.rms_error_after_5s).collect();
            let all: Vec<f64> = runs.values().map(|(o, _)| penalised_error(o)).collect();
            let u2: Vec<f64> = standing.iter().map(|o| o.integral_u2).collect();
            let (lo, hi) = bootstrap_mean_ci(&rms, RESAMPLES, BOOTSTRAP_SEED);
            let (alo, ahi) = bootstrap_mean_ci(&all, RESAMPLES, BOOTSTRAP_SEED);
            let (wlo, whi) = wilson(ok, n);
            let (flo, fhi) = wilson(fell, n);
            let versus = match (&reference, kind) {
                (_, ControllerKind::PrnnAbc) | (None, _) => None,
                (Some(r), _) => Some(paired(r, runs)),
            };
            let gain = runs.values().next().map_or(f64::NAN, |(_, g)| *g);
            Some(ControllerStats {
                controller: kind.name().into(),
                group: kind.knowledge().title().into(),
                gain_name: gain_name(kind).into(),
                gain,
                runs: n,
                fell,
                fell_ci: [flo, fhi],
                balanced: ok,
                balanced_share: ok as f64 / n.max(1) as f64,
                balanced_ci: [wlo, whi],
                mean_rms: mean(&rms),
                mean_rms_ci: [lo, hi],
                mean_rms_all: mean(&all),
                mean_rms_all_ci: [alo, ahi],
                mean_integral_u2: mean(&u2),
                max_time_outside_bound: runs
                    .values()
                    .map(|(o, _)| o.time_outside_bound)
                    .fold(0.0, f64::max),
                max_abs_u: runs.values().map(|(o, _)| o.max_abs_u).fold(0.0, f64::max),
                versus_prnn_abc: versus,
            })
        })
        .collect()
}

/// `other` against `reference` (`prnn-abc`) on the draws both ran.
fn paired(
    reference: &BTreeMap<usize, (Outcome, f64)>,
    other: &BTreeMap<usize, (Outcome, f64)>,
) -> Paired {
    let (mut better, mut worse, mut ties) = (0, 0, 0);
    let mut ratios = Vec::new();
    for (draw, (o, _)) in other {
        let Some((p, _)) = reference.get(draw) else {
            continue;
        };
        let (a, b) = (penalised_error(p), penalised_error(o));
        if a < b {
            better += 1;
        } else if b < a {
            worse += 1;
        } else {
            ties += 1;
        }
        ratios.push(if a == b { 1.0 } else { b / a });
    }
    let (lo, hi) = bootstrap_median_ci(&ratios, RESAMPLES, BOOTSTRAP_SEED);
    Paired {
        prnn_abc_better: better,
        other_better: worse,
        ties,
        p_value: sign_test(better, worse),
        median_ratio: median(&ratios),
        median_ratio_ci: [lo, hi],
    }
}
