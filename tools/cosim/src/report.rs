//! `report`: PRNN-ABC against the baselines, written to `out/report/`: `REPORT.md`,
//! `results.json` (one row per shipped scenario, controller and plant), `roa.json`, `lag.json`,
//! the robustness sweep's `robustness/runs.csv` and `summary.json`, and the figures.
//!
//! Every number in the report is computed by this command from the shipped scenarios and sweep
//! files; nothing is copied in.

use crate::controllers::ControllerKind;
use crate::evaluate::{evaluate, Outcome};
use crate::fmi_import::Fmu;
use crate::scenario::{PlantKind, Scenario};
use crate::sweep::{self, Sweep};
use anyhow::{Context, Result};
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One row of `results.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    /// The shipped scenario's file stem.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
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

/// One region-of-attraction map.
#[derive(Debug, Clone, Serialize)]
pub struct RoaMap {
    /// The controller's name.
    pub controller: String,
    /// The controller's model error (its m_c, m, l are 1 + this times the plant's).
    pub model_error: f64,
    /// Initial angles in rad (columns).
    pub x1: Vec<f64>,
    /// Initial rates in rad/s (rows).
    pub x2: Vec<f64>,
    /// `balanced[row][column]`: balanced within 5 s.
    pub balanced: Vec<Vec<bool>>,
    /// Fraction of the grid balanced.
    pub fraction: f64,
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
}

fn threads() -> usize {
    rayon::current_num_threads()
}

fn row(scenario: &str, kind: ControllerKind, plant: PlantKind, o: &Outcome) -> ResultRow {
    ResultRow {
        scenario: scenario.to_string(),
        controller: kind.name().to_string(),
        plant: plant.name().to_string(),
        fell: o.fell,
        settling_time: o.settling_time,
        overshoot_percent: o.overshoot_percent,
        max_abs_u: o.max_abs_u,
        time_outside_bound: o.time_outside_bound,
        rms_error_after_5s: o.rms_error_after_5s,
        integral_u2: o.integral_u2,
        max_abs_x1: o.max_abs_x1,
        balance_time: o.balance_time,
    }
}

/// A number for a table: 3 significant digits, `inf`, or `-` for undefined.
fn f(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else if v.is_infinite() {
        "inf".into()
    } else if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.2e}")
    } else {
        let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    }
}

/// A sweep from TOML text, run on all cores with the FMU; the outcomes in run order. A progress
/// bar shows in a terminal (indicatif draws nothing elsewhere).
fn run_sweep_text(text: &str, fmu: &Fmu) -> Result<(Sweep, sweep::RunOutcomes)> {
    let sw = Sweep::parse(text)?;
    let ids: Vec<usize> = (0..sw.len()).collect();
    let bar = indicatif::ProgressBar::new(ids.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("  {bar:40} {pos}/{len} runs, eta {eta}")
            .expect("a valid template"),
    );
    let outcomes = sweep::run_ids(&sw, &ids, Some(fmu), None, Some(&bar))?;
    bar.finish_and_clear();
    Ok((sw, outcomes))
}

/// The report's stages, announced as they start (one plain line each on stderr, in a terminal
/// or not).
const STAGES: usize = 5;

fn stage(k: usize, what: &str, started: Instant) {
    eprintln!(
        "report [{k}/{STAGES}] {what} ({:.0} s so far)",
        started.elapsed().as_secs_f64()
    );
}

fn list(values: &[f64]) -> String {
    let v: Vec<String> = values.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", v.join(", "))
}

fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Runs every part of the report and writes it; returns the path of REPORT.md.
pub fn run(options: &Options) -> Result<PathBuf> {
    let started = Instant::now();
    let out = &options.out;
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
    let fmu = Fmu::load(&options.fmu)?;
    let mut timings = Vec::new();

    // 1. Every shipped scenario, every controller, both plants.
    stage(
        1,
        "every scenario with every controller on both plants",
        started,
    );
    let t0 = Instant::now();
    let files = crate::demo::scenario_files(&options.scenarios)?;
    let mut scenarios = Vec::new();
    for file in &files {
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        scenarios.push((name, Scenario::load(file)?));
    }
    let tasks: Vec<(usize, ControllerKind, PlantKind)> = (0..scenarios.len())
        .flat_map(|s| {
            ControllerKind::ALL
                .into_iter()
                .flat_map(move |k| PlantKind::ALL.into_iter().map(move |p| (s, k, p)))
        })
        .collect();
    let rows: Vec<ResultRow> = tasks
        .par_iter()
        .map(|&(s, kind, plant)| {
            let (name, sc) = &scenarios[s];
            let o = evaluate(kind, Some(&fmu), sc, plant, true, &mut |_| {})
                .with_context(|| format!("{name} {} {}", kind.name(), plant.name()))?;
            Ok(row(name, kind, plant, &o))
        })
        .collect::<Result<_>>()?;
    std::fs::write(
        out.join("results.json"),
        serde_json::to_string_pretty(&rows)? + "\n",
    )?;
    timings.push(("scenarios", t0.elapsed().as_secs_f64()));

    // Trajectories of every controller for three scenarios on the analytic plant.
    let mut trajectory_figures = Vec::new();
    for name in ["regulation-0.5", "tracking", "adaptation"] {
        let Some((_, sc)) = scenarios.iter().find(|(n, _)| n == name) else {
            continue;
        };
        let traces: Vec<(ControllerKind, Vec<[f64; 4]>)> = ControllerKind::ALL
            .par_iter()
            .map(|&kind| {
                let mut trace = Vec::new();
                evaluate(kind, Some(&fmu), sc, PlantKind::Analytic, true, &mut |s| {
                    trace.push([s.t, s.state.x1, s.reference.x1d, s.command.u])
                })?;
                Ok((kind, trace))
            })
            .collect::<Result<_>>()?;
        let file = format!("controllers-{name}.png");
        plot_traces(&out.join(&file), name, &traces)?;
        trajectory_figures.push((name, file));
    }

    // 2. Regions of attraction at a 10 N bound.
    stage(2, "regions of attraction", started);
    let t0 = Instant::now();
    let n = options.roa_points.max(3);
    let x1s = linspace(-1.2, 1.2, n);
    let x2s = linspace(-4.0, 4.0, n);
    let mut cases: Vec<(ControllerKind, f64)> =
        ControllerKind::ALL.iter().map(|&k| (k, 0.0)).collect();
    for kind in [
        ControllerKind::PrnnAbc,
        ControllerKind::PrnnAbcRobust,
        ControllerKind::PrnnAbcPaperRls,
        ControllerKind::PrnnAbcNoRls,
    ] {
        cases.push((kind, -0.5));
        cases.push((kind, 0.5));
    }
    let mut maps = Vec::new();
    for (kind, e) in cases {
        let text = format!(
            "[parameters]\ncontroller = \"{}\"\nmodel_error = {e:?}\nu_max = 10.0\nstop_time = 6.0\nx2 = {}\nx1 = {}\n",
            kind.name(),
            list(&x2s),
            list(&x1s)
        );
        let (_, outcomes) = run_sweep_text(&text, &fmu)?;
        let balanced: Vec<Vec<bool>> = outcomes
            .chunks(n)
            .map(|r| {
                r.iter()
                    .map(|(_, o)| !o.fell && o.balance_time <= 5.0)
                    .collect()
            })
            .collect();
        let count = balanced.iter().flatten().filter(|&&b| b).count();
        maps.push(RoaMap {
            controller: kind.name().to_string(),
            model_error: e,
            x1: x1s.clone(),
            x2: x2s.clone(),
            balanced,
            fraction: count as f64 / (n * n) as f64,
        });
    }
    for m in &maps {
        plot_roa(&out.join(roa_file(m)), m)?;
    }
    std::fs::write(out.join("roa.json"), serde_json::to_string(&maps)? + "\n")?;
    timings.push(("regions of attraction", t0.elapsed().as_secs_f64()));

    // 3. The network's lag: rate and step size, from 0.5 rad at 10 N (the bound is active).
    stage(3, "the network's lag by rate and step size", started);
    let t0 = Instant::now();
    let rates = [10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4, 3e4, 1e5];
    let steps = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2];
    let base = "x1 = 0.5\nu_max = 10.0\nstop_time = 6.0\n";
    let (_, by_rate) = run_sweep_text(
        &format!(
            "[parameters]\ncontroller = [\"prnn-abc-no-rls\", \"exact-qp\"]\nprnn_rate = {}\n{base}",
            list(&rates)
        ),
        &fmu,
    )?;
    let (_, by_step) = run_sweep_text(
        &format!(
            "[parameters]\ncontroller = [\"prnn-abc-no-rls\", \"exact-qp\"]\nstep_size = {}\n{base}",
            list(&steps)
        ),
        &fmu,
    )?;
    let lag = |runs: &sweep::RunOutcomes| -> Vec<LagPoint> {
        runs.iter()
            .map(|(v, o)| LagPoint {
                controller: v[0].to_string(),
                prnn_rate: v[8].to_string().parse().unwrap_or(f64::NAN),
                step_size: v[9].to_string().parse().unwrap_or(f64::NAN),
                outcome: *o,
            })
            .collect()
    };
    let (lag_rate, lag_step) = (lag(&by_rate), lag(&by_step));
    std::fs::write(
        out.join("lag.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "over_prnn_rate": lag_rate, "over_step_size": lag_step
        }))? + "\n",
    )?;
    plot_lag(&out.join("network-lag.png"), &lag_rate, &lag_step)?;
    timings.push(("network lag", t0.elapsed().as_secs_f64()));

    // 4. Robustness: the shipped sweep file through the sweep command's engine.
    stage(4, "the robustness sample", started);
    let t0 = Instant::now();
    let robust = Sweep::load(&options.robustness)?;
    let robust_dir = out.join("robustness");
    let robust_summary = sweep::run(
        &robust,
        &robust_dir,
        &sweep::Options {
            threads: None,
            shard: None,
            fmu: Some(options.fmu.clone()),
            progress: true,
        },
    )?;
    timings.push(("robustness sweep", t0.elapsed().as_secs_f64()));

    let bounds: std::collections::BTreeMap<String, f64> = scenarios
        .iter()
        .map(|(n, sc)| {
            let b = crate::controllers::BaselineSettings::of(sc)?;
            Ok((n.clone(), b.u_max.max(-b.u_min)))
        })
        .collect::<Result<_>>()?;
    let md = write_markdown(
        options,
        &bounds,
        &rows,
        &maps,
        &lag_rate,
        &lag_step,
        &robust_summary,
        &trajectory_figures,
        &timings,
        started.elapsed().as_secs_f64(),
    );
    stage(5, "writing REPORT.md and results.json", started);
    let path = out.join("REPORT.md");
    std::fs::write(&path, md)?;
    std::fs::write(
        out.join("headline.md"),
        headline(&rows, &maps, &robust_summary),
    )?;
    Ok(path)
}

fn roa_file(m: &RoaMap) -> String {
    if m.model_error == 0.0 {
        format!("region-of-attraction-{}.png", m.controller)
    } else {
        format!(
            "region-of-attraction-{}-model-error-{:+.0}.png",
            m.controller,
            m.model_error * 100.0
        )
    }
}

fn find<'a>(rows: &'a [ResultRow], s: &str, c: &str, p: &str) -> Option<&'a ResultRow> {
    rows.iter()
        .find(|r| r.scenario == s && r.controller == c && r.plant == p)
}

const REGULATION: [&str; 3] = ["regulation-0.2", "regulation-0.5", "regulation-1.0"];

/// The README's headline table.
pub fn headline(rows: &[ResultRow], maps: &[RoaMap], robust: &sweep::Summary) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| controller | regulation runs balanced (of 6) | mean 2 % settling time, regulation, analytic / s | mean integral u^2, regulation, analytic / N^2 s | region of attraction at 10 N (share of grid) | robustness sample: balanced | robustness: mean RMS error after 5 s / rad | longest raw command outside the bound, all scenarios / s |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for kind in ControllerKind::ALL {
        let c = kind.name();
        let reg: Vec<&ResultRow> = rows
            .iter()
            .filter(|r| r.controller == c && REGULATION.contains(&r.scenario.as_str()))
            .collect();
        let balanced = reg
            .iter()
            .filter(|r| !r.fell && r.balance_time <= 5.0)
            .count();
        let analytic: Vec<&&ResultRow> = reg.iter().filter(|r| r.plant == "analytic").collect();
        let mean = |g: &dyn Fn(&ResultRow) -> f64| {
            analytic.iter().map(|r| g(r)).sum::<f64>() / analytic.len().max(1) as f64
        };
        let roa = maps
            .iter()
            .find(|m| m.controller == c && m.model_error == 0.0)
            .map(|m| m.fraction)
            .unwrap_or(f64::NAN);
        let rb = robust.controllers.get(c);
        let outside = rows
            .iter()
            .filter(|r| r.controller == c)
            .map(|r| r.time_outside_bound)
            .fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "| `{c}` | {balanced} | {} | {} | {:.0} % | {} | {} | {} |",
            f(mean(&|r| r.settling_time)),
            f(mean(&|r| r.integral_u2)),
            100.0 * roa,
            rb.map(|r| format!("{:.0} %", 100.0 * r.success_rate))
                .unwrap_or_else(|| "-".into()),
            rb.map(|r| f(r.mean_rms_error_after_5s))
                .unwrap_or_else(|| "-".into()),
            f(outside)
        );
    }
    s
}

#[allow(clippy::too_many_arguments)]
fn write_markdown(
    options: &Options,
    bounds: &std::collections::BTreeMap<String, f64>,
    rows: &[ResultRow],
    maps: &[RoaMap],
    lag_rate: &[LagPoint],
    lag_step: &[LagPoint],
    robust: &sweep::Summary,
    trajectories: &[(&str, String)],
    timings: &[(&str, f64)],
    total: f64,
) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# PRNN-ABC against saturated backstepping, the exact QP, LQR and MPC\n"
    );
    let _ = writeln!(
        w,
        "Written by `prnn-cosim report` (or `cargo xtask report`) in {total:.0} s on {} threads. Every number below comes from that run: the shipped scenarios (`{}`), the sweep file `{}`, and the grids written in this section's text. The PRNN-ABC rows run the packaged FMU `{}` through the master's FMI importer; the baselines run in the master.\n",
        threads(),
        options.scenarios.display(),
        options.robustness.display(),
        options
            .fmu
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    let _ = writeln!(w, "## Controllers\n");
    let _ = writeln!(w, "| name | law |\n|---|---|");
    for (name, law) in [
        ("prnn-abc", "the FMU with its default estimator, the disturbance RLS (`rls_mode = 3`: the robust RLS plus a random-walk estimate of the disturbance, beyond the paper)"),
        ("prnn-abc-robust", "the FMU, robust RLS (`rls_mode = 2`: theta1 fixed, box projection, bounded covariance)"),
        ("prnn-abc-paper-rls", "the FMU, the paper's RLS (`rls_mode = 1`, eq. 36-40 as corrected by ERRATA 14-16)"),
        ("prnn-abc-no-rls", "the FMU without adaptation (`rls_mode = 0`)"),
        ("exact-qp", "`clip(-P/Q)`: the QP's exact minimiser, the network's limit for an infinite rate (ERRATA B.3), fixed model"),
        ("saturated-backstepping", "`clip(-E/B)`: the QP's minimiser for R = 0 (ERRATA 11, B.3), fixed model"),
        ("lqr", "`clip(u_ff - K z)`, z = (x1 - x1d, x2 - x1d'), K from the discrete Riccati equation of the exact ZOH discretisation at the communication step; Q = diag(100, 1), r = 0.01 (Bryson: 0.1 rad, 1 rad/s, 10 N), u_ff the linearised feedforward"),
        ("mpc", "condensed linear MPC on the same model, 12 steps of 40 ms (0.48 s), the LQR's weights with the DARE solution as terminal weight, the bound as a hard constraint; Clarabel every 1 ms period"),
    ] {
        let _ = writeln!(w, "| `{name}` | {law} |");
    }
    let _ = writeln!(
        w,
        "\nAll controllers use the model the scenario gives the controller (`[controller]` keys), the same gains c1 = c2 = 5 1/s, T = 1, R = 0.01 unless the scenario says otherwise, and regulate the pole only; the cart is free, as in the paper (ERRATA B.9). `time_outside_bound` is the time the raw command (before any clipping: `u_prnn` of eq. 32, `-P/Q`, `-E/B`, `u_ff - K z`, the MPC's first move) lay outside the bound by more than 1 uN; the applied force is always inside. `fell` means |x1| reached pi/2; a fallen run stops there. Settling is the 2 % band of the initial error; `balanced` means |x1 - x1d| <= 0.02 rad from `balance_time` on.\n"
    );

    let _ = writeln!(w, "## Headline\n");
    let _ = writeln!(w, "{}", headline(rows, maps, robust));

    // Scenarios.
    let _ = writeln!(
        w,
        "## Every shipped scenario, every controller, both plants\n"
    );
    let _ = writeln!(w, "Full rows in `results.json`.\n");
    let mut names: Vec<&str> = rows.iter().map(|r| r.scenario.as_str()).collect();
    names.dedup();
    for name in names {
        let _ = writeln!(w, "### {name}\n");
        let _ = writeln!(
            w,
            "| controller | plant | fell | settling / s | overshoot / % | max abs u / N | raw outside bound / s | RMS error after 5 s / rad | integral u^2 / N^2 s |\n|---|---|---|---|---|---|---|---|---|"
        );
        for r in rows.iter().filter(|r| r.scenario == name) {
            let _ = writeln!(
                w,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.controller,
                r.plant,
                if r.fell { "**yes**" } else { "no" },
                f(r.settling_time),
                f(r.overshoot_percent),
                f(r.max_abs_u),
                f(r.time_outside_bound),
                f(r.rms_error_after_5s),
                f(r.integral_u2)
            );
        }
        if let Some((_, file)) = trajectories.iter().find(|(n, _)| *n == name) {
            let _ = writeln!(w, "\n![every controller on {name}, analytic plant]({file})");
        }
        let _ = writeln!(w);
    }

    // Regions of attraction.
    let n = maps.first().map(|m| m.x1.len()).unwrap_or(0);
    let _ = writeln!(w, "## Regions of attraction at a 10 N bound\n");
    let _ = writeln!(
        w,
        "Grid of {n} x {n} initial states, x1(0) from -1.2 to 1.2 rad and x2(0) from -4 to 4 rad/s, analytic plant, 6 s runs; a point counts if the pole is balanced (|x1| <= 0.02 rad for good) within 5 s. No controller can hold the pole at rest beyond atan(10 N / (g (mc + m))) = {:.3} rad at this bound (ERRATA 8). Data in `roa.json`.\n",
        (10.0f64 / (9.8 * 1.1)).atan()
    );
    let _ = writeln!(
        w,
        "| controller | model error | share of the grid balanced | figure |\n|---|---|---|---|"
    );
    for m in maps {
        let file = roa_file(m);
        let _ = writeln!(
            w,
            "| `{}` | {:+.0} % | {:.1} % | [{file}]({file}) |",
            m.controller,
            m.model_error * 100.0,
            100.0 * m.fraction
        );
    }
    let _ = writeln!(w);
    for m in maps.iter().filter(|m| m.model_error == 0.0) {
        let _ = writeln!(
            w,
            "![region of attraction of {}]({})",
            m.controller,
            roa_file(m)
        );
    }
    let _ = writeln!(w);

    // Lag.
    let _ = writeln!(w, "## The cost of the network's lag\n");
    let _ = writeln!(
        w,
        "PRNN-ABC without adaptation against `exact-qp` (the same law with the network replaced by its equilibrium), regulation from 0.5 rad at 10 N (the bound is active for the first tenths of a second), analytic plant, 6 s. Over the network rate at h = 1 ms, then over the step size at a rate of 1000 1/s. Data in `lag.json`, figure `network-lag.png`.\n"
    );
    let _ = writeln!(w, "![network lag](network-lag.png)\n");
    let lag_table = |w: &mut String, points: &[LagPoint], by_rate: bool| {
        let _ = writeln!(
            w,
            "| {} | PRNN-ABC settling / s | exact-qp settling / s | PRNN-ABC integral u^2 | exact-qp integral u^2 | PRNN-ABC raw outside bound / s | PRNN-ABC fell |\n|---|---|---|---|---|---|---|",
            if by_rate { "rate / (1/s)" } else { "step / ms" }
        );
        let key_of = |p: &LagPoint| if by_rate { p.prnn_rate } else { p.step_size };
        let mut ours: Vec<&LagPoint> = points
            .iter()
            .filter(|p| p.controller == "prnn-abc-no-rls")
            .collect();
        ours.sort_by(|a, b| key_of(a).total_cmp(&key_of(b)));
        for p in ours {
            let Some(q) = points
                .iter()
                .find(|q| q.controller == "exact-qp" && key_of(q) == key_of(p))
            else {
                continue;
            };
            let key = if by_rate {
                f(p.prnn_rate)
            } else {
                f(p.step_size * 1e3)
            };
            let _ = writeln!(
                w,
                "| {key} | {} | {} | {} | {} | {} | {} |",
                f(p.outcome.settling_time),
                f(q.outcome.settling_time),
                f(p.outcome.integral_u2),
                f(q.outcome.integral_u2),
                f(p.outcome.time_outside_bound),
                if p.outcome.fell { "**yes**" } else { "no" }
            );
        }
        let _ = writeln!(w);
    };
    lag_table(w, lag_rate, true);
    lag_table(w, lag_step, false);

    // Robustness.
    let _ = writeln!(w, "## Robustness over a Monte-Carlo sample\n");
    let _ = writeln!(
        w,
        "`{}`: {}. {} runs, {} control periods in {:.1} s. Rows in `robustness/runs.csv`; run it alone with `prnn-cosim sweep {} --out DIR`.\n",
        options.robustness.display(),
        robust.description,
        robust.runs,
        robust.periods,
        robust.wall_time_s,
        options.robustness.display()
    );
    let _ = writeln!(
        w,
        "| controller | runs | fell | balanced within 5 s (0.02 rad band) | mean RMS error after 5 s / rad (runs that did not fall) | worst RMS error after 5 s / rad | longest raw command outside the bound / s |\n|---|---|---|---|---|---|---|"
    );
    for kind in ControllerKind::ALL {
        if let Some(c) = robust.controllers.get(kind.name()) {
            let _ = writeln!(
                w,
                "| `{}` | {} | {} | {:.1} % | {} | {} | {} |",
                kind.name(),
                c.runs,
                c.fell,
                100.0 * c.success_rate,
                f(c.mean_rms_error_after_5s),
                f(c.max_rms_error_after_5s),
                f(c.max_time_outside_bound)
            );
        }
    }
    let _ = writeln!(w);

    claims(w, bounds, rows, maps, lag_rate, lag_step, robust);

    let _ = writeln!(w, "## Reproducing\n");
    let _ = writeln!(
        w,
        "`cargo xtask fmu` then `prnn-cosim report` (or `cargo xtask report`). Sections and their wall time in this run:\n"
    );
    for (name, t) in timings {
        let _ = writeln!(w, "- {name}: {t:.1} s");
    }
    s
}

fn get(rows: &[ResultRow], s: &str, c: &str, p: &str) -> ResultRow {
    find(rows, s, c, p).cloned().unwrap_or(ResultRow {
        scenario: s.into(),
        controller: c.into(),
        plant: p.into(),
        fell: true,
        settling_time: f64::NAN,
        overshoot_percent: f64::NAN,
        max_abs_u: f64::NAN,
        time_outside_bound: f64::NAN,
        rms_error_after_5s: f64::NAN,
        integral_u2: f64::NAN,
        max_abs_x1: f64::NAN,
        balance_time: f64::NAN,
    })
}

/// The paper's claims against the numbers.
#[allow(clippy::too_many_arguments)]
fn claims(
    w: &mut String,
    bounds: &std::collections::BTreeMap<String, f64>,
    rows: &[ResultRow],
    maps: &[RoaMap],
    lag_rate: &[LagPoint],
    lag_step: &[LagPoint],
    robust: &sweep::Summary,
) {
    let _ = writeln!(w, "## The paper's claims against the numbers\n");
    let roa = |c: &str, e: f64| {
        maps.iter()
            .find(|m| m.controller == c && m.model_error == e)
            .map(|m| m.fraction)
            .unwrap_or(f64::NAN)
    };

    // Asymptotic stability.
    let reg_ok = rows
        .iter()
        .filter(|r| r.controller == "prnn-abc" && REGULATION.contains(&r.scenario.as_str()))
        .filter(|r| !r.fell && r.balance_time <= 5.0)
        .count();
    let step = get(rows, "step-disturbance", "prnn-abc-no-rls", "analytic");
    let step_lqr = get(rows, "step-disturbance", "lqr", "analytic");
    let near = get(rows, "near-horizontal", "prnn-abc", "analytic");
    let (kappa, kappa_min) = {
        let d = prnn_abc::ControllerParams::default();
        let lin = crate::linear::PoleLinearisation::of(&d.model);
        let tb2 = d.t * lin.b * lin.b;
        (tb2 / (tb2 + d.r), lin.a / (lin.a + 1.0 + d.c1 * d.c2))
    };
    let _ = writeln!(w, "**Asymptotic stability (Theorem 2).** PRNN-ABC balances {reg_ok} of the 6 regulation runs (3 scenarios x 2 plants) and recovers from 1.4 rad at 300 N ({} on the analytic plant, settling {} s). The stability is local: at 10 N it balances {:.0} % of the grid of initial states, against {:.0} % for `exact-qp`, {:.0} % for `saturated-backstepping`, {:.0} % for `lqr` and {:.0} % for `mpc`; global stability under a bound is impossible (ERRATA 8). With the step disturbance of 2 rad/s^2 and no adaptation the error does not go to zero: RMS {} rad after 5 s (`lqr`: {} rad), because d drops out of eq. 12-18 (ERRATA 2: only ultimate boundedness holds for d != 0). The proof also assumes R = 0 while Theorem 2(b) asks for R > 0 (ERRATA 11); the runs use R = 0.01, for which the linearised condition of ERRATA 11, kappa = T B^2/(T B^2 + R) > a/(a + 1 + c1 c2), reads {:.4} > {:.4} at the default model ({}).\n",
        if near.fell { "it falls" } else { "balanced" },
        f(near.settling_time),
        100.0 * roa("prnn-abc", 0.0),
        100.0 * roa("exact-qp", 0.0),
        100.0 * roa("saturated-backstepping", 0.0),
        100.0 * roa("lqr", 0.0),
        100.0 * roa("mpc", 0.0),
        f(step.rms_error_after_5s),
        f(step_lqr.rms_error_after_5s),
        kappa,
        kappa_min,
        if kappa > kappa_min { "holds" } else { "violated" },
    );

    // Optimal control effort.
    let mut effort = String::new();
    for s in REGULATION {
        let vals: Vec<String> = [
            "prnn-abc",
            "exact-qp",
            "saturated-backstepping",
            "lqr",
            "mpc",
        ]
        .iter()
        .map(|c| format!("`{c}` {}", f(get(rows, s, c, "analytic").integral_u2)))
        .collect();
        let _ = write!(effort, "{s}: {}; ", vals.join(", "));
    }
    let (mut less, mut faster) = (0, 0);
    for sc in REGULATION {
        let (p, m) = (
            get(rows, sc, "prnn-abc", "analytic"),
            get(rows, sc, "mpc", "analytic"),
        );
        less += usize::from(p.integral_u2 < m.integral_u2);
        faster += usize::from(p.settling_time < m.settling_time);
    }
    let (p05, m05) = (
        get(rows, "regulation-0.5", "prnn-abc", "analytic"),
        get(rows, "regulation-0.5", "mpc", "analytic"),
    );
    let _ = writeln!(w, "**Optimal control effort.** The QP is instantaneous: it minimises a weighted sum of the force and the backstepping residual at each instant, not a cost over the trajectory, and its solution is the saturated backstepping force scaled by T B^2/(T B^2 + R) (ERRATA B.3). Integral of u^2 on the analytic plant (N^2 s): {effort}On regulation-0.5 PRNN-ABC settles in {} s with {} N^2 s, the MPC, which does optimise over a horizon, in {} s with {} N^2 s. Over the 3 regulation scenarios PRNN-ABC spends less effort than the MPC on {less} and settles faster on {faster}: less effort is bought with slower settling, a trade-off the weights set, not an optimum the paper's QP reaches over the trajectory.\n",
        f(p05.settling_time), f(p05.integral_u2), f(m05.settling_time), f(m05.integral_u2));

    // Constraint satisfaction.
    let raw_prnn = rows
        .iter()
        .filter(|r| r.controller.starts_with("prnn-abc"))
        .map(|r| r.time_outside_bound)
        .fold(0.0, f64::max);
    let raw_mpc = rows
        .iter()
        .filter(|r| r.controller == "mpc")
        .map(|r| r.time_outside_bound)
        .fold(0.0, f64::max);
    let robust_max = |prefix: &str, exact: bool| {
        robust
            .controllers
            .iter()
            .filter(|(k, _)| {
                if exact {
                    k.as_str() == prefix
                } else {
                    k.starts_with(prefix)
                }
            })
            .map(|(_, c)| c.max_time_outside_bound)
            .fold(0.0, f64::max)
    };
    let (raw_prnn_robust, raw_mpc_robust) =
        (robust_max("prnn-abc", false), robust_max("mpc", true));
    let applied_ok = rows
        .iter()
        .all(|r| bounds.get(&r.scenario).is_some_and(|&b| r.max_abs_u <= b));
    let _ = writeln!(w, "**Constraint satisfaction.** The applied force stays within the bound in every shipped scenario's run of every controller ({}), but for PRNN-ABC only because the FMU projects the network's output (ERRATA B.2): the raw output u_prnn of eq. 32 lies outside the bound for up to {} s of a shipped scenario's run and up to {} s of a run of the robustness sample (with the warm start phi(0) = phi*(x0) of ERRATA B.1; with phi(0) = 0 the very first output violates any active bound). The MPC holds the bound as a hard constraint of its QP: its raw command is never outside (longest, scenarios and robustness sample: {} s). The clipped baselines' raw commands (-P/Q, -E/B, u_ff - K z) lie outside whenever the bound is active, by construction.\n",
        if applied_ok { "max |u| never exceeds the scenario's bound" } else { "**not so: some max |u| exceeds the scenario's bound, see the tables**" },
        f(raw_prnn), f(raw_prnn_robust), f(raw_mpc.max(raw_mpc_robust)));

    // Fast convergence.
    let exact = lag_rate
        .iter()
        .find(|p| p.controller == "exact-qp")
        .map(|p| p.outcome)
        .unwrap_or_else(|| lag_rate[0].outcome);
    let mut by_rate: Vec<&LagPoint> = lag_rate
        .iter()
        .filter(|p| p.controller == "prnn-abc-no-rls")
        .collect();
    by_rate.sort_by(|a, b| a.prnn_rate.total_cmp(&b.prnn_rate));
    // The lowest rate from which on every higher rate matches too.
    let matches = |p: &LagPoint| {
        !p.outcome.fell
            && (p.outcome.settling_time - exact.settling_time).abs()
                <= 0.01 * exact.settling_time + 1e-3
            && (p.outcome.integral_u2 - exact.integral_u2).abs() <= 0.01 * exact.integral_u2
    };
    let within = by_rate
        .iter()
        .enumerate()
        .find(|(i, _)| by_rate[*i..].iter().all(|p| matches(p)))
        .map(|(_, p)| p.prnn_rate);
    let better = by_rate
        .iter()
        .filter(|p| !p.outcome.fell && p.outcome.settling_time < 0.99 * exact.settling_time)
        .count();
    let slowest = by_rate.first().map(|p| (p.prnn_rate, p.outcome));
    let coarse = lag_step
        .iter()
        .filter(|p| p.controller == "prnn-abc-no-rls")
        .max_by(|a, b| a.step_size.total_cmp(&b.step_size))
        .map(|p| (p.step_size, p.outcome));
    let _ = writeln!(w, "**Fast convergence of the network.** The network's rate is lambda = 1/vartheta (ERRATA 6, 9: the paper's vartheta is a time constant), and on an active bound it converges at lambda/Q only (ERRATA 8, 22). At h = 1 ms PRNN-ABC matches `exact-qp` to 1 % in settling time and integral of u^2 from a rate of {} 1/s on; at {} 1/s it settles in {} s ({}) against {} s. Over the step size at 1000 1/s, at {} ms it settles in {} s{}. It settles more than 1 % faster than `exact-qp` at {better} of the {} rates: the network is a first-order lag on the way to the exact clip (ERRATA B.3), so at best it reproduces `exact-qp`.\n",
        within.map(f).unwrap_or_else(|| "none of the rates tried".into()),
        slowest.map(|s| f(s.0)).unwrap_or_default(),
        slowest.map(|s| f(s.1.settling_time)).unwrap_or_default(),
        slowest.map(|s| if s.1.fell { "it falls" } else { "balanced" }).unwrap_or_default(),
        f(exact.settling_time),
        coarse.map(|c| f(c.0 * 1e3)).unwrap_or_default(),
        coarse.map(|c| f(c.1.settling_time)).unwrap_or_default(),
        coarse.map(|c| if c.1.fell { " (it falls)" } else { "" }).unwrap_or_default(),
        by_rate.len(),
    );

    // Adaptation.
    let ad = |c: &str| get(rows, "adaptation", c, "analytic");
    let rb = |c: &str| {
        robust
            .controllers
            .get(c)
            .map(|s| (s.success_rate, s.mean_rms_error_after_5s))
            .unwrap_or((f64::NAN, f64::NAN))
    };
    let _ = writeln!(w, "**Adaptation.** On the adaptation scenario (model 1.5 times the plant, d = 0.1 sin 2t, tracking) the RMS error after 5 s is {} rad with the disturbance RLS (the FMU's default, beyond the paper), {} rad with the robust RLS, {} rad with the paper's RLS{}, {} rad without adaptation, {} rad for `exact-qp`, {} rad for `lqr` and {} rad for `mpc`. Over the robustness sample (+-50 % model error with disturbances) the share balanced within 5 s and the mean RMS error are: disturbance RLS {:.0} % / {} rad, robust RLS {:.0} % / {} rad, paper's RLS {:.0} % / {} rad, no adaptation {:.0} % / {} rad, `lqr` {:.0} % / {} rad, `mpc` {:.0} % / {} rad. The region of attraction under a model error of -50 % / +50 %: disturbance RLS {:.0} % / {:.0} %, robust RLS {:.0} % / {:.0} %, paper's RLS {:.0} % / {:.0} %, no adaptation {:.0} % / {:.0} % of the grid. The paper's estimator is structurally near-degenerate and drifts to non-physical estimates under a disturbance (ERRATA B.7, 14-16).\n",
        f(ad("prnn-abc").rms_error_after_5s),
        f(ad("prnn-abc-robust").rms_error_after_5s),
        f(ad("prnn-abc-paper-rls").rms_error_after_5s),
        if ad("prnn-abc-paper-rls").fell { " (the pole falls)" } else { "" },
        f(ad("prnn-abc-no-rls").rms_error_after_5s),
        f(ad("exact-qp").rms_error_after_5s),
        f(ad("lqr").rms_error_after_5s),
        f(ad("mpc").rms_error_after_5s),
        100.0 * rb("prnn-abc").0, f(rb("prnn-abc").1),
        100.0 * rb("prnn-abc-robust").0, f(rb("prnn-abc-robust").1),
        100.0 * rb("prnn-abc-paper-rls").0, f(rb("prnn-abc-paper-rls").1),
        100.0 * rb("prnn-abc-no-rls").0, f(rb("prnn-abc-no-rls").1),
        100.0 * rb("lqr").0, f(rb("lqr").1),
        100.0 * rb("mpc").0, f(rb("mpc").1),
        100.0 * roa("prnn-abc", -0.5), 100.0 * roa("prnn-abc", 0.5),
        100.0 * roa("prnn-abc-robust", -0.5), 100.0 * roa("prnn-abc-robust", 0.5),
        100.0 * roa("prnn-abc-paper-rls", -0.5), 100.0 * roa("prnn-abc-paper-rls", 0.5),
        100.0 * roa("prnn-abc-no-rls", -0.5), 100.0 * roa("prnn-abc-no-rls", 0.5),
    );
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(23, 190, 207),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(0, 0, 0),
];

fn plot_traces(path: &Path, title: &str, traces: &[(ControllerKind, Vec<[f64; 4]>)]) -> Result<()> {
    let root = BitMapBackend::new(path, (1100, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(40);
    header.titled(
        &format!("{title}: every controller, analytic plant"),
        ("sans-serif", 22),
    )?;
    let panels = body.split_evenly((2, 1));
    let t_end = traces
        .iter()
        .filter_map(|(_, t)| t.last().map(|p| p[0]))
        .fold(0.0, f64::max)
        .max(1e-3);
    for (pi, (caption, col)) in [("pole angle x1 / rad", 1usize), ("force u / N", 3)]
        .into_iter()
        .enumerate()
    {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, t) in traces {
            for p in t {
                if p[col].is_finite() {
                    lo = lo.min(p[col]);
                    hi = hi.max(p[col]);
                }
            }
        }
        if !lo.is_finite() || hi - lo < 1e-9 {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(&panels[pi])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .caption(caption, ("sans-serif", 18))
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("t / s").draw()?;
        for (i, (kind, t)) in traces.iter().enumerate() {
            let style = COLORS[i % COLORS.len()].stroke_width(2);
            chart
                .draw_series(LineSeries::new(t.iter().map(|p| (p[0], p[col])), style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        if col == 1 {
            chart.draw_series(LineSeries::new(
                traces[0].1.iter().map(|p| (p[0], p[2])),
                BLACK.mix(0.4).stroke_width(1),
            ))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn plot_roa(path: &Path, m: &RoaMap) -> Result<()> {
    let root = BitMapBackend::new(path, (640, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let (dx, dy) = ((m.x1[1] - m.x1[0]) / 2.0, (m.x2[1] - m.x2[0]) / 2.0);
    let title = format!(
        "region of attraction: {}, 10 N, model error {:+.0} % ({:.0} % balanced)",
        m.controller,
        m.model_error * 100.0,
        100.0 * m.fraction
    );
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption(title, ("sans-serif", 15))
        .build_cartesian_2d(
            (m.x1[0] - dx)..(m.x1[m.x1.len() - 1] + dx),
            (m.x2[0] - dy)..(m.x2[m.x2.len() - 1] + dy),
        )?;
    chart
        .configure_mesh()
        .x_desc("x1(0) / rad")
        .y_desc("x2(0) / (rad/s)")
        .draw()?;
    let ok = RGBColor(44, 160, 44);
    let bad = RGBColor(230, 230, 230);
    chart.draw_series(m.balanced.iter().enumerate().flat_map(|(r, cells)| {
        cells.iter().enumerate().map(move |(c, &b)| {
            let (x, y) = (m.x1[c], m.x2[r]);
            Rectangle::new(
                [(x - dx, y - dy), (x + dx, y + dy)],
                if b { ok.filled() } else { bad.filled() },
            )
        })
    }))?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn plot_lag(path: &Path, by_rate: &[LagPoint], by_step: &[LagPoint]) -> Result<()> {
    let root = BitMapBackend::new(path, (1100, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    let series =
        |points: &[LagPoint], c: &str, key: &dyn Fn(&LagPoint) -> f64| -> Vec<(f64, f64)> {
            points
                .iter()
                .filter(|p| p.controller == c && p.outcome.settling_time.is_finite())
                .map(|p| (key(p).log10(), p.outcome.settling_time))
                .collect()
        };
    for (i, (points, caption, key, xdesc)) in [
        (
            by_rate,
            "settling time over the network rate (h = 1 ms)",
            (&|p: &LagPoint| p.prnn_rate) as &dyn Fn(&LagPoint) -> f64,
            "log10 rate / (1/s)",
        ),
        (
            by_step,
            "settling time over the step size (rate 1000 1/s)",
            &|p: &LagPoint| p.step_size * 1e3,
            "log10 step / ms",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let a = series(points, "prnn-abc-no-rls", key);
        let b = series(points, "exact-qp", key);
        let all: Vec<&(f64, f64)> = a.iter().chain(&b).collect();
        let (x0, x1) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.0), h.max(p.0))
            });
        let y1 = all.iter().map(|p| p.1).fold(0.0, f64::max).max(0.1) * 1.1;
        let (x0, x1) = if x0.is_finite() {
            (x0 - 0.1, x1 + 0.1)
        } else {
            (0.0, 1.0)
        };
        let mut chart = ChartBuilder::on(&panels[i])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .caption(caption, ("sans-serif", 16))
            .build_cartesian_2d(x0..x1, 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc(xdesc)
            .y_desc("2 % settling time / s")
            .draw()?;
        for (name, pts, color) in [
            ("prnn-abc-no-rls", &a, COLORS[0]),
            ("exact-qp", &b, COLORS[3]),
        ] {
            let style = color.stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))?
                .label(name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
