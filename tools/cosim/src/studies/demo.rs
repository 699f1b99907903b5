//! The demo: every shipped scenario with both plants through the packaged FMU, with CSVs, figures,
//! a summary and a table; optionally every run once more through a second FMU (the FMI 3.0 one),
//! which must give the same trajectories to the last bit.

use crate::import::Fmu;
use crate::master::output::{plot, write_csv};
use crate::master::run::{run_scenario, RunMetrics, RunResult};
use crate::scenario::{PlantKind, Scenario};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The summary of one scenario.
#[derive(Debug, Serialize)]
pub struct ScenarioSummary {
    /// Scenario name (file stem).
    pub scenario: String,
    /// Its description.
    pub description: String,
    /// Metrics per plant.
    pub runs: Vec<PlantSummary>,
    /// Largest |x1 rapier - x1 analytic| in rad, when both plants ran.
    pub max_plant_angle_difference: Option<f64>,
}

/// The metrics of one plant's run.
#[derive(Debug, Serialize)]
pub struct PlantSummary {
    /// Plant name.
    pub plant: String,
    /// Metrics.
    #[serde(flatten)]
    pub metrics: RunMetrics,
}

/// The scenario files of a folder, sorted by name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Runs every scenario of `scenario_dir` with `plants` through the FMU at `fmu_path` and writes
/// `out_dir`; returns the summaries. With `same_as`, every run is repeated through that FMU (the
/// same model in another FMI version) and must give the same columns and rows bit for bit.
pub fn run_all(
    fmu_path: &Path,
    scenario_dir: &Path,
    plants: &[PlantKind],
    out_dir: &Path,
    same_as: Option<&Path>,
) -> Result<Vec<ScenarioSummary>> {
    // Built beside out_dir and moved into place when whole (see crate::master::output::Staged).
    let staged = crate::master::output::Staged::new(out_dir)?;
    let dest = out_dir;
    let out_dir = staged.path();
    let fmu = Fmu::load(fmu_path)?;
    let other = same_as.map(Fmu::load).transpose()?;
    let files = scenario_files(scenario_dir)?;
    let scenarios = files
        .iter()
        .map(|f| Ok((stem(f), Scenario::load(f)?)))
        .collect::<Result<Vec<_>>>()?;
    let bar = ProgressBar::new((scenarios.len() * plants.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").expect("a valid template"),
    );
    let mut summaries = Vec::new();
    for (name, scenario) in &scenarios {
        let mut runs: Vec<RunResult> = Vec::new();
        for &plant in plants {
            bar.set_message(format!("{name} ({})", plant.name()));
            let run = run_scenario(
                &fmu,
                scenario,
                &format!("{name}-{}", plant.name()),
                plant,
                &[],
                false,
            )
            .with_context(|| format!("scenario {name} with the {} plant", plant.name()))?;
            if let (Some(other), Some(path)) = (&other, same_as) {
                let again = run_scenario(other, scenario, name, plant, &[], false)
                    .with_context(|| format!("scenario {name} through {}", path.display()))?;
                let same = again.columns == run.columns
                    && again.rows.len() == run.rows.len()
                    && again.rows.iter().flatten().map(|v| v.to_bits()).eq(run
                        .rows
                        .iter()
                        .flatten()
                        .map(|v| v.to_bits()));
                anyhow::ensure!(
                    same,
                    "scenario {name} with the {} plant: {} (FMI {}) and {} (FMI {}) differ",
                    plant.name(),
                    fmu_path.display(),
                    fmu.version.name(),
                    path.display(),
                    other.version.name()
                );
            }
            write_csv(
                &out_dir.join(format!("{name}-{}.csv", plant.name())),
                &run.columns,
                &run.rows,
            )?;
            runs.push(run);
            bar.inc(1);
        }
        let refs: Vec<&RunResult> = runs.iter().collect();
        plot(&out_dir.join(format!("{name}.png")), name, &refs)?;
        summaries.push(ScenarioSummary {
            scenario: name.clone(),
            description: scenario.description.clone(),
            max_plant_angle_difference: plant_difference(&runs),
            runs: runs
                .iter()
                .map(|r| PlantSummary {
                    plant: r.plant.name().to_string(),
                    metrics: r.metrics,
                })
                .collect(),
        });
    }
    bar.finish_and_clear();
    let json = serde_json::to_string_pretty(&summaries)?;
    crate::master::output::write_whole(&out_dir.join("summary.json"), json.as_bytes())?;
    staged
        .commit()
        .with_context(|| format!("writing the demo's folder {}", dest.display()))?;
    Ok(summaries)
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Largest |x1 rapier - x1 analytic| over the run, if both plants ran.
pub fn plant_difference(runs: &[RunResult]) -> Option<f64> {
    let get = |k: PlantKind| runs.iter().find(|r| r.plant == k)?.column("plant.x1");
    let a = get(PlantKind::Analytic)?;
    let r = get(PlantKind::Rapier)?;
    Some(
        a.iter()
            .zip(&r)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max),
    )
}

fn fmt(v: f64, prec: usize) -> String {
    if v.is_finite() {
        format!("{v:.prec$}")
    } else if v.is_nan() {
        "-".into()
    } else {
        "never".into()
    }
}

/// The table of the summaries, one row per scenario and plant.
pub fn table(summaries: &[ScenarioSummary]) -> String {
    let mut out = format!(
        "{:<20} {:<9} {:>9} {:>10} {:>9} {:>9} {:>11} {:>10} {:>10} {:>12}\n",
        "scenario",
        "plant",
        "settle/s",
        "overshoot%",
        "max|u|/N",
        "out/s",
        "rms>5s/rad",
        "int u^2",
        "est.err%",
        "|dx1|/rad"
    );
    for s in summaries {
        for r in &s.runs {
            let m = &r.metrics;
            let diff = s
                .max_plant_angle_difference
                .map(|d| format!("{d:.2e}"))
                .unwrap_or_else(|| "-".into());
            out.push_str(&format!(
                "{:<20} {:<9} {:>9} {:>10} {:>9} {:>9} {:>11} {:>10} {:>10} {:>12}\n",
                s.scenario,
                r.plant,
                fmt(m.settling_time, 3),
                fmt(m.overshoot_percent, 3),
                fmt(m.max_abs_u, 2),
                fmt(m.time_outside_bound, 3),
                if m.rms_error_after_5s.is_finite() {
                    format!("{:.2e}", m.rms_error_after_5s)
                } else {
                    "-".into()
                },
                fmt(m.integral_u2, 2),
                fmt(m.final_estimate_error_percent, 2),
                diff
            ));
        }
    }
    out
}
