//! A sweep's results: the rows of `runs.csv` and the summary per controller.

use super::file::{RunValue, METRICS, PARAMETERS};
use super::partial::csv_line;
use super::shard::Shard;
use crate::master::evaluate::Outcome;
use crate::master::output::write_whole;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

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
    /// Runs that failed (an error, or longer than `--run-timeout`: the `failure` column says
    /// why); counted among `runs`, never as balanced. Absent in summaries written before it
    /// was recorded.
    #[serde(default)]
    pub failed: usize,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// The sweep's description.
    pub description: String,
    /// Runs of the whole sweep.
    pub total_runs: usize,
    /// The hash of the sweep's definition ([`super::Sweep::hash`], 16 hex digits): shards of
    /// one sweep have the same. Absent in summaries written before it was recorded.
    #[serde(default)]
    pub sweep_hash: Option<String>,
    /// The part run here (`None`: the whole sweep, or a merge).
    pub shard: Option<Shard>,
    /// Runs in this folder.
    pub runs: usize,
    /// Control periods simulated, in total (the `periods` column's sum).
    pub periods: u64,
    /// Wall time in s of the runs made by the last command (a merge: the sum over its parts;
    /// a resumed sweep: the resuming command's runs only).
    pub wall_time_s: f64,
    /// Worker threads (a merge: the most of its parts).
    pub threads: usize,
    /// Control periods per second of wall time, over the runs made by the last command.
    pub periods_per_second: f64,
    /// Runs that failed, of every controller ([`ControllerSummary::failed`]).
    #[serde(default)]
    pub failed: usize,
    /// Aggregates per controller.
    pub controllers: BTreeMap<String, ControllerSummary>,
}

/// The header of `runs.csv`.
pub fn header() -> Vec<String> {
    std::iter::once("id")
        .chain(PARAMETERS.iter().map(|(k, _)| *k))
        .chain(METRICS)
        .chain([FAILURE])
        .map(String::from)
        .collect()
}

/// The last column of `runs.csv`: why the run failed, empty for a run that ended (fallen or
/// not).
pub const FAILURE: &str = "failure";

/// The row of the run `id` of parameter values `values` that failed for `reason` (one line):
/// its metrics empty.
pub(super) fn failed_row(id: usize, values: &[RunValue], reason: &str) -> Vec<String> {
    let mut r = vec![id.to_string()];
    r.extend(values.iter().map(|v| v.to_string()));
    r.extend(METRICS.iter().map(|_| String::new()));
    r.push(reason.replace(['\n', '\r'], " "));
    r
}

pub(super) fn row(id: usize, values: &[RunValue], o: &Outcome) -> Vec<String> {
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
        String::new(),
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
    let failure = header.iter().position(|h| h == FAILURE);
    // (summary, balanced runs, sum and count of the RMS errors of the runs that did not fall)
    let mut map: BTreeMap<String, (ControllerSummary, usize, f64, usize)> = BTreeMap::new();
    for r in rows {
        let f = |i: usize| r[i].parse::<f64>().unwrap_or(f64::NAN);
        let entry = map.entry(r[c].clone()).or_default();
        entry.0.runs += 1;
        if failure.is_some_and(|i| !r[i].is_empty()) {
            entry.0.failed += 1;
            continue;
        }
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

/// Writes `runs.csv` at `path` whole ([`write_whole`]).
pub(super) fn write_rows(path: &Path, header: &[String], rows: &[Vec<String>]) -> Result<()> {
    let mut text = csv_line(header)?;
    for r in rows {
        text.extend(csv_line(r)?);
    }
    write_whole(path, &text)
}

/// Reads `runs.csv`: its header and rows.
pub fn read_rows(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = r.headers()?.iter().map(String::from).collect();
    let rows = r
        .records()
        .enumerate()
        .map(|(n, rec)| {
            let rec = rec.map_err(|_| {
                anyhow::anyhow!(
                    "{}: row {} is torn or has other columns than the header",
                    path.display(),
                    n + 1
                )
            })?;
            Ok(rec.iter().map(String::from).collect())
        })
        .collect::<Result<Vec<Vec<String>>>>()?;
    Ok((header, rows))
}

/// Writes `summary.json` at `path` whole.
pub(super) fn write_summary(path: &Path, s: &Summary) -> Result<()> {
    write_whole(path, (serde_json::to_string_pretty(s)? + "\n").as_bytes())
}
