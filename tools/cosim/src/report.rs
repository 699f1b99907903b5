//! `report`: PRNN-ABC against the baselines, written to `out/report/`: `REPORT.md`,
//! `headline.md`, the data behind every number (`results.json`, `roa.json`, `lag.json`,
//! `robustness.json` with the samples' `robustness/<sample>/runs.csv`, `tuning.json`,
//! `margins.json`, `front.json`, `delay.json`, `sensitivity.json`, `cost.json`),
//! `citations.json` (every number of the headline and the claims with the datum it comes from)
//! and the figures.
//!
//! The samples run at the default gains and with every controller tuned to one settling time
//! (`prnn-abc`'s and the default LQR's, [`crate::samples`]): the headline compares at equal
//! speed first.
//!
//! Every number in the report is computed by this command from the shipped scenarios, the
//! robustness sweep file and the grids written in this module; nothing is copied in. The
//! controllers are compared in groups of what they know ([`Knowledge`]): the fixed model, the
//! fixed model plus the disturbance estimate every controller can have, and adapted parameters.

use crate::controllers::{ControllerKind, Knowledge};
use crate::evaluate::{evaluate, Outcome};
use crate::fmi_import::Fmu;
use crate::roa::{grid_map, RecoverableSet, RoaMap};
use crate::samples::{balanced, sample_stats, tuned_by_r, variant_text, VARIANTS};
pub use crate::samples::{ControllerStats, Paired, SampleReport, SampleTuning};
use crate::scenario::{PlantKind, Scenario, StartValue};
use crate::stats::{bootstrap_mean_ci, mean};
use crate::sweep::{self, RunOutcomes, Sweep};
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
    /// What the controller knows ([`Knowledge::title`]).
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

/// One number of the prose and the datum it shows.
#[derive(Debug, Clone, Serialize)]
pub struct Citation {
    /// The text as printed.
    pub text: String,
    /// The file in the report folder.
    pub file: String,
    /// The datum in the file: `key=value` selectors and field names, `/`-separated.
    pub path: String,
    /// How it is printed: `sig3` ([`fmt_num`]), `pct0` / `pct1` (100 x the value, 0 or 1
    /// decimals), `int`.
    pub format: String,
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
    /// The quick mode of the test command: a few draws per sample, a short tuning sweep, small
    /// grids. Every section and file is still written.
    pub quick: bool,
}

fn threads() -> usize {
    rayon::current_num_threads()
}

/// A number for a table: 3 significant digits, `inf`, or `-` for undefined.
pub fn fmt_num(v: f64) -> String {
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

use fmt_num as f;

/// The numbers of the headline and the claims, each recorded with its source.
#[derive(Default)]
struct Cites(Vec<Citation>);

impl Cites {
    fn cite(&mut self, text: String, file: &str, path: String, format: &str) -> String {
        self.0.push(Citation {
            text: text.clone(),
            file: file.into(),
            path,
            format: format.into(),
        });
        text
    }
    /// `v` as [`fmt_num`] prints it.
    fn num(&mut self, v: f64, file: &str, path: String) -> String {
        self.cite(f(v), file, path, "sig3")
    }
    /// `100 v` with `decimals` decimals.
    fn pct(&mut self, v: f64, decimals: usize, file: &str, path: String) -> String {
        let text = format!("{:.decimals$}", 100.0 * v);
        self.cite(
            text,
            file,
            path,
            if decimals == 0 { "pct0" } else { "pct1" },
        )
    }
    fn int(&mut self, v: usize, file: &str, path: String) -> String {
        self.cite(v.to_string(), file, path, "int")
    }
}

fn progress(len: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("  {bar:40} {pos}/{len} runs, eta {eta}")
            .expect("a valid template"),
    );
    bar
}

/// A sweep from TOML text, run on all cores; the outcomes in run order.
fn run_sweep_text(text: &str, fmu: &Fmu) -> Result<(Sweep, RunOutcomes)> {
    let sw = Sweep::parse(text)?;
    let ids: Vec<usize> = (0..sw.len()).collect();
    let bar = progress(ids.len());
    let outcomes = sweep::run_ids(&sw, &ids, Some(fmu), None, Some(&bar))?;
    bar.finish_and_clear();
    Ok((sw, outcomes))
}

/// `value` as pretty-printed JSON with a final newline, in `path`.
fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

/// The report's stages, announced as they start (one plain line each on stderr).
const STAGES: usize = 10;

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

fn geomspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    linspace(lo.ln(), hi.ln(), n)
        .into_iter()
        .map(f64::exp)
        .collect()
}

fn row(scenario: &str, kind: ControllerKind, plant: PlantKind, o: &Outcome) -> ResultRow {
    ResultRow {
        scenario: scenario.to_string(),
        controller: kind.name().to_string(),
        group: kind.knowledge().title().to_string(),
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

/// `scenario` with the gain of `kind` set to `gain`.
fn with_gain(scenario: &Scenario, kind: ControllerKind, gain: f64) -> Scenario {
    let mut s = scenario.clone();
    if tuned_by_r(kind) {
        s.lqr_weights.r = gain;
    } else {
        for key in ["c1", "c2"] {
            s.controller.insert(key.into(), StartValue::Real(gain));
        }
    }
    s
}

fn tuning_point(
    kind: ControllerKind,
    fmu: &Fmu,
    scenario: &Scenario,
    gain: f64,
) -> Result<TuningPoint> {
    let sc = with_gain(scenario, kind, gain);
    let o = evaluate(kind, Some(fmu), &sc, PlantKind::Analytic, true, &mut |_| {})?;
    Ok(TuningPoint {
        controller: kind.name().into(),
        gain_name: crate::samples::gain_name(kind).into(),
        gain,
        settling_time: o.settling_time,
        integral_u2: o.integral_u2,
        fell: o.fell,
    })
}

/// The controllers of the tuning study.
const TUNED: [ControllerKind; 7] = [
    ControllerKind::PrnnAbc,
    ControllerKind::PrnnAbcNoRls,
    ControllerKind::ExactQp,
    ControllerKind::SaturatedBackstepping,
    ControllerKind::Lqr,
    ControllerKind::Mpc,
    ControllerKind::LqrDob,
];

/// The gain of `kind` whose settling time is within 2 % of `target`, by bisection in the log of
/// the gain between the two points of the sweep that bracket it.
fn match_settling(
    kind: ControllerKind,
    fmu: &Fmu,
    scenario: &Scenario,
    points: &[TuningPoint],
    target: f64,
) -> Result<Option<TuningPoint>> {
    let mut mine: Vec<&TuningPoint> = points
        .iter()
        .filter(|p| p.controller == kind.name() && !p.fell && p.settling_time.is_finite())
        .collect();
    mine.sort_by(|a, b| a.gain.total_cmp(&b.gain));
    let bracket = mine.windows(2).find(|w| {
        let (a, b) = (w[0].settling_time - target, w[1].settling_time - target);
        a == 0.0 || a.signum() != b.signum()
    });
    let Some(w) = bracket else { return Ok(None) };
    let (mut lo, mut hi) = (w[0].clone(), w[1].clone());
    for _ in 0..40 {
        for p in [&lo, &hi] {
            if (p.settling_time - target).abs() <= 0.02 * target {
                return Ok(Some(p.clone()));
            }
        }
        let mid = (lo.gain.ln() * 0.5 + hi.gain.ln() * 0.5).exp();
        let p = tuning_point(kind, fmu, scenario, mid)?;
        if p.fell || !p.settling_time.is_finite() {
            return Ok(None);
        }
        if (p.settling_time - target).signum() == (lo.settling_time - target).signum() {
            lo = p;
        } else {
            hi = p;
        }
    }
    Ok(None)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs every part of the report and writes it; returns the path of REPORT.md.
pub fn run(options: &Options) -> Result<PathBuf> {
    let started = Instant::now();
    let out = &options.out;
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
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
    write_json(&out.join("results.json"), &rows)?;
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
        let bound = crate::controllers::BaselineSettings::of(sc)?;
        let file = format!("controllers-{name}.png");
        plot_traces(&out.join(&file), name, &traces, (bound.u_min, bound.u_max))?;
        trajectory_figures.push((name, file));
    }
    timings.push(("scenarios", t0.elapsed().as_secs_f64()));

    // 2. The cost of a period of each controller.
    stage(2, "the cost of a period of each controller", started);
    let t0 = Instant::now();
    let reg02 = scenarios
        .iter()
        .find(|(n, _)| n == "regulation-0.2")
        .map(|(_, s)| s.clone())
        .context("the scenario regulation-0.2 is needed for the cost and tuning studies")?;
    let mut costs = Vec::new();
    for kind in ControllerKind::ALL {
        let mut samples = Vec::new();
        for _ in 0..3 {
            let t = Instant::now();
            let o = evaluate(
                kind,
                Some(&fmu),
                &reg02,
                PlantKind::Analytic,
                false,
                &mut |_| {},
            )?;
            samples.push(t.elapsed().as_secs_f64() * 1e9 / o.periods.max(1) as f64);
        }
        costs.push(Cost {
            controller: kind.name().into(),
            ns_per_period: median(samples),
        });
    }
    write_json(&out.join("cost.json"), &costs)?;
    timings.push(("cost per period", t0.elapsed().as_secs_f64()));

    // 3. Regions of attraction at a 10 N bound.
    stage(3, "regions of attraction", started);
    let t0 = Instant::now();
    let n = if quick { 5 } else { options.roa_points.max(3) };
    let x1s = linspace(-1.2, 1.2, n);
    let x2s = linspace(-4.0, 4.0, n);
    let cases: Vec<(ControllerKind, f64, f64)> = ControllerKind::ALL
        .iter()
        .flat_map(|&k| {
            [
                (k, 0.0, 0.0),
                (k, -0.5, 0.0),
                (k, 0.5, 0.0),
                (k, 0.0, ROA_DISTURBANCE),
            ]
        })
        .collect();
    let bar = progress(cases.len() * n * n);
    let mut maps = Vec::new();
    for (kind, e, d) in cases {
        maps.push(grid_map(
            kind,
            e,
            d,
            10.0,
            &x1s,
            &x2s,
            6.0,
            Some(&fmu),
            Some(&bar),
        )?);
    }
    bar.finish_and_clear();
    for m in &maps {
        let set = RecoverableSet::new(&prnn_abc::ModelParams::default(), 10.0, m.disturbance);
        plot_roa(&out.join(roa_file(m)), m, &set)?;
    }
    std::fs::write(out.join("roa.json"), serde_json::to_string(&maps)? + "\n")?;
    timings.push(("regions of attraction", t0.elapsed().as_secs_f64()));

    // 4. The network's lag: rate and step size, from 0.5 rad at 10 N (the bound is active).
    stage(4, "the network's lag by rate and step size", started);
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
    let lag = |runs: &RunOutcomes| -> Vec<LagPoint> {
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

    // 5. Tuning: Pareto fronts and every controller matched to two settling times.
    stage(
        5,
        "tuning: settling time against effort, two matched speeds, the loops' margins",
        started,
    );
    let t0 = Instant::now();
    let k = if quick { 4 } else { 12 };
    let gains: Vec<(ControllerKind, f64)> = ControllerKind::ALL
        .iter()
        .flat_map(|&kind| {
            // The grid and the default gain (r = 0.01, c1 = c2 = 5 1/s).
            let mut grid = if tuned_by_r(kind) {
                let mut g = geomspace(1e-4, 10.0, k);
                g.push(crate::linear::Weights::default().r);
                g
            } else {
                let mut g = geomspace(1.5, 30.0, k);
                g.push(prnn_abc::ControllerParams::default().c1);
                g
            };
            grid.sort_by(f64::total_cmp);
            grid.into_iter().map(move |g| (kind, g))
        })
        .collect();
    let points: Vec<TuningPoint> = gains
        .par_iter()
        .map(|&(kind, g)| tuning_point(kind, &fmu, &reg02, g))
        .collect::<Result<_>>()?;
    let settling_of = |c: &str| {
        rows.iter()
            .find(|r| r.scenario == "regulation-0.2" && r.controller == c && r.plant == "analytic")
            .map(|r| r.settling_time)
            .unwrap_or(f64::NAN)
    };
    let target = settling_of(ControllerKind::PrnnAbc.name());
    let fast_target = settling_of(ControllerKind::Lqr.name());
    let match_all = |target: f64| -> Result<Vec<TuningPoint>> {
        Ok(ControllerKind::ALL
            .par_iter()
            .map(|&kind| match_settling(kind, &fmu, &reg02, &points, target))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect())
    };
    let matched = match_all(target)?;
    let matched_fast = match_all(fast_target)?;
    let tuning = Tuning {
        target_settling_time: target,
        points,
        matched,
        fast_target_settling_time: fast_target,
        matched_fast,
    };
    write_json(&out.join("tuning.json"), &tuning)?;
    plot_pareto(&out.join("tuning-pareto.png"), &tuning)?;

    // Margins of every loop at each tuning.
    eprintln!("  the margins of every loop at the three tunings");
    let tunings = sample_tunings(&tuning);
    let mut margins = Vec::new();
    for (tune, gains) in &tunings {
        let rows: Vec<crate::margins::Margins> = ControllerKind::ALL
            .par_iter()
            .filter_map(|&kind| {
                let gain = match gains {
                    None => Some(default_gain(kind)),
                    Some(g) => g.iter().find(|(k, _)| *k == kind).map(|(_, g)| *g),
                }?;
                let sc = with_gain(&reg02, kind, gain);
                Some(crate::margins::margins(
                    kind,
                    Some(&fmu),
                    &sc,
                    &crate::margins::MarginOptions::default(),
                ))
            })
            .collect::<Result<_>>()?;
        margins.push(MarginsAt {
            tuning: tune.name.clone(),
            controllers: rows,
        });
    }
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
    let mut samples = Vec::new();
    for (tune, gains) in &tunings {
        for (variant_name, params, variant) in VARIANTS {
            let name = sample_name(variant_name, tune);
            let text = variant_text(
                &base,
                params,
                quick.then_some(QUICK_DRAWS),
                gains.as_deref(),
            )?;
            eprintln!("  sample {name}");
            samples.push(run_sample(
                &name,
                variant_name,
                variant,
                tune,
                &text,
                &out.join("robustness").join(&name),
                &options.fmu,
            )?);
        }
    }
    // Unmodelled dynamics, on fewer draws, at the defaults and at prnn-abc's speed.
    for (tune, gains) in tunings.iter().take(2) {
        for (variant_name, params, variant, draws) in UNMODELLED {
            let name = sample_name(variant_name, tune);
            let draws = if quick { QUICK_DRAWS } else { draws };
            let text = variant_text(&base, params, Some(draws), gains.as_deref())?;
            eprintln!("  sample {name}");
            samples.push(run_sample(
                &name,
                variant_name,
                variant,
                tune,
                &text,
                &out.join("robustness").join(&name),
                &options.fmu,
            )?);
        }
    }
    write_json(&out.join("robustness.json"), &samples)?;
    timings.push(("robustness samples", t0.elapsed().as_secs_f64()));

    // 7. The effort front: every controller over its gain on the first draws of the sample.
    stage(
        7,
        "the RMS-against-effort front over each controller's gain",
        started,
    );
    let t0 = Instant::now();
    let front_draws = if quick { QUICK_DRAWS } else { FRONT_DRAWS };
    let mut front = Vec::new();
    for (k, &(c, r)) in FRONT_GAINS.iter().enumerate() {
        let gains: Vec<(ControllerKind, f64)> = ControllerKind::ALL
            .iter()
            .map(|&kind| (kind, if tuned_by_r(kind) { r } else { c }))
            .collect();
        let text = variant_text(&base, "", Some(front_draws), Some(&gains))?;
        eprintln!(
            "  front point {}/{}: c1 = c2 = {c} 1/s, r = {r} 1/N^2",
            k + 1,
            FRONT_GAINS.len()
        );
        let (sw, outcomes) = run_sweep_text(&text, &fmu)?;
        front.extend(sample_stats(&sw, &outcomes));
    }
    std::fs::write(
        out.join("front.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "draws": front_draws, "points": front
        }))? + "\n",
    )?;
    plot_front(&out.join("effort-front.png"), &front)?;
    timings.push(("effort front", t0.elapsed().as_secs_f64()));

    // 8. Measurement delay from 1 to 50 ms, at the defaults and at prnn-abc's speed.
    stage(
        8,
        "the delay sweep (1 to 50 ms of measurement delay)",
        started,
    );
    let t0 = Instant::now();
    let delay_draws = if quick { QUICK_DRAWS } else { DELAY_DRAWS };
    let mut delays = Vec::new();
    for (tune, gains) in tunings.iter().take(2) {
        let gains: Vec<(ControllerKind, f64)> = gains.clone().unwrap_or_else(|| {
            ControllerKind::ALL
                .iter()
                .map(|&k| (k, default_gain(k)))
                .collect()
        });
        for steps in DELAY_STEPS {
            // Beyond MPC_DELAY_LIMIT the MPCs' interior-point solves take seconds per run.
            let kept: Vec<(ControllerKind, f64)> = gains
                .iter()
                .copied()
                .filter(|(k, _)| steps <= MPC_DELAY_LIMIT || !is_mpc(*k))
                .collect();
            let text = variant_text(
                &base,
                &format!("delay = {steps}\n"),
                Some(delay_draws),
                Some(&kept),
            )?;
            eprintln!("  {} ms of delay, {}", steps, tune.name);
            let (sw, outcomes) = run_sweep_text(&text, &fmu)?;
            delays.push(DelayPoint {
                tuning: tune.name.clone(),
                delay_s: steps as f64 * 1e-3,
                delay_ms: steps as f64,
                draws: delay_draws,
                controllers: sample_stats(&sw, &outcomes),
            });
        }
    }
    write_json(&out.join("delay.json"), &delays)?;
    timings.push(("delay sweep", t0.elapsed().as_secs_f64()));

    // 9. The network rate of prnn-abc under model error, noise and delay.
    stage(9, "sensitivity of prnn-abc to the network rate", started);
    let t0 = Instant::now();
    let mut sensitivity = Vec::new();
    let draws = if quick {
        QUICK_DRAWS
    } else {
        SENSITIVITY_DRAWS
    };
    for (name, params, _) in VARIANTS {
        for rate in SENSITIVITY_RATES {
            let text = variant_text(
                &base,
                &format!("{params}controller = \"prnn-abc\"\nprnn_rate = {rate:?}\n"),
                Some(draws),
                None,
            )?;
            let (_, outcomes) = run_sweep_text(&text, &fmu)?;
            let rms: Vec<f64> = outcomes
                .iter()
                .filter(|(_, o)| !o.fell && o.rms_error_after_5s.is_finite())
                .map(|(_, o)| o.rms_error_after_5s)
                .collect();
            let (lo, hi) = bootstrap_mean_ci(&rms, 2000, 0x5eed);
            sensitivity.push(SensitivityPoint {
                variant: name.into(),
                prnn_rate: rate,
                runs: outcomes.len(),
                balanced_share: outcomes.iter().filter(|(_, o)| balanced(o)).count() as f64
                    / outcomes.len().max(1) as f64,
                mean_rms: mean(&rms),
                mean_rms_ci: [lo, hi],
            });
        }
    }
    write_json(&out.join("sensitivity.json"), &sensitivity)?;
    timings.push(("network-rate sensitivity", t0.elapsed().as_secs_f64()));

    stage(10, "writing REPORT.md", started);
    let data = Data {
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
    let headline_md = headline(&data, &mut cites);
    let md = write_markdown(
        options,
        &data,
        &headline_md,
        &mut cites,
        &trajectory_figures,
        &timings,
        started.elapsed().as_secs_f64(),
    );
    let path = out.join("REPORT.md");
    std::fs::write(&path, md)?;
    std::fs::write(out.join("headline.md"), headline_md)?;
    write_json(&out.join("citations.json"), &cites.0)?;
    Ok(path)
}

/// Each controller's gain (`c1 = c2` in 1/s or `r` in 1/N^2).
type Gains = Vec<(ControllerKind, f64)>;

/// The tunings the samples run at: the defaults, then every controller tuned to `prnn-abc`'s
/// settling time at its defaults, then to the default `lqr`'s. A controller that cannot reach a
/// target is left out of that tuning's samples.
fn sample_tunings(tuning: &Tuning) -> Vec<(SampleTuning, Option<Gains>)> {
    let gains = |matched: &[TuningPoint]| -> Vec<(ControllerKind, f64)> {
        ControllerKind::ALL
            .iter()
            .filter_map(|&k| {
                matched
                    .iter()
                    .find(|p| p.controller == k.name())
                    .map(|p| (k, p.gain))
            })
            .collect()
    };
    vec![
        (
            SampleTuning {
                name: "defaults".into(),
                description: "every controller at its default gains (c1 = c2 = 5 1/s, r = 0.01 1/N^2)".into(),
                target_settling_time: f64::NAN,
            },
            None,
        ),
        (
            SampleTuning {
                name: "prnn-abc-speed".into(),
                description: "every controller tuned to settle regulation-0.2 as fast as prnn-abc at its defaults".into(),
                target_settling_time: tuning.target_settling_time,
            },
            Some(gains(&tuning.matched)),
        ),
        (
            SampleTuning {
                name: "lqr-speed".into(),
                description: "every controller tuned to settle regulation-0.2 as fast as lqr at its defaults".into(),
                target_settling_time: tuning.fast_target_settling_time,
            },
            Some(gains(&tuning.matched_fast)),
        ),
    ]
}

/// A sample's name: the variant's at the defaults (`nominal`), `<variant>-<tuning>` otherwise.
fn sample_name(variant: &str, tuning: &SampleTuning) -> String {
    if tuning.name == "defaults" {
        variant.to_string()
    } else {
        format!("{variant}-{}", tuning.name)
    }
}

/// Runs one sample from its sweep text into `dir` (its `runs.csv`) and gives its statistics.
fn run_sample(
    name: &str,
    variant_name: &str,
    variant: &str,
    tuning: &SampleTuning,
    text: &str,
    dir: &Path,
    fmu: &Path,
) -> Result<SampleReport> {
    let sw = Sweep::parse(text).with_context(|| format!("the sample {name}"))?;
    let t = Instant::now();
    let (_, outcomes) = sweep::run_with_outcomes(
        &sw,
        dir,
        &sweep::Options {
            threads: None,
            shard: None,
            fmu: Some(fmu.to_path_buf()),
            progress: true,
        },
    )?;
    let draws = (0..sw.len()).map(|i| sw.draw(i)).max().map_or(0, |d| d + 1);
    Ok(SampleReport {
        name: name.into(),
        variant_name: variant_name.into(),
        variant: variant.into(),
        tuning: tuning.clone(),
        description: sw.description.clone(),
        draws,
        wall_time_s: t.elapsed().as_secs_f64(),
        controllers: sample_stats(&sw, &outcomes),
    })
}

/// The margins of every loop at one tuning (`margins.json`).
#[derive(Debug, Clone, Serialize)]
pub struct MarginsAt {
    /// The tuning's name ([`SampleTuning::name`]).
    pub tuning: String,
    /// One entry per controller, in the report's order.
    pub controllers: Vec<crate::margins::Margins>,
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

/// The unmodelled-dynamics variants of the robustness sample: name, the sweep parameters they
/// set, what they mean, and their draws (the sample's first).
const UNMODELLED: [(&str, &str, &str, usize); 3] = [
    (
        "actuator-lag",
        "actuator_lag = 0.005\n",
        "a first-order actuator lag of 5 ms between the command and the force on the cart, which no controller models",
        300,
    ),
    (
        "friction",
        "cart_friction = 1.0\n",
        "Coulomb friction of 1 N at the cart (smoothed over 1 mm/s), which no controller models",
        300,
    ),
    (
        "rapier",
        "plant = \"rapier\"\n",
        "the rapier2d rigid-body plant in place of the analytic one",
        100,
    ),
];

/// The gains of the effort front's points: `(c1 = c2 in 1/s, r in 1/N^2)`, slowest first.
const FRONT_GAINS: [(f64, f64); 5] = [
    (2.5, 1.0),
    (3.5, 0.1),
    (5.0, 0.01),
    (9.0, 1e-3),
    (16.0, 1e-4),
];
/// Draws of the effort front (the robustness sample's first).
const FRONT_DRAWS: usize = 200;
/// Draws of each point of the delay sweep.
const DELAY_DRAWS: usize = 200;
/// The longest delay of the sweep, in steps, at which the MPCs run: beyond it their
/// interior-point solver takes seconds per run (`mpc-dob` at 50 ms: 8 s per 10 s run).
const MPC_DELAY_LIMIT: u32 = 20;

fn is_mpc(kind: ControllerKind) -> bool {
    matches!(kind, ControllerKind::Mpc | ControllerKind::MpcDob)
}

/// `kind`'s default gain: r = 0.01 1/N^2 or c1 = c2 = 5 1/s.
fn default_gain(kind: ControllerKind) -> f64 {
    if tuned_by_r(kind) {
        crate::linear::Weights::default().r
    } else {
        prnn_abc::ControllerParams::default().c1
    }
}

/// The delays of the delay sweep in communication steps of 1 ms.
const DELAY_STEPS: [u32; 6] = [1, 2, 5, 10, 20, 50];

/// Draws per robustness sample and sensitivity point in quick mode.
const QUICK_DRAWS: usize = 6;
/// Draws per point of the network-rate sensitivity.
const SENSITIVITY_DRAWS: usize = 200;
/// The network rates of the sensitivity study, in 1/s.
const SENSITIVITY_RATES: [f64; 5] = [100.0, 300.0, 1000.0, 3000.0, 10000.0];
/// The constant disturbance of the disturbed region maps, in rad/s^2.
const ROA_DISTURBANCE: f64 = 2.0;

/// Everything the text is written from.
struct Data<'a> {
    rows: &'a [ResultRow],
    maps: &'a [RoaMap],
    lag_rate: &'a [LagPoint],
    lag_step: &'a [LagPoint],
    samples: &'a [SampleReport],
    tuning: &'a Tuning,
    sensitivity: &'a [SensitivityPoint],
    costs: &'a [Cost],
    front: &'a [ControllerStats],
    delays: &'a [DelayPoint],
    margins: &'a [MarginsAt],
}

impl Data<'_> {
    fn sample(&self, name: &str) -> Option<&SampleReport> {
        self.samples.iter().find(|s| s.name == name)
    }
    fn stats(&self, sample: &str, c: &str) -> Option<&ControllerStats> {
        self.sample(sample)?
            .controllers
            .iter()
            .find(|s| s.controller == c)
    }
    fn map(&self, c: &str, e: f64, d: f64) -> Option<&RoaMap> {
        self.maps
            .iter()
            .find(|m| m.controller == c && m.model_error == e && m.disturbance == d)
    }
    fn result(&self, s: &str, c: &str, p: &str) -> Option<&ResultRow> {
        self.rows
            .iter()
            .find(|r| r.scenario == s && r.controller == c && r.plant == p)
    }
    fn matched(&self, c: &str) -> Option<&TuningPoint> {
        self.tuning.matched.iter().find(|p| p.controller == c)
    }
    fn matched_fast(&self, c: &str) -> Option<&TuningPoint> {
        self.tuning.matched_fast.iter().find(|p| p.controller == c)
    }
}

fn stats_path(sample: &str, c: &str, field: &str) -> String {
    format!("name={sample}/controllers/controller={c}/{field}")
}

fn result_path(s: &str, c: &str, p: &str, field: &str) -> String {
    format!("scenario={s}/controller={c}/plant={p}/{field}")
}

fn roa_path(c: &str, e: f64, d: f64, field: &str) -> String {
    format!("controller={c}/model_error={e:?}/disturbance={d:?}/{field}")
}

/// The headline's table: every controller on the robustness sample at one tuning (its gain
/// named), with the falls, the mean error over every run and over the runs that stayed up, and
/// the paired comparison with `prnn-abc` with its effect size.
pub fn sample_table(sample: &SampleReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| group | controller | gain | fell | balanced [95 % CI] | mean RMS error after 5 s, every run (falls at pi/2) / rad [95 % CI] | the same, runs that stayed up | mean integral u^2 / N^2 s | `prnn-abc` better / other better (sign test p) | median error ratio other / `prnn-abc` [95 % CI] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for c in &sample.controllers {
        let _ = writeln!(
            s,
            "| {} | `{}` | {} = {} | {} | {:.1} % [{:.1}, {:.1}] | {} [{}, {}] | {} [{}, {}] | {} | {} | {} |",
            c.group,
            c.controller,
            c.gain_name,
            f(c.gain),
            c.fell,
            100.0 * c.balanced_share,
            100.0 * c.balanced_ci[0],
            100.0 * c.balanced_ci[1],
            f(c.mean_rms_all),
            f(c.mean_rms_all_ci[0]),
            f(c.mean_rms_all_ci[1]),
            f(c.mean_rms),
            f(c.mean_rms_ci[0]),
            f(c.mean_rms_ci[1]),
            f(c.mean_integral_u2),
            c.versus_prnn_abc
                .map(|p| format!(
                    "{} / {} (p = {})",
                    p.prnn_abc_better,
                    p.other_better,
                    f(p.p_value)
                ))
                .unwrap_or_else(|| "-".into()),
            c.versus_prnn_abc
                .map(|p| format!(
                    "{} [{}, {}]",
                    f(p.median_ratio),
                    f(p.median_ratio_ci[0]),
                    f(p.median_ratio_ci[1])
                ))
                .unwrap_or_else(|| "-".into()),
        );
    }
    s
}

/// One ranking sentence of a sample: the lowest mean error over every run, `prnn-abc`'s, and
/// `prnn-abc` against the best other controller and against `lqr-dob` on the same draws.
fn ranking(d: &Data, cites: &mut Cites, sample: &str) -> String {
    let r = "robustness.json";
    let mut s = String::new();
    let Some(x) = d.sample(sample) else {
        return s;
    };
    let Some(ours) = d.stats(sample, "prnn-abc") else {
        return s;
    };
    let mut ranked: Vec<&ControllerStats> = x
        .controllers
        .iter()
        .filter(|c| c.mean_rms_all.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.mean_rms_all.total_cmp(&b.mean_rms_all));
    let place = ranked
        .iter()
        .position(|c| c.controller == "prnn-abc")
        .map_or(0, |p| p + 1);
    let mean_of = |cites: &mut Cites, c: &str| {
        let m = d.stats(sample, c).map_or(f64::NAN, |st| st.mean_rms_all);
        let lo = d
            .stats(sample, c)
            .map_or(f64::NAN, |st| st.mean_rms_all_ci[0]);
        let hi = d
            .stats(sample, c)
            .map_or(f64::NAN, |st| st.mean_rms_all_ci[1]);
        format!(
            "{} rad [{}, {}]",
            cites.num(m, r, stats_path(sample, c, "mean_rms_all")),
            cites.num(lo, r, stats_path(sample, c, "mean_rms_all_ci/0")),
            cites.num(hi, r, stats_path(sample, c, "mean_rms_all_ci/1"))
        )
    };
    let om = mean_of(cites, "prnn-abc");
    let fell = cites.int(ours.fell, r, stats_path(sample, "prnn-abc", "fell"));
    let _ = write!(
        s,
        "`prnn-abc` has a mean RMS error after 5 s of {om} over every run ({fell} falls), ranked {} of {}",
        ordinal(place),
        ranked.len()
    );
    let mut others: Vec<&str> = Vec::new();
    if let Some(best) = ranked.iter().find(|c| c.controller != "prnn-abc") {
        others.push(&best.controller);
    }
    if !others.contains(&"lqr-dob") && d.stats(sample, "lqr-dob").is_some() {
        others.push("lqr-dob");
    }
    let mut parts = Vec::new();
    for c in others {
        let Some(p) = d.stats(sample, c).and_then(|st| st.versus_prnn_abc) else {
            continue;
        };
        let m = mean_of(cites, c);
        let ratio = cites.num(
            p.median_ratio,
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio"),
        );
        let lo = cites.num(
            p.median_ratio_ci[0],
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio_ci/0"),
        );
        let hi = cites.num(
            p.median_ratio_ci[1],
            r,
            stats_path(sample, c, "versus_prnn_abc/median_ratio_ci/1"),
        );
        let a = cites.int(
            p.prnn_abc_better,
            r,
            stats_path(sample, c, "versus_prnn_abc/prnn_abc_better"),
        );
        let b = cites.int(
            p.other_better,
            r,
            stats_path(sample, c, "versus_prnn_abc/other_better"),
        );
        let pv = cites.num(
            p.p_value,
            r,
            stats_path(sample, c, "versus_prnn_abc/p_value"),
        );
        let fell = cites.int(
            d.stats(sample, c).map_or(0, |st| st.fell),
            r,
            stats_path(sample, c, "fell"),
        );
        parts.push(format!(
            "`{c}` {m} ({fell} falls; its error over `prnn-abc`'s has a median ratio of {ratio} [{lo}, {hi}], `prnn-abc` lower on {a} draws, `{c}` on {b}, p = {pv})"
        ));
    }
    if !parts.is_empty() {
        let _ = write!(s, "; {}", parts.join("; "));
    }
    let _ = write!(s, ".");
    s
}

fn ordinal(k: usize) -> String {
    match k {
        1 => "1st".into(),
        2 => "2nd".into(),
        3 => "3rd".into(),
        k => format!("{k}th"),
    }
}

fn headline(d: &Data, cites: &mut Cites) -> String {
    let mut s = String::new();
    let t = "tuning.json";
    let r = "robustness.json";
    let draws = d.sample("nominal").map_or(0, |x| x.draws);
    let draws = cites.int(draws, r, "name=nominal/draws".into());
    // At equal speed, both ways.
    for (sample, target, what) in [
        (
            "nominal-prnn-abc-speed",
            d.tuning.target_settling_time,
            "target_settling_time",
        ),
        (
            "nominal-lqr-speed",
            d.tuning.fast_target_settling_time,
            "fast_target_settling_time",
        ),
    ] {
        if d.sample(sample).is_none() {
            continue;
        }
        let tt = cites.num(target, t, what.into());
        let (title, whose, list) = if sample == "nominal-prnn-abc-speed" {
            (
                "At equal speed, `prnn-abc`'s",
                "`prnn-abc`'s at its defaults",
                "matched",
            )
        } else {
            (
                "At equal speed, the LQR's",
                "the default `lqr`'s",
                "matched_fast",
            )
        };
        let gain = |cites: &mut Cites, c: &str| {
            let g = if list == "matched" {
                d.matched(c)
            } else {
                d.matched_fast(c)
            };
            g.map(|p| cites.num(p.gain, t, format!("{list}/controller={c}/gain")))
                .unwrap_or_else(|| "-".into())
        };
        let bs = gain(cites, "exact-qp");
        let lq = gain(cites, "lqr");
        let _ = writeln!(
            s,
            "**{title}.** Every controller tuned so that it settles `regulation-0.2` in {tt} s ({whose}, within 2 %: c1 = c2 = {bs} 1/s for `exact-qp`, r = {lq} 1/N^2 for `lqr`; each controller's gain is in the table of the report), over the robustness sample ({draws} draws, the same for every controller): {}\n",
            ranking(d, cites, sample)
        );
    }
    // At the defaults, named as such.
    if d.sample("nominal").is_some() {
        let st = d.result("regulation-0.2", "lqr", "analytic");
        let lqr_settling = cites.num(
            st.map_or(f64::NAN, |x| x.settling_time),
            "results.json",
            result_path("regulation-0.2", "lqr", "analytic", "settling_time"),
        );
        let ours = cites.num(
            d.tuning.target_settling_time,
            t,
            "target_settling_time".into(),
        );
        let r_default = cites.num(
            d.stats("nominal", "lqr").map_or(f64::NAN, |x| x.gain),
            r,
            stats_path("nominal", "lqr", "gain"),
        );
        let _ = writeln!(
            s,
            "**At the default gains** (c1 = c2 = 5 1/s, r = {r_default} 1/N^2: the LQR settles `regulation-0.2` in {lqr_settling} s, `prnn-abc` in {ours} s, so this compares tunings as much as methods): {}\n",
            ranking(d, cites, "nominal")
        );
    }
    // The disturbance estimate against the parameter adaptation, within the family (the same
    // gains).
    if let (Some(dob), Some(ours), Some(fixed)) = (
        d.stats("nominal", "prnn-abc-dob"),
        d.stats("nominal", "prnn-abc"),
        d.stats("nominal", "prnn-abc-no-rls"),
    ) {
        let fm = cites.num(
            fixed.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc-no-rls", "mean_rms_all"),
        );
        let dm = cites.num(
            dob.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc-dob", "mean_rms_all"),
        );
        let om = cites.num(
            ours.mean_rms_all,
            r,
            stats_path("nominal", "prnn-abc", "mean_rms_all"),
        );
        let _ = write!(
            s,
            "**What each estimate adds.** Within the PRNN-ABC family (the same gains, c1 = c2 = 5 1/s) the mean error over every run goes from {fm} rad with the fixed model to {dm} rad with the disturbance estimate alone (`prnn-abc-dob`) and {om} rad with the parameters adapted as well (`prnn-abc`)."
        );
        if let Some(p) = dob.versus_prnn_abc {
            let a = cites.int(
                p.prnn_abc_better,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/prnn_abc_better"),
            );
            let b = cites.int(
                p.other_better,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/other_better"),
            );
            let ratio = cites.num(
                p.median_ratio,
                r,
                stats_path("nominal", "prnn-abc-dob", "versus_prnn_abc/median_ratio"),
            );
            let _ = write!(
                s,
                " The parameter RLS lowers the error against the disturbance estimate alone on {a} draws and raises it on {b} (median ratio {ratio})."
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
    }
    // The law against the estimates: the LQR redesigned on prnn-abc's estimates, at equal speed.
    for sample in ["nominal-prnn-abc-speed", "nominal-lqr-speed"] {
        let (Some(ad), Some(dob)) = (d.stats(sample, "lqr-adaptive"), d.stats(sample, "lqr-dob"))
        else {
            continue;
        };
        let Some(p) = ad.versus_prnn_abc else {
            continue;
        };
        let speed = if sample == "nominal-prnn-abc-speed" {
            "`prnn-abc`'s speed"
        } else {
            "the LQR's speed"
        };
        let am = cites.num(
            ad.mean_rms_all,
            r,
            stats_path(sample, "lqr-adaptive", "mean_rms_all"),
        );
        let dm = cites.num(
            dob.mean_rms_all,
            r,
            stats_path(sample, "lqr-dob", "mean_rms_all"),
        );
        let om = cites.num(
            d.stats(sample, "prnn-abc")
                .map_or(f64::NAN, |x| x.mean_rms_all),
            r,
            stats_path(sample, "prnn-abc", "mean_rms_all"),
        );
        let ratio = cites.num(
            p.median_ratio,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio"),
        );
        let lo = cites.num(
            p.median_ratio_ci[0],
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio_ci/0"),
        );
        let hi = cites.num(
            p.median_ratio_ci[1],
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/median_ratio_ci/1"),
        );
        let a = cites.int(
            p.prnn_abc_better,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/prnn_abc_better"),
        );
        let b = cites.int(
            p.other_better,
            r,
            stats_path(sample, "lqr-adaptive", "versus_prnn_abc/other_better"),
        );
        let _ = writeln!(
            s,
            "**The law on the same estimates, at {speed}.** `lqr-adaptive`, the LQR redesigned from `prnn-abc`'s estimated parameters with `prnn-abc`'s disturbance estimate (the same estimator, run by the master), has a mean error over every run of {am} rad, against {om} rad for `prnn-abc` and {dm} rad for `lqr-dob` (the LQR with the disturbance observer alone): the median ratio of its error to `prnn-abc`'s is {ratio} [{lo}, {hi}], `prnn-abc` lower on {a} draws and `lqr-adaptive` on {b}. Against `lqr-dob` this measures the estimator (the parameters and its disturbance estimate, which is not the observer's); against `prnn-abc`, the law.\n"
        );
    }
    // Matched tuning: effort.
    if let Some(ours) = d.matched("prnn-abc") {
        let target = cites.num(
            d.tuning.target_settling_time,
            t,
            "target_settling_time".into(),
        );
        let _ = write!(
            s,
            "**Effort at equal speed.** On `regulation-0.2` at {target} s:"
        );
        let mut parts = Vec::new();
        for kind in TUNED {
            let c = kind.name();
            if let Some(m) = d.matched(c) {
                let u2 = cites.num(
                    m.integral_u2,
                    t,
                    format!("matched/controller={c}/integral_u2"),
                );
                parts.push(format!("`{c}` {u2}"));
            } else {
                parts.push(format!("`{c}` cannot reach it in the searched range"));
            }
        }
        let _ = write!(s, " integral of u^2 (N^2 s) {}.", parts.join(", "));
        let cheapest = d
            .tuning
            .matched
            .iter()
            .min_by(|a, b| a.integral_u2.total_cmp(&b.integral_u2));
        if let Some(c) = cheapest {
            let _ = write!(
                s,
                " The least effort at this speed is `{}`'s{}. Over the robustness sample the fair picture is a front, tracking against effort over each controller's gain (the report's effort front).",
                c.controller,
                if c.controller == ours.controller {
                    ""
                } else {
                    ", not `prnn-abc`'s"
                }
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
    }
    // Sensors: noise and delay, at prnn-abc's speed.
    let mut sensors = Vec::new();
    for sample in ["noise-prnn-abc-speed", "delay-prnn-abc-speed"] {
        let Some(x) = d.sample(sample) else { continue };
        let mut parts = Vec::new();
        for c in ["prnn-abc", "prnn-abc-dob", "lqr-dob", "mpc-dob"] {
            if let Some(st) = d.stats(sample, c) {
                let fell = cites.int(st.fell, r, stats_path(sample, c, "fell"));
                let ok = cites.pct(
                    st.balanced_share,
                    1,
                    r,
                    stats_path(sample, c, "balanced_share"),
                );
                parts.push(format!("`{c}` falls in {fell} and balances {ok} %"));
            }
        }
        let draws = cites.int(x.draws, r, format!("name={sample}/draws"));
        let what = if sample.starts_with("noise") {
            "sensor noise"
        } else {
            "one period of delay"
        };
        sensors.push(format!("with {what} ({draws} draws) {}", parts.join(", ")));
    }
    if !sensors.is_empty() {
        let _ = write!(
            s,
            "**Noise and delay**, at `prnn-abc`'s speed. {}.",
            capitalised(&sensors.join("; "))
        );
        // The longest delay at which each of two controllers still balances every draw.
        let mut longest = Vec::new();
        for c in ["prnn-abc", "lqr-dob"] {
            let best = d
                .delays
                .iter()
                .filter(|p| p.tuning == "prnn-abc-speed")
                .filter(|p| {
                    p.controllers
                        .iter()
                        .any(|st| st.controller == c && st.balanced_share >= 0.95)
                })
                .map(|p| p.delay_s)
                .fold(f64::NAN, f64::max);
            if best.is_finite() {
                let ms = 1e3 * best;
                let text = cites.num(
                    ms,
                    "delay.json",
                    format!("tuning=prnn-abc-speed/delay_ms={ms:?}/delay_ms"),
                );
                longest.push(format!("`{c}` up to {text} ms"));
            }
        }
        if !longest.is_empty() {
            let _ = write!(
                s,
                " Over 1 to 50 ms of measurement delay the longest delay at which a controller still balances at least 95 % of the draws is: {}.",
                longest.join(", ")
            );
        }
        let _ = writeln!(s, "\n");
    }
    // Margins at prnn-abc's speed.
    if let Some(m) = d.margins.iter().find(|m| m.tuning == "prnn-abc-speed") {
        let mut parts = Vec::new();
        for c in [
            "prnn-abc",
            "prnn-abc-dob",
            "exact-qp",
            "lqr",
            "lqr-dob",
            "lqr-adaptive",
        ] {
            if let Some(x) = m.controllers.iter().find(|x| x.controller == c) {
                let dm = cites.num(
                    x.delay_margin,
                    "margins.json",
                    format!("tuning=prnn-abc-speed/controllers/controller={c}/delay_margin"),
                );
                let pm = cites.num(
                    x.phase_margin,
                    "margins.json",
                    format!("tuning=prnn-abc-speed/controllers/controller={c}/phase_margin"),
                );
                parts.push(format!("`{c}` {dm} s ({pm} degrees of phase)"));
            }
        }
        let _ = writeln!(
            s,
            "**Margins**, at `prnn-abc`'s speed, of the loop linearised at the upright with the hold and the estimator in it: the extra input delay each loop tolerates is {}. One period of delay is 1 ms.\n",
            parts.join(", ")
        );
    }
    // Unmodelled dynamics, at prnn-abc's speed.
    let mut unmodelled = Vec::new();
    for (variant, _, _, _) in UNMODELLED {
        let sample = format!("{variant}-prnn-abc-speed");
        let Some(x) = d.sample(&sample) else { continue };
        let mut parts = Vec::new();
        for c in ["prnn-abc", "prnn-abc-dob", "lqr-dob", "lqr-adaptive"] {
            if let Some(st) = d.stats(&sample, c) {
                let m = cites.num(st.mean_rms_all, r, stats_path(&sample, c, "mean_rms_all"));
                let fell = cites.int(st.fell, r, stats_path(&sample, c, "fell"));
                parts.push(format!("`{c}` {m} rad ({fell} falls)"));
            }
        }
        let draws = cites.int(x.draws, r, format!("name={sample}/draws"));
        let what = match variant {
            "actuator-lag" => "a 5 ms actuator lag",
            "friction" => "1 N of Coulomb friction at the cart",
            _ => "the rapier plant",
        };
        unmodelled.push(format!("with {what} ({draws} draws) {}", parts.join(", ")));
    }
    if !unmodelled.is_empty() {
        let _ = writeln!(
            s,
            "**Unmodelled dynamics**, at `prnn-abc`'s speed, mean error over every run: {}.\n",
            unmodelled.join("; ")
        );
    }
    // Bound handling, applied force against applied force.
    let worst = d
        .rows
        .iter()
        .filter(|r| r.controller.starts_with("prnn-abc"))
        .max_by(|a, b| a.time_outside_bound.total_cmp(&b.time_outside_bound));
    if let Some(w) = worst {
        let text = cites.num(
            w.time_outside_bound,
            "results.json",
            result_path(&w.scenario, &w.controller, &w.plant, "time_outside_bound"),
        );
        let _ = writeln!(
            s,
            "**The bound.** The network's raw output `u_prnn` lies outside the bound for up to {text} s of a shipped scenario's run (`{}` on `{}`, {} plant); the FMU projects it (ERRATA B.2), as every baseline but the MPC clips its command, and the MPC plans within the bound.\n",
            w.controller,
            w.scenario,
            w.plant,
        );
    }
    let _ = writeln!(
        s,
        "The robustness sample at `prnn-abc`'s speed:\n\n{}",
        d.sample("nominal-prnn-abc-speed")
            .or(d.sample("nominal"))
            .map(sample_table)
            .unwrap_or_default()
    );
    s
}

#[allow(clippy::too_many_arguments)]
fn write_markdown(
    options: &Options,
    d: &Data,
    headline_md: &str,
    cites: &mut Cites,
    trajectories: &[(&str, String)],
    timings: &[(&str, f64)],
    total: f64,
) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# PRNN-ABC against saturated backstepping, the exact QP, LQR and MPC, with and without a disturbance estimate\n"
    );
    let _ = writeln!(
        w,
        "Written by `prnn-cosim report{}` (or `cargo xtask report`) in {total:.0} s on {} threads. Every number below comes from that run: the shipped scenarios (`{}`), the sweep file `{}` and its variants, and the grids written in this section's text. The PRNN-ABC rows run the packaged FMU `{}` through the master's FMI importer; the baselines run in the master.{}\n",
        if options.quick { " --quick" } else { "" },
        threads(),
        options.scenarios.display(),
        options.robustness.display(),
        options
            .fmu
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        if options.quick {
            " **Quick mode: a few draws per sample and small grids; the figures show that the report works, not what the controllers do.**"
        } else {
            ""
        }
    );
    let _ = writeln!(w, "## Controllers\n");
    let _ = writeln!(
        w,
        "Grouped by what they know. The disturbance estimate of the `-dob` controllers is one component of the controller crate (`prnn_abc::observer::DisturbanceObserver`): the estimate of `rls_mode = 3` with the parameters held at the model (the same random walk, q = 1 1/s, p0 = 100, the same finite-difference acceleration). `prnn-abc-dob` is the FMU with `rls_mode = 4`, which runs that estimate alone. The cost is the wall time of a period of `regulation-0.2` on one thread in this run, with the analytic plant's step (RK4, 4 substeps) and the master included (median of 3).\n"
    );
    let _ = writeln!(
        w,
        "| group | name | law | cost per period / ns |\n|---|---|---|---|"
    );
    for kind in ControllerKind::ALL {
        let law = match kind {
            ControllerKind::PrnnAbcNoRls => "the FMU without adaptation (`rls_mode = 0`)",
            ControllerKind::ExactQp => "`clip(-P/Q)`: the QP's exact minimiser, the network's limit for an infinite rate (ERRATA B.3)",
            ControllerKind::SaturatedBackstepping => "`clip(-E/B)`: the QP's minimiser for R = 0 (ERRATA 11, B.3)",
            ControllerKind::Lqr => "`clip(u_ff - K z)`, z = (x1 - x1d, x2 - x1d'), K from the discrete Riccati equation of the exact ZOH discretisation at the communication step; Q = diag(100, 1), r = 0.01 (Bryson: 0.1 rad, 1 rad/s, 10 N), u_ff the linearised feedforward",
            ControllerKind::Mpc => "linear MPC predicted at the communication step over 0.5 s, in the closed-loop form `v = -K z + c` with the LQR's K and the DARE solution as terminal weight, c blocked 1, 2, 4, ... steps, the bound a hard constraint; unconstrained its move is the LQR's. Clarabel when the bound binds",
            ControllerKind::PrnnAbcDob => "the FMU with the disturbance estimate alone (`rls_mode = 4`): A + d-hat in the law",
            ControllerKind::ExactQpDob => "`exact-qp` with A + d-hat",
            ControllerKind::LqrDob => "`lqr` with the disturbance feedforward -d-hat / b",
            ControllerKind::MpcDob => "offset-free `mpc`: the prediction carries d-hat (the feedforward -d-hat / b)",
            ControllerKind::PrnnAbc => "the FMU at its default, the informed estimator (`rls_mode = 5`): theta2, theta3 from a Kalman filter with a prior at the model, a drifting disturbance and a jump test; d-hat as in `prnn-abc-dob` at those parameters (beyond the paper)",
            ControllerKind::PrnnAbcDisturbanceRls => "the FMU with the disturbance RLS (`rls_mode = 3`): d-hat and theta2, theta3 in one RLS (beyond the paper)",
            ControllerKind::PrnnAbcRobust => "the FMU, robust RLS (`rls_mode = 2`: theta1 fixed, box projection, bounded covariance), no d-hat",
            ControllerKind::PrnnAbcPaperRls => "the FMU, the paper's RLS (`rls_mode = 1`, eq. 36-40 as corrected by ERRATA 14-16), no d-hat",
            ControllerKind::LqrAdaptive => "certainty-equivalence `lqr-dob`: K and the feedforward redesigned (DARE) on the informed estimator's theta-hat whenever it moves by more than 0.1 %, with its d-hat (the estimates of `prnn-abc`, computed in the master)",
        };
        let cost = d
            .costs
            .iter()
            .find(|c| c.controller == kind.name())
            .map(|c| format!("{:.0}", c.ns_per_period))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            w,
            "| {} | `{}` | {law} | {cost} |",
            kind.knowledge().title(),
            kind.name()
        );
    }
    let _ = writeln!(
        w,
        "\nAll controllers use the model the scenario gives the controller (`[controller]` keys) and the same gains c1 = c2 = 5 1/s, T = 1, R = 0.01 unless the scenario says otherwise, and regulate the pole only; the cart is free, as in the paper (ERRATA B.9). With r = 0.01 the LQR has about twice the bandwidth of backstepping with c1 = c2 = 5, so the default tunings are not comparable in effort: see the tuning section. `time_outside_bound` is the time the raw command (before any clipping) lay outside the bound by more than 1 uN; the applied force is always inside. `fell` means |x1| reached pi/2; a fallen run stops there. Settling is the 2 % band of the initial error; `balanced` means |x1 - x1d| <= 0.02 rad from `balance_time` on, within 5 s.\n"
    );

    let _ = writeln!(w, "## Headline\n");
    let _ = writeln!(w, "{headline_md}");

    // Tuning.
    let _ = writeln!(w, "## Settling time against effort\n");
    let _ = writeln!(
        w,
        "`regulation-0.2` (0.2 rad, 10 N, analytic plant) for each controller over its gain: c1 = c2 from 1.5 to 30 1/s for the backstepping family, the LQR's and MPC's force weight r from 1e-4 to 10 1/N^2 (the angle and rate weights fixed). Each controller is then tuned to the settling time of `prnn-abc` at its defaults within 2 % by bisection. Data in `tuning.json`.\n\n![settling time against effort](tuning-pareto.png)\n"
    );
    let _ = writeln!(
        w,
        "Every controller is tuned twice: to `prnn-abc`'s settling time at its defaults ({} s) and to the default `lqr`'s ({} s). The robustness samples run at the defaults and at both.\n",
        f(d.tuning.target_settling_time),
        f(d.tuning.fast_target_settling_time)
    );
    let _ = writeln!(
        w,
        "| controller | gain | at `prnn-abc`'s speed: gain, settling / s, integral u^2 / N^2 s | at the LQR's speed: gain, settling / s, integral u^2 / N^2 s |\n|---|---|---|---|"
    );
    let cell = |m: Option<&TuningPoint>| match m {
        Some(m) => format!(
            "{}, {}, {}",
            f(m.gain),
            f(m.settling_time),
            f(m.integral_u2)
        ),
        None => "not reached in the searched range".into(),
    };
    for kind in ControllerKind::ALL {
        let c = kind.name();
        let _ = writeln!(
            w,
            "| `{c}` | {} | {} | {} |",
            crate::samples::gain_name(kind),
            cell(d.matched(c)),
            cell(d.matched_fast(c))
        );
    }
    let _ = writeln!(w);

    // Scenarios, without repeating a table.
    let _ = writeln!(
        w,
        "## Every shipped scenario, every controller, both plants\n"
    );
    let _ = writeln!(w, "Full rows in `results.json`.\n");
    let mut names: Vec<&str> = d.rows.iter().map(|r| r.scenario.as_str()).collect();
    names.dedup();
    let mut shown: Vec<(&str, Vec<String>)> = Vec::new();
    for name in names {
        let lines: Vec<String> = d
            .rows
            .iter()
            .filter(|r| r.scenario == name)
            .map(|r| {
                format!(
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
                )
            })
            .collect();
        let _ = writeln!(w, "### {name}\n");
        if let Some((same, _)) = shown.iter().find(|(_, l)| *l == lines) {
            let _ = writeln!(
                w,
                "Every row equals `{same}`'s: the two scenarios differ only in settings that leave these runs as they are (`rls_mode`, which every controller here sets itself; `force_source = input`, whose measured force is the command in this loop).\n"
            );
            continue;
        }
        let _ = writeln!(
            w,
            "| controller | plant | fell | settling / s | overshoot / % | max abs u / N | raw outside bound / s | RMS error after 5 s / rad | integral u^2 / N^2 s |\n|---|---|---|---|---|---|---|---|---|"
        );
        for l in &lines {
            let _ = writeln!(w, "{l}");
        }
        if let Some((_, file)) = trajectories.iter().find(|(n, _)| *n == name) {
            let _ = writeln!(w, "\n![every controller on {name}, analytic plant]({file})");
        }
        let _ = writeln!(w);
        shown.push((name, lines));
    }

    // Regions of attraction.
    let n = d.maps.first().map(|m| m.x1.len()).unwrap_or(0);
    let set = RecoverableSet::new(&prnn_abc::ModelParams::default(), 10.0, 0.0);
    let _ = writeln!(w, "## Regions of attraction at a 10 N bound\n");
    let _ = writeln!(
        w,
        "Grid of {n} x {n} initial states, x1(0) from -1.2 to 1.2 rad and x2(0) from -4 to 4 rad/s, analytic plant, 6 s runs; a point counts if the pole is balanced within 5 s. No controller can bring the pole back from outside the recoverable set: the strip between the stable manifolds of the saturated equilibria at x1 = {:.3} and {:.3} rad (|x2| < {:.2} rad/s at x1 = 0; see `prnn_cosim::roa`), drawn on every map. Each controller's region is given as its share of that set's cells, for the exact model, a model error of -50 % and +50 % (m_c, m, l of the controller scaled together) and a constant disturbance of {ROA_DISTURBANCE} rad/s^2 (which moves the set). Data in `roa.json`.\n",
        set.equilibria.0,
        set.equilibria.1,
        set.upper_at(0.0)
    );
    let _ = writeln!(
        w,
        "| controller | exact model | model error -50 % | model error +50 % | d = {ROA_DISTURBANCE} rad/s^2 | balanced outside the set (all four) |\n|---|---|---|---|---|---|"
    );
    for kind in ControllerKind::ALL {
        let c = kind.name();
        let cell = |e: f64, dd: f64| {
            d.map(c, e, dd)
                .map(|m| format!("[{:.1} %]({})", 100.0 * m.share_of_recoverable, roa_file(m)))
                .unwrap_or_else(|| "-".into())
        };
        let outside: usize = d
            .maps
            .iter()
            .filter(|m| m.controller == c)
            .map(|m| m.balanced_outside)
            .sum();
        let _ = writeln!(
            w,
            "| `{c}` | {} | {} | {} | {} | {outside} |",
            cell(0.0, 0.0),
            cell(-0.5, 0.0),
            cell(0.5, 0.0),
            cell(0.0, ROA_DISTURBANCE)
        );
    }
    let _ = writeln!(w);
    for c in ["prnn-abc", "lqr", "mpc-dob"] {
        if let Some(m) = d.map(c, 0.0, ROA_DISTURBANCE) {
            let _ = writeln!(
                w,
                "![region of attraction of {c} under a constant disturbance]({})",
                roa_file(m)
            );
        }
    }
    let _ = writeln!(w);

    // Lag.
    let _ = writeln!(w, "## The cost of the network's lag\n");
    let _ = writeln!(
        w,
        "PRNN-ABC without adaptation against `exact-qp` (the same law with the network replaced by its equilibrium), regulation from 0.5 rad at 10 N (the bound is active for the first tenths of a second), analytic plant, 6 s. Over the network rate at h = 1 ms, then over the step size at a rate of 1000 1/s. Data in `lag.json`, figure `network-lag.png` (log axes).\n"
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
    lag_table(w, d.lag_rate, true);
    lag_table(w, d.lag_step, false);

    // Robustness.
    let _ = writeln!(w, "## Robustness over Monte-Carlo samples\n");
    let _ = writeln!(
        w,
        "`{}` ({}), two sensor variants of it and three of unmodelled dynamics (on fewer draws: their first). Every controller runs every draw, so the controllers are compared in pairs on the same draws: `prnn-abc` better / other better counts the draws on which each has the lower RMS error after 5 s (draws on which both fall are ties), with the two-sided p-value of the exact sign test, and the median over the draws of the ratio of the two errors (other / `prnn-abc`) with its bootstrap interval, the effect size. Falls are counted, not dropped: a fallen run's error is taken as pi/2 rad (the fall angle) in the mean over every run and in the paired comparisons; the mean over the runs that stayed up is given beside it. Each sample runs at a stated tuning: the defaults, or every controller tuned to one settling time on `regulation-0.2` (the gains are in the tables). Shares carry 95 % Wilson intervals, means and medians 95 % percentile-bootstrap intervals (2,000 resamples). Rows in `robustness/<sample>/runs.csv`, statistics in `robustness.json`.\n",
        options.robustness.display(),
        d.samples.first().map(|s| s.description.as_str()).unwrap_or("")
    );
    for sample in d.samples {
        let _ = writeln!(
            w,
            "### {}: {}; {}\n\n{} draws, {:.0} s.\n",
            sample.name,
            sample.variant,
            sample.tuning.description,
            sample.draws,
            sample.wall_time_s
        );
        let _ = writeln!(w, "{}", sample_table(sample));
    }

    // The effort front.
    let _ = writeln!(w, "## Tracking against effort over the gain\n");
    let _ = writeln!(
        w,
        "Every controller at {} gains (c1 = c2 from 2.5 to 16 1/s with r from 1 to 1e-4 1/N^2, slowest first) on the first draws of the robustness sample: the mean RMS error after 5 s over every run (falls at pi/2) against the mean integral of u^2 of the runs that stayed up. Data in `front.json`.\n\n![tracking against effort](effort-front.png)\n",
        FRONT_GAINS.len()
    );
    let _ = writeln!(
        w,
        "| controller | gain | fell | mean RMS error after 5 s, every run / rad [95 % CI] | mean integral u^2 / N^2 s |\n|---|---|---|---|---|"
    );
    for c in d.front {
        let _ = writeln!(
            w,
            "| `{}` | {} = {} | {} | {} [{}, {}] | {} |",
            c.controller,
            c.gain_name,
            f(c.gain),
            c.fell,
            f(c.mean_rms_all),
            f(c.mean_rms_all_ci[0]),
            f(c.mean_rms_all_ci[1]),
            f(c.mean_integral_u2)
        );
    }
    let _ = writeln!(w);

    // The delay sweep.
    let _ = writeln!(w, "## Measurement delay from 1 to 50 ms\n");
    let _ = writeln!(
        w,
        "The share of the first draws of the robustness sample balanced within 5 s (and the falls) with the measurement delayed by whole communication steps, at the defaults and at `prnn-abc`'s speed. The MPCs run up to {MPC_DELAY_LIMIT} ms only: beyond, their interior-point solver takes seconds per run. Data in `delay.json`.\n"
    );
    for tune in ["defaults", "prnn-abc-speed"] {
        let points: Vec<&DelayPoint> = d.delays.iter().filter(|p| p.tuning == tune).collect();
        if points.is_empty() {
            continue;
        }
        let _ = writeln!(w, "### {tune} ({} draws per delay)\n", points[0].draws);
        let _ = write!(w, "| controller |");
        for p in &points {
            let _ = write!(w, " {} ms |", p.delay_ms);
        }
        let _ = writeln!(w, "\n|---|{}", "---|".repeat(points.len()));
        for kind in ControllerKind::ALL {
            let c = kind.name();
            if !points[0].controllers.iter().any(|st| st.controller == c) {
                continue;
            }
            let _ = write!(w, "| `{c}` |");
            for p in &points {
                match p.controllers.iter().find(|st| st.controller == c) {
                    Some(st) => {
                        let _ = write!(
                            w,
                            " {:.1} % ({} fell) |",
                            100.0 * st.balanced_share,
                            st.fell
                        );
                    }
                    None => {
                        let _ = write!(w, " - |");
                    }
                }
            }
            let _ = writeln!(w);
        }
        let _ = writeln!(w);
    }

    // Margins.
    let _ = writeln!(w, "## Stability margins of the loops\n");
    let _ = writeln!(
        w,
        "Each loop linearised at the upright and broken at the plant's input, measured on the sampled-data loop itself (the zero-order hold at 1 ms, the analytic plant with RK4, the controller with its estimator; `prnn_cosim::margins`): the gain limits `k_low < k < k_high` of a factor on the applied force (the plant is open-loop unstable, so there is a lower one), the extra input delay the loop tolerates, and the phase margin at the gain crossover from the loop's frequency response (a small sine injected at the input). `PM/omega_c` is the delay the phase margin predicts. The runs start from 1e-6 rad after 3 s at rest: the estimators of the parameter-adapting controllers barely adapt at that amplitude, so their rows hold for small signals only (their RLS is not linear). Data in `margins.json`.\n"
    );
    for m in d.margins {
        let _ = writeln!(w, "### {}\n", m.tuning);
        let _ = writeln!(w, "{}", crate::margins::table(&m.controllers));
    }

    // Sensitivity.
    let _ = writeln!(
        w,
        "## The network rate of `prnn-abc` under model error, noise and delay\n"
    );
    let _ = writeln!(
        w,
        "`prnn-abc` over the network rate lambda on the first draws of each robustness sample. Data in `sensitivity.json`. Where the bound is inactive the network's equilibrium is phi = 0 and its output the exact `-P/Q` whatever lambda, so the rate only matters while the bound binds.\n"
    );
    let _ = writeln!(
        w,
        "| sample | lambda / (1/s) | runs | balanced | mean RMS error after 5 s / rad [95 % CI] |\n|---|---|---|---|---|"
    );
    for p in d.sensitivity {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {:.1} % | {} [{}, {}] |",
            p.variant,
            f(p.prnn_rate),
            p.runs,
            100.0 * p.balanced_share,
            f(p.mean_rms),
            f(p.mean_rms_ci[0]),
            f(p.mean_rms_ci[1])
        );
    }
    let _ = writeln!(w);

    claims(w, d, cites);

    let _ = writeln!(w, "## Reproducing\n");
    let _ = writeln!(
        w,
        "`cargo xtask fmu` then `prnn-cosim report` (or `cargo xtask report`); `--quick` for the test command's version. Sections and their wall time in this run:\n"
    );
    for (name, t) in timings {
        let _ = writeln!(w, "- {name}: {t:.1} s");
    }
    s
}

/// The paper's claims against the numbers.
fn claims(w: &mut String, d: &Data, cites: &mut Cites) {
    let _ = writeln!(w, "## The paper's claims against the numbers\n");
    let res = "results.json";
    let roa = "roa.json";
    let rob = "robustness.json";
    let share = |cites: &mut Cites, c: &str, e: f64, dd: f64| {
        let v = d.map(c, e, dd).map_or(f64::NAN, |m| m.share_of_recoverable);
        cites.pct(v, 1, roa, roa_path(c, e, dd, "share_of_recoverable"))
    };

    // Asymptotic stability.
    let reg_ok = d
        .rows
        .iter()
        .filter(|r| r.controller == "prnn-abc" && r.scenario.starts_with("regulation-"))
        .filter(|r| !r.fell && r.balance_time <= 5.0)
        .count();
    let reg_all = d
        .rows
        .iter()
        .filter(|r| r.controller == "prnn-abc" && r.scenario.starts_with("regulation-"))
        .count();
    let ours = share(cites, "prnn-abc", 0.0, 0.0);
    let lqr = share(cites, "lqr", 0.0, 0.0);
    let mpc = share(cites, "mpc", 0.0, 0.0);
    let step = d.result("step-disturbance", "prnn-abc-no-rls", "analytic");
    let step_text = step.map(|r| {
        cites.num(
            r.rms_error_after_5s,
            res,
            result_path(
                "step-disturbance",
                "prnn-abc-no-rls",
                "analytic",
                "rms_error_after_5s",
            ),
        )
    });
    let _ = writeln!(
        w,
        "**Asymptotic stability (Theorem 2).** PRNN-ABC balances {reg_ok} of the {reg_all} regulation runs (both plants). The stability is local: at 10 N it balances {ours} % of the recoverable set's cells, `lqr` {lqr} %, `mpc` {mpc} %; global stability under a bound is impossible (ERRATA 8), and every controller's region is bounded by the same physics. With the step disturbance and no estimate the error does not go to zero (RMS {} rad after 5 s), because d drops out of eq. 12-18 (ERRATA 2: only ultimate boundedness holds for d != 0); every controller with the disturbance estimate removes most of it (the scenario tables).\n",
        step_text.unwrap_or_else(|| "-".into())
    );

    // Optimal control effort.
    let _ = writeln!(
        w,
        "**Optimal control effort.** The QP is instantaneous: it minimises a weighted sum of the force and the backstepping residual at each instant, not a cost over the trajectory, and its solution is the saturated backstepping force scaled by T B^2/(T B^2 + R) (ERRATA B.3). Effort only compares at equal speed: see the headline's matched-settling comparison and the Pareto figure.\n"
    );

    // Constraint satisfaction: in the headline.
    let _ = writeln!(
        w,
        "**Constraint satisfaction.** See the headline: the applied force is always within the bound, the network's raw output is not; the MPC holds the bound as a constraint of its QP.\n"
    );

    // Fast convergence.
    let exact = d
        .lag_rate
        .iter()
        .find(|p| p.controller == "exact-qp")
        .map(|p| p.outcome);
    let mut by_rate: Vec<&LagPoint> = d
        .lag_rate
        .iter()
        .filter(|p| p.controller == "prnn-abc-no-rls")
        .collect();
    by_rate.sort_by(|a, b| a.prnn_rate.total_cmp(&b.prnn_rate));
    if let Some(exact) = exact {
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
        let within_text = within
            .map(|r| {
                cites.num(
                    r,
                    "lag.json",
                    format!("over_prnn_rate/controller=prnn-abc-no-rls/prnn_rate={r:?}/prnn_rate"),
                )
            })
            .unwrap_or_else(|| "none of the rates tried".into());
        let _ = writeln!(
            w,
            "**Fast convergence of the network.** The network's rate is lambda = 1/vartheta (ERRATA 6, 9), and on an active bound it converges at lambda/Q only (ERRATA 8, 22). At h = 1 ms PRNN-ABC matches `exact-qp` to 1 % in settling time and integral of u^2 from a rate of {within_text} 1/s on. The network is a first-order lag on the way to the exact clip (ERRATA B.3), so at best it reproduces `exact-qp`.\n"
        );
    }

    // Adaptation.
    if let (Some(ours), Some(mode3), Some(robust), Some(paper)) = (
        d.stats("nominal", "prnn-abc"),
        d.stats("nominal", "prnn-abc-disturbance-rls"),
        d.stats("nominal", "prnn-abc-robust"),
        d.stats("nominal", "prnn-abc-paper-rls"),
    ) {
        let a = cites.pct(
            ours.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc", "balanced_share"),
        );
        let a3 = cites.pct(
            mode3.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-disturbance-rls", "balanced_share"),
        );
        let b = cites.pct(
            robust.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-robust", "balanced_share"),
        );
        let c = cites.pct(
            paper.balanced_share,
            1,
            rob,
            stats_path("nominal", "prnn-abc-paper-rls", "balanced_share"),
        );
        let _ = writeln!(
            w,
            "**Adaptation.** Over the robustness sample the share balanced within 5 s is {a} % with the informed estimator (the FMU's default; beyond the paper), {a3} % with the disturbance RLS, {b} % with the robust RLS and {c} % with the paper's RLS, which is structurally near-degenerate and drifts to non-physical estimates under a disturbance (ERRATA B.7, 14-16). Whether the estimates themselves come closer to the truth is measured by `prnn-cosim estimator-sweep` (the README's estimator section), not here.\n"
        );
    }
}

fn roa_file(m: &RoaMap) -> String {
    let mut name = format!("region-of-attraction-{}", m.controller);
    if m.model_error != 0.0 {
        let _ = write!(name, "-model-error-{:+.0}", m.model_error * 100.0);
    }
    if m.disturbance != 0.0 {
        let _ = write!(name, "-disturbance-{}", m.disturbance);
    }
    name + ".png"
}

/// A distinct style per controller: colour, dash pattern and marker, so that coinciding curves
/// stay distinguishable (with the difference panel of [`plot_traces`]).
fn style_of(kind: ControllerKind) -> (RGBColor, Option<(u32, u32)>, usize) {
    let i = ControllerKind::ALL
        .iter()
        .position(|&k| k == kind)
        .unwrap_or(0);
    if let ControllerKind::LqrAdaptive = kind {
        return (RGBColor(255, 187, 120), Some((12, 3)), i);
    }
    const COLORS: [RGBColor; 12] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(0, 0, 0),
        RGBColor(23, 190, 207),
        RGBColor(174, 199, 232),
    ];
    let dash = match kind.knowledge() {
        Knowledge::FixedModel => None,
        Knowledge::DisturbanceEstimate => Some((8, 4)),
        Knowledge::ParameterAdaptation => Some((2, 3)),
    };
    (COLORS[i % COLORS.len()], dash, i)
}

/// Draws one controller's curve in its style, with a marker every `every` points, labelled with
/// its line and marker.
fn draw_curve<'a, Y>(
    chart: &mut ChartContext<
        'a,
        BitMapBackend<'a>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, Y>,
    >,
    kind: ControllerKind,
    points: Vec<(f64, f64)>,
    every: usize,
) -> Result<()>
where
    Y: Ranged<ValueType = f64>,
{
    let (color, dash, marker) = style_of(kind);
    let style = color.stroke_width(2);
    let series = match dash {
        None => chart.draw_series(LineSeries::new(points.clone(), style))?,
        Some((on, off)) => {
            chart.draw_series(DashedLineSeries::new(points.clone(), on, off, style))?
        }
    };
    let mark = glyph(marker);
    let shifted: Vec<(i32, i32)> = mark.iter().map(|&(x, y)| (x + 10, y)).collect();
    let thin = color.stroke_width(2);
    series.label(kind.name()).legend(move |(x, y)| {
        EmptyElement::at((x, y))
            + PathElement::new([(0, 0), (20, 0)], style)
            + PathElement::new(shifted.clone(), thin)
    });
    let offset = marker * every.max(1) / ControllerKind::ALL.len();
    chart.draw_series(
        points
            .iter()
            .skip(offset)
            .step_by(every.max(1))
            .map(|&p| EmptyElement::at(p) + PathElement::new(mark.clone(), thin)),
    )?;
    Ok(())
}

fn capitalised(text: &str) -> String {
    let mut c = text.chars();
    c.next()
        .map(|first| first.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// The marker of style `k` as a path in pixels around its point: a circle (octagon), a
/// triangle, a cross, a square, a diamond or a star, in turn.
fn glyph(k: usize) -> Vec<(i32, i32)> {
    match k % 6 {
        0 => vec![
            (4, 0),
            (3, 3),
            (0, 4),
            (-3, 3),
            (-4, 0),
            (-3, -3),
            (0, -4),
            (3, -3),
            (4, 0),
        ],
        1 => vec![(-4, 3), (4, 3), (0, -4), (-4, 3)],
        2 => vec![(-4, -4), (4, 4), (0, 0), (-4, 4), (4, -4)],
        3 => vec![(-3, -3), (3, -3), (3, 3), (-3, 3), (-3, -3)],
        4 => vec![(0, -5), (4, 0), (0, 5), (-4, 0), (0, -5)],
        _ => vec![
            (-4, 0),
            (4, 0),
            (0, 0),
            (0, -4),
            (0, 4),
            (0, 0),
            (-3, -3),
            (3, 3),
        ],
    }
}

fn range_of(points: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in points.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || hi - lo < 1e-12 {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

fn plot_traces(
    path: &Path,
    title: &str,
    traces: &[(ControllerKind, Vec<[f64; 4]>)],
    bounds: (f64, f64),
) -> Result<()> {
    let root = BitMapBackend::new(path, (1200, 1150)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(40);
    header.titled(
        &format!("{title}: every controller, analytic plant (solid: fixed model, dashed: + disturbance estimate, dotted: adapted parameters)"),
        ("sans-serif", 17),
    )?;
    let panels = body.split_evenly((3, 1));
    let t_end = traces
        .iter()
        .filter_map(|(_, t)| t.last().map(|p| p[0]))
        .fold(0.0, f64::max)
        .max(1e-3);
    let every = traces.iter().map(|(_, t)| t.len()).max().unwrap_or(1) / 8;
    for (pi, caption) in [("pole angle x1 / rad", 1usize), ("force u / N", 3)]
        .into_iter()
        .enumerate()
    {
        let (lo, hi) = range_of(
            traces
                .iter()
                .flat_map(|(_, t)| t.iter().map(move |p| p[caption.1]))
                .chain(if pi == 1 {
                    vec![bounds.0, bounds.1]
                } else {
                    vec![]
                }),
        );
        let mut chart = ChartBuilder::on(&panels[pi])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .caption(caption.0, ("sans-serif", 16))
            .build_cartesian_2d(0.0..t_end, lo..hi)?;
        chart.configure_mesh().x_desc("t / s").draw()?;
        for (kind, t) in traces {
            let points = t.iter().map(|p| (p[0], p[caption.1])).collect();
            draw_curve(&mut chart, *kind, points, every)?;
        }
        if pi == 0 {
            chart
                .draw_series(LineSeries::new(
                    traces[0].1.iter().map(|p| (p[0], p[2])),
                    BLACK.mix(0.5).stroke_width(1),
                ))?
                .label("reference x1d")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.5)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        } else {
            for (b, label) in [(bounds.1, "bound u_max"), (bounds.0, "bound u_min")] {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, b), (t_end, b)],
                        6,
                        6,
                        RED.stroke_width(1),
                    ))?
                    .label(label)
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        }
    }
    // The curves that coincide above, apart: |x1 - x1 of prnn-abc| on a log axis (1e-12 rad at
    // the bottom stands for "equal").
    if let Some((_, reference)) = traces.iter().find(|(k, _)| *k == ControllerKind::PrnnAbc) {
        let floor = 1e-12;
        let diff = |t: &[[f64; 4]]| -> Vec<(f64, f64)> {
            t.iter()
                .zip(reference)
                .map(|(p, r)| (p[0], (p[1] - r[1]).abs().max(floor)))
                .collect()
        };
        let top = traces
            .iter()
            .flat_map(|(_, t)| diff(t))
            .map(|p| p.1)
            .fold(1e-9, f64::max)
            * 2.0;
        let mut chart = ChartBuilder::on(&panels[2])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .caption(
                "|x1 - x1 of prnn-abc| / rad, log axis: the curves that coincide above",
                ("sans-serif", 16),
            )
            .build_cartesian_2d(0.0..t_end, (floor..top).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("t / s")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (kind, t) in traces.iter().filter(|(k, _)| *k != ControllerKind::PrnnAbc) {
            draw_curve(&mut chart, *kind, diff(t), every)?;
        }
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn plot_roa(path: &Path, m: &RoaMap, set: &RecoverableSet) -> Result<()> {
    let root = BitMapBackend::new(path, (700, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (dx, dy) = ((m.x1[1] - m.x1[0]) / 2.0, (m.x2[1] - m.x2[0]) / 2.0);
    let title = format!(
        "{}, 10 N, model error {:+.0} %, d = {} rad/s^2: {:.1} % of the recoverable set",
        m.controller,
        m.model_error * 100.0,
        m.disturbance,
        100.0 * m.share_of_recoverable
    );
    let (x0, x1) = (m.x1[0] - dx, m.x1[m.x1.len() - 1] + dx);
    let (y0, y1) = (m.x2[0] - dy, m.x2[m.x2.len() - 1] + dy);
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption(title, ("sans-serif", 14))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x1(0) / rad")
        .y_desc("x2(0) / (rad/s)")
        .draw()?;
    let ok = RGBColor(44, 160, 44);
    let bad = RGBColor(225, 225, 225);
    chart
        .draw_series(m.balanced.iter().enumerate().flat_map(|(r, cells)| {
            cells
                .iter()
                .enumerate()
                .filter(|(_, &b)| b)
                .map(move |(c, _)| {
                    let (x, y) = (m.x1[c], m.x2[r]);
                    Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], ok.filled())
                })
        }))?
        .label("balanced within 5 s")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], ok.filled()));
    chart
        .draw_series(m.balanced.iter().enumerate().flat_map(|(r, cells)| {
            cells
                .iter()
                .enumerate()
                .filter(|(_, &b)| !b)
                .map(move |(c, _)| {
                    let (x, y) = (m.x1[c], m.x2[r]);
                    Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], bad.filled())
                })
        }))?
        .label("not balanced")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], bad.filled()));
    for (i, curve) in [&set.upper, &set.lower].into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = curve
            .iter()
            .copied()
            .filter(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1)
            .collect();
        let s = chart.draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))?;
        if i == 0 {
            s.label("recoverable set's boundary")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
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
            let mut v: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.controller == c && p.outcome.settling_time.is_finite())
                .map(|p| (key(p), p.outcome.settling_time))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
    for (i, (points, caption, key, xdesc)) in [
        (
            by_rate,
            "settling time over the network rate (h = 1 ms)",
            (&|p: &LagPoint| p.prnn_rate) as &dyn Fn(&LagPoint) -> f64,
            "rate / (1/s), log axis",
        ),
        (
            by_step,
            "settling time over the step size (rate 1000 1/s)",
            &|p: &LagPoint| p.step_size * 1e3,
            "step / ms, log axis",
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
        let (x0, x1) = if x0.is_finite() && x0 > 0.0 {
            (x0 / 1.5, x1 * 1.5)
        } else {
            (1.0, 10.0)
        };
        let mut chart = ChartBuilder::on(&panels[i])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .caption(caption, ("sans-serif", 16))
            .build_cartesian_2d((x0..x1).log_scale(), 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc(xdesc)
            .y_desc("2 % settling time / s")
            .x_label_formatter(&|v| fmt_num(*v))
            .draw()?;
        for (kind, pts) in [
            (ControllerKind::PrnnAbcNoRls, &a),
            (ControllerKind::ExactQp, &b),
        ] {
            let (color, _, _) = style_of(kind);
            let style = color.stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))?
                .label(kind.name())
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

fn plot_pareto(path: &Path, tuning: &Tuning) -> Result<()> {
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let ok: Vec<&TuningPoint> = tuning
        .points
        .iter()
        .filter(|p| !p.fell && p.settling_time.is_finite() && p.integral_u2 > 0.0)
        .collect();
    let (x0, x1) = range_of(ok.iter().map(|p| p.settling_time));
    let (ylo, yhi) = ok
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.integral_u2), h.max(p.integral_u2))
        });
    let (ylo, yhi) = if ylo.is_finite() {
        (ylo / 1.3, yhi * 1.3)
    } else {
        (0.1, 10.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption(
            "regulation-0.2: settling time against effort over each controller's gain",
            ("sans-serif", 16),
        )
        .build_cartesian_2d(x0.max(0.0)..x1, (ylo..yhi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("2 % settling time / s")
        .y_desc("integral of u^2 / N^2 s, log axis")
        .y_labels(12)
        .y_label_formatter(&|v| fmt_num(*v))
        .draw()?;
    for kind in TUNED {
        let (color, _, marker) = style_of(kind);
        let mut pts: Vec<(f64, f64)> = ok
            .iter()
            .filter(|p| p.controller == kind.name())
            .map(|p| (p.settling_time, p.integral_u2))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let style = color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(pts.clone(), style))?
            .label(kind.name())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        match marker % 3 {
            0 => chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?,
            1 => chart.draw_series(
                pts.into_iter()
                    .map(|p| TriangleMarker::new(p, 5, color.filled())),
            )?,
            _ => chart.draw_series(
                pts.into_iter()
                    .map(|p| Cross::new(p, 5, color.stroke_width(2))),
            )?,
        };
    }
    if tuning.target_settling_time.is_finite() {
        let t = tuning.target_settling_time;
        chart
            .draw_series(DashedLineSeries::new(
                [(t, ylo), (t, yhi)],
                6,
                6,
                BLACK.stroke_width(1),
            ))?
            .label("matched settling time")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The effort front: each controller's mean RMS error after 5 s over every run (falls at the
/// penalty) against its mean integral of u^2, one point per gain of [`FRONT_GAINS`].
fn plot_front(path: &Path, front: &[ControllerStats]) -> Result<()> {
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let ok: Vec<&ControllerStats> = front
        .iter()
        .filter(|p| p.mean_integral_u2 > 0.0 && p.mean_rms_all > 0.0)
        .collect();
    let bounds = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
        if lo.is_finite() {
            (lo / 1.3, hi * 1.3)
        } else {
            (0.1, 10.0)
        }
    };
    let (x0, x1) = bounds(&mut ok.iter().map(|p| p.mean_integral_u2));
    let (y0, y1) = bounds(&mut ok.iter().map(|p| p.mean_rms_all));
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .caption(
            "robustness sample: tracking against effort over each controller's gain",
            ("sans-serif", 16),
        )
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("mean integral of u^2 / N^2 s (runs that stayed up), log axis")
        .y_desc("mean RMS error after 5 s / rad (falls at pi/2), log axis")
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| fmt_num(*v))
        .draw()?;
    for kind in ControllerKind::ALL {
        let (color, dash, marker) = style_of(kind);
        let mut pts: Vec<(f64, f64)> = ok
            .iter()
            .filter(|p| p.controller == kind.name())
            .map(|p| (p.mean_integral_u2, p.mean_rms_all))
            .collect();
        if pts.is_empty() {
            continue;
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let style = color.stroke_width(2);
        match dash {
            Some((on, off)) => chart
                .draw_series(DashedLineSeries::new(pts.clone(), on, off, style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style)),
            None => chart
                .draw_series(LineSeries::new(pts.clone(), style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style)),
        };
        match marker % 3 {
            0 => chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?,
            1 => chart.draw_series(
                pts.into_iter()
                    .map(|p| TriangleMarker::new(p, 5, color.filled())),
            )?,
            _ => chart.draw_series(
                pts.into_iter()
                    .map(|p| Cross::new(p, 5, color.stroke_width(2))),
            )?,
        };
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
