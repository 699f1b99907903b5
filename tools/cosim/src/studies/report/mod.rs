//! `report`: PRNN-ABC against the baselines, written to `out/report/`: `REPORT.md`,
//! `headline.md`, the data behind every number (`results.json`, `roa.json`, `lag.json`,
//! `robustness.json` with the samples' `robustness/<sample>/runs.csv`, `tuning.json`,
//! `margins.json`, `front.json`, `delay.json`, `sensitivity.json`, `cost.json`),
//! `citations.json` (every number of the headline and the claims with the datum it comes from)
//! and the figures.
//!
//! The samples run at the default gains and with every controller tuned to one settling time
//! (`prnn-abc`'s and the default LQR's, [`crate::studies::samples`]): the headline compares at
//! equal speed first.
//!
//! Every number in the report is computed by this command from the shipped scenarios, the
//! robustness sweep file and the grids written in `collect`; nothing is copied in. The
//! controllers are compared in groups of what they know ([`crate::baselines::Knowledge`]): the
//! fixed model, the fixed model plus the disturbance estimate every controller can have, and
//! adapted parameters.
//!
//! The stages and their order are [`run`]'s; `collect` runs the studies, [`data`] holds what is
//! written as JSON, `figures` draws the plots, `headline` and `text` write the prose of
//! `REPORT.md` and [`citations`] records the datum behind every number they cite.

use crate::import::Fmu;
use crate::master::output::write_whole;
use crate::studies::roa::RecoverableSet;
use anyhow::{Context, Result};
use citations::Cites;
use data::{write_json, Data};
use std::path::PathBuf;
use std::time::Instant;

pub mod citations;
mod collect;
pub mod data;
mod figures;
mod headline;
mod text;

/// Report settings.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// The packaged FMU.
    pub fmu: PathBuf,
    /// Scenario folder.
    pub scenarios: PathBuf,
    /// The robustness sweep file.
    pub robustness: PathBuf,
    /// Points per axis of the region-of-attraction grid.
    pub roa_points: usize,
    /// The quick mode of the test command: a few draws per sample, a short tuning sweep, small
    /// grids. Every section and file is still written.
    pub quick: bool,
}

/// The report's stages, announced as they start (one plain line each on stderr).
const STAGES: usize = 10;

fn stage(k: usize, what: &str, started: Instant) {
    eprintln!(
        "report [{k}/{STAGES}] {what} ({:.0} s so far)",
        started.elapsed().as_secs_f64()
    );
}

/// Runs every part of the report and writes it; returns the path of REPORT.md.
pub fn run(options: &Options) -> Result<PathBuf> {
    let started = Instant::now();
    // Built beside options.out and moved into place when whole: an interrupted or failed report
    // leaves the earlier one as it was, never a folder of new and stale files.
    let staged = crate::master::output::Staged::new(&options.out)?;
    let out = staged.path();
    let fmu = Fmu::load(&options.fmu)?;
    let mut timings = Vec::new();
    let quick = options.quick;

    // 1. Every shipped scenario, every controller, both plants.
    stage(
        1,
        "every scenario with every controller on both plants",
        started,
    );
    let t0 = Instant::now();
    let scenarios = collect::load_scenarios(&options.scenarios)?;
    let rows = collect::results(&fmu, &scenarios)?;
    write_json(&out.join("results.json"), &rows)?;
    let mut trajectory_figures = Vec::new();
    for (name, traces, bounds) in collect::trajectories(&fmu, &scenarios)? {
        let file = format!("controllers-{name}.png");
        figures::plot_traces(&out.join(&file), name, &traces, bounds)?;
        trajectory_figures.push((name, file));
    }
    timings.push(("scenarios", t0.elapsed().as_secs_f64()));

    // 2. The cost of a period of each controller.
    stage(2, "the cost of a period of each controller", started);
    let t0 = Instant::now();
    let reg02 = collect::regulation_02(&scenarios)?;
    let costs = collect::costs(&fmu, &reg02)?;
    write_json(&out.join("cost.json"), &costs)?;
    timings.push(("cost per period", t0.elapsed().as_secs_f64()));

    // 3. Regions of attraction at a 10 N bound.
    stage(3, "regions of attraction", started);
    let t0 = Instant::now();
    let maps = collect::regions(&fmu, options.roa_points, quick)?;
    for m in &maps {
        let set = RecoverableSet::new(&prnn_abc::ModelParams::default(), 10.0, m.disturbance);
        figures::plot_roa(&out.join(figures::roa_file(m)), m, &set)?;
    }
    write_whole(
        &out.join("roa.json"),
        (serde_json::to_string(&maps)? + "\n").as_bytes(),
    )?;
    timings.push(("regions of attraction", t0.elapsed().as_secs_f64()));

    // 4. The network's lag: rate and step size, from 0.5 rad at 10 N (the bound is active).
    stage(4, "the network's lag by rate and step size", started);
    let t0 = Instant::now();
    let (lag_rate, lag_step) = collect::lag(&fmu)?;
    write_whole(
        out.join("lag.json").as_path(),
        (serde_json::to_string_pretty(&serde_json::json!({
            "over_prnn_rate": lag_rate, "over_step_size": lag_step
        }))? + "\n")
            .as_bytes(),
    )?;
    figures::plot_lag(&out.join("network-lag.png"), &lag_rate, &lag_step)?;
    timings.push(("network lag", t0.elapsed().as_secs_f64()));

    // 5. Tuning: Pareto fronts and every controller matched to two settling times, then the
    // margins of every loop at each tuning.
    stage(
        5,
        "tuning: settling time against effort, two matched speeds, the loops' margins",
        started,
    );
    let t0 = Instant::now();
    let tuning = collect::tuning(&fmu, &reg02, &rows, quick)?;
    write_json(&out.join("tuning.json"), &tuning)?;
    figures::plot_pareto(&out.join("tuning-pareto.png"), &tuning)?;
    let tunings = collect::sample_tunings(&tuning);
    let margins = collect::margins(&fmu, &reg02, &tunings)?;
    write_json(&out.join("margins.json"), &margins)?;
    timings.push(("tuning and margins", t0.elapsed().as_secs_f64()));

    // 6. Robustness: the shipped sweep file and its sensor variants, at the defaults and at
    // both matched speeds.
    stage(
        6,
        "the robustness samples (nominal, noise, delay at the defaults and at two matched speeds; actuator lag, friction, rapier plant)",
        started,
    );
    let t0 = Instant::now();
    let base = std::fs::read_to_string(&options.robustness)
        .with_context(|| format!("reading {}", options.robustness.display()))?;
    let samples = collect::robustness(
        &base,
        &tunings,
        quick,
        &out.join("robustness"),
        &options.fmu,
    )?;
    write_json(&out.join("robustness.json"), &samples)?;
    timings.push(("robustness samples", t0.elapsed().as_secs_f64()));

    // 7. The effort front: every controller over its gain on the first draws of the sample.
    stage(
        7,
        "the RMS-against-effort front over each controller's gain",
        started,
    );
    let t0 = Instant::now();
    let (front_draws, front) = collect::front(&fmu, &base, quick)?;
    write_whole(
        out.join("front.json").as_path(),
        (serde_json::to_string_pretty(&serde_json::json!({
            "draws": front_draws, "points": front
        }))? + "\n")
            .as_bytes(),
    )?;
    figures::plot_front(&out.join("effort-front.png"), &front)?;
    timings.push(("effort front", t0.elapsed().as_secs_f64()));

    // 8. Measurement delay from 1 to 50 ms, at the defaults and at prnn-abc's speed.
    stage(
        8,
        "the delay sweep (1 to 50 ms of measurement delay)",
        started,
    );
    let t0 = Instant::now();
    let delays = collect::delays(&fmu, &base, &tunings, quick)?;
    write_json(&out.join("delay.json"), &delays)?;
    timings.push(("delay sweep", t0.elapsed().as_secs_f64()));

    // 9. The network rate of prnn-abc under model error, noise and delay.
    stage(9, "sensitivity of prnn-abc to the network rate", started);
    let t0 = Instant::now();
    let sensitivity = collect::sensitivity(&fmu, &base, quick)?;
    write_json(&out.join("sensitivity.json"), &sensitivity)?;
    timings.push(("network-rate sensitivity", t0.elapsed().as_secs_f64()));

    // 10. The prose, from the data above.
    stage(10, "writing REPORT.md", started);
    let data = Data {
        quick,
        scenarios: &options.scenarios,
        robustness: &options.robustness,
        fmu: &options.fmu,
        rows: &rows,
        maps: &maps,
        lag_rate: &lag_rate,
        lag_step: &lag_step,
        samples: &samples,
        tuning: &tuning,
        sensitivity: &sensitivity,
        costs: &costs,
        front: &front,
        delays: &delays,
        margins: &margins,
    };
    let mut cites = Cites::default();
    let headline_md = headline::headline(&data, &mut cites);
    let md = text::write_markdown(
        &data,
        &headline_md,
        &mut cites,
        &trajectory_figures,
        &timings,
        started.elapsed().as_secs_f64(),
    );
    write_whole(&out.join("REPORT.md"), md.as_bytes())?;
    write_whole(&out.join("headline.md"), headline_md.as_bytes())?;
    write_json(&out.join("citations.json"), &cites.0)?;
    staged.commit()?;
    Ok(options.out.join("REPORT.md"))
}
