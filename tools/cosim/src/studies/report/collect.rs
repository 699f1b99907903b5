//! Running the report's studies: every scenario, the cost of a period, regions of attraction,
//! the network's lag, tuning and margins, the robustness samples, the effort front, the delay
//! sweep and the network-rate sensitivity. Each study gives its data; the report's stages write
//! them.

use super::data::{
    ControllerStats, Cost, DelayPoint, LagPoint, MarginsAt, ResultRow, SampleReport, SampleTuning,
    SensitivityPoint, Tuning, TuningPoint,
};
use crate::baselines::ControllerKind;
use crate::import::Fmu;
use crate::master::evaluate::{evaluate, Outcome};
use crate::scenario::{PlantKind, Scenario, StartValue};
use crate::studies::roa::{grid_map, RoaMap};
use crate::studies::samples::{balanced, sample_stats, tuned_by_r, variant_text, VARIANTS};
use crate::studies::stats::{bootstrap_mean_ci, mean};
use crate::studies::sweep::{self, RunOutcomes, Sweep};
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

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
        gain_name: crate::studies::samples::gain_name(kind).into(),
        gain,
        settling_time: o.settling_time,
        integral_u2: o.integral_u2,
        fell: o.fell,
    })
}

/// The controllers of the tuning study.
pub(super) const TUNED: [ControllerKind; 7] = [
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

/// Each controller's gain (`c1 = c2` in 1/s or `r` in 1/N^2).
pub(super) type Gains = Vec<(ControllerKind, f64)>;

/// The tunings the samples run at: the defaults, then every controller tuned to `prnn-abc`'s
/// settling time at its defaults, then to the default `lqr`'s. A controller that cannot reach a
/// target is left out of that tuning's samples.
pub(super) fn sample_tunings(tuning: &Tuning) -> Vec<(SampleTuning, Option<Gains>)> {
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
    // The report owns its folders: rows an interrupted report left are run again.
    let _ = std::fs::remove_file(dir.join(sweep::partial::PARTIAL));
    let (summary, outcomes) = sweep::run_with_outcomes(
        &sw,
        dir,
        &sweep::Options {
            threads: None,
            shard: None,
            fmu: Some(fmu.to_path_buf()),
            progress: true,
            resume: false,
            run_timeout: None,
        },
    )?;
    // A failed run has no figures for the report: the report fails with it.
    anyhow::ensure!(
        summary.failed == 0,
        "the sample {name}: {} runs failed ({} says why)",
        summary.failed,
        dir.join("runs.csv").display()
    );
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

/// The unmodelled-dynamics variants of the robustness sample: name, the sweep parameters they
/// set, what they mean, and their draws (the sample's first).
pub(super) const UNMODELLED: [(&str, &str, &str, usize); 3] = [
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
pub(super) const FRONT_GAINS: [(f64, f64); 5] = [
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
pub(super) const MPC_DELAY_LIMIT: u32 = 20;

fn is_mpc(kind: ControllerKind) -> bool {
    matches!(kind, ControllerKind::Mpc | ControllerKind::MpcDob)
}

/// `kind`'s default gain: r = 0.01 1/N^2 or c1 = c2 = 5 1/s.
fn default_gain(kind: ControllerKind) -> f64 {
    if tuned_by_r(kind) {
        crate::baselines::linear::Weights::default().r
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
pub(super) const ROA_DISTURBANCE: f64 = 2.0;

/// The scenarios of `dir` with their file stems, in the demo's order.
pub(super) fn load_scenarios(dir: &Path) -> Result<Vec<(String, Scenario)>> {
    let files = crate::studies::demo::scenario_files(dir)?;
    let mut scenarios = Vec::new();
    for file in &files {
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        scenarios.push((name, Scenario::load(file)?));
    }
    Ok(scenarios)
}

/// Every scenario with every controller on both plants (`results.json`).
pub(super) fn results(fmu: &Fmu, scenarios: &[(String, Scenario)]) -> Result<Vec<ResultRow>> {
    let tasks: Vec<(usize, ControllerKind, PlantKind)> = (0..scenarios.len())
        .flat_map(|s| {
            ControllerKind::ALL
                .into_iter()
                .flat_map(move |k| PlantKind::ALL.into_iter().map(move |p| (s, k, p)))
        })
        .collect();
    tasks
        .par_iter()
        .map(|&(s, kind, plant)| {
            let (name, sc) = &scenarios[s];
            let o = evaluate(kind, Some(fmu), sc, plant, true, &mut |_| {})
                .with_context(|| format!("{name} {} {}", kind.name(), plant.name()))?;
            Ok(row(name, kind, plant, &o))
        })
        .collect()
}

/// Every controller's trace on one scenario, analytic plant: `[t in s, x1 in rad, x1d in rad,
/// u in N]` per period.
pub(super) type Traces = Vec<(ControllerKind, Vec<[f64; 4]>)>;

/// A drawn scenario: its name, every controller's trace and the force bound `(u_min, u_max)` in
/// N.
pub(super) type Drawn = (&'static str, Traces, (f64, f64));

/// The traces of the scenarios the report draws; a scenario that is not shipped is left out.
pub(super) fn trajectories(fmu: &Fmu, scenarios: &[(String, Scenario)]) -> Result<Vec<Drawn>> {
    let mut drawn = Vec::new();
    for name in ["regulation-0.5", "tracking", "adaptation"] {
        let Some((_, sc)) = scenarios.iter().find(|(n, _)| n == name) else {
            continue;
        };
        let traces: Traces = ControllerKind::ALL
            .par_iter()
            .map(|&kind| {
                let mut trace = Vec::new();
                evaluate(kind, Some(fmu), sc, PlantKind::Analytic, true, &mut |s| {
                    trace.push([s.t, s.state.x1, s.reference.x1d, s.command.u])
                })?;
                Ok((kind, trace))
            })
            .collect::<Result<_>>()?;
        let bound = crate::baselines::BaselineSettings::of(sc)?;
        drawn.push((name, traces, (bound.u_min, bound.u_max)));
    }
    Ok(drawn)
}

/// `regulation-0.2`, which the cost, tuning and margin studies run.
pub(super) fn regulation_02(scenarios: &[(String, Scenario)]) -> Result<Scenario> {
    scenarios
        .iter()
        .find(|(n, _)| n == "regulation-0.2")
        .map(|(_, s)| s.clone())
        .context("the scenario regulation-0.2 is needed for the cost and tuning studies")
}

/// The cost of a period of each controller on `reg02` (`cost.json`).
pub(super) fn costs(fmu: &Fmu, reg02: &Scenario) -> Result<Vec<Cost>> {
    let mut costs = Vec::new();
    for kind in ControllerKind::ALL {
        let mut samples = Vec::new();
        for _ in 0..3 {
            let t = Instant::now();
            let o = evaluate(
                kind,
                Some(fmu),
                reg02,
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
    Ok(costs)
}

/// Regions of attraction at a 10 N bound (`roa.json`): every controller with the exact model,
/// both model errors and the disturbance, on `roa_points` points per axis (5 in quick mode).
pub(super) fn regions(fmu: &Fmu, roa_points: usize, quick: bool) -> Result<Vec<RoaMap>> {
    let n = if quick { 5 } else { roa_points.max(3) };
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
            Some(fmu),
            Some(&bar),
        )?);
    }
    bar.finish_and_clear();
    Ok(maps)
}

/// The network's lag by rate and by step size, from 0.5 rad at 10 N (the bound is active):
/// `prnn-abc-no-rls` against `exact-qp` (`lag.json`).
pub(super) fn lag(fmu: &Fmu) -> Result<(Vec<LagPoint>, Vec<LagPoint>)> {
    let rates = [10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4, 3e4, 1e5];
    let steps = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2];
    let base = "x1 = 0.5\nu_max = 10.0\nstop_time = 6.0\n";
    let (_, by_rate) = run_sweep_text(
        &format!(
            "[parameters]\ncontroller = [\"prnn-abc-no-rls\", \"exact-qp\"]\nprnn_rate = {}\n{base}",
            list(&rates)
        ),
        fmu,
    )?;
    let (_, by_step) = run_sweep_text(
        &format!(
            "[parameters]\ncontroller = [\"prnn-abc-no-rls\", \"exact-qp\"]\nstep_size = {}\n{base}",
            list(&steps)
        ),
        fmu,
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
    Ok((lag(&by_rate), lag(&by_step)))
}

/// Settling time against effort on `reg02` over each controller's gain, and every controller
/// matched to `prnn-abc`'s and the default `lqr`'s settling time in `rows` (`tuning.json`).
pub(super) fn tuning(
    fmu: &Fmu,
    reg02: &Scenario,
    rows: &[ResultRow],
    quick: bool,
) -> Result<Tuning> {
    let k = if quick { 4 } else { 12 };
    let gains: Vec<(ControllerKind, f64)> = ControllerKind::ALL
        .iter()
        .flat_map(|&kind| {
            // The grid and the default gain (r = 0.01, c1 = c2 = 5 1/s).
            let mut grid = if tuned_by_r(kind) {
                let mut g = geomspace(1e-4, 10.0, k);
                g.push(crate::baselines::linear::Weights::default().r);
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
        .map(|&(kind, g)| tuning_point(kind, fmu, reg02, g))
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
            .map(|&kind| match_settling(kind, fmu, reg02, &points, target))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect())
    };
    let matched = match_all(target)?;
    let matched_fast = match_all(fast_target)?;
    Ok(Tuning {
        target_settling_time: target,
        points,
        matched,
        fast_target_settling_time: fast_target,
        matched_fast,
    })
}

/// The margins of every loop on `reg02` at each tuning (`margins.json`).
pub(super) fn margins(
    fmu: &Fmu,
    reg02: &Scenario,
    tunings: &[(SampleTuning, Option<Gains>)],
) -> Result<Vec<MarginsAt>> {
    eprintln!("  the margins of every loop at the three tunings");
    let mut margins = Vec::new();
    for (tune, gains) in tunings {
        let rows: Vec<crate::studies::margins::Margins> = ControllerKind::ALL
            .par_iter()
            .filter_map(|&kind| {
                let gain = match gains {
                    None => Some(default_gain(kind)),
                    Some(g) => g.iter().find(|(k, _)| *k == kind).map(|(_, g)| *g),
                }?;
                let sc = with_gain(reg02, kind, gain);
                Some(crate::studies::margins::margins(
                    kind,
                    Some(fmu),
                    &sc,
                    &crate::studies::margins::MarginOptions::default(),
                ))
            })
            .collect::<Result<_>>()?;
        margins.push(MarginsAt {
            tuning: tune.name.clone(),
            controllers: rows,
        });
    }
    Ok(margins)
}

/// The robustness samples from the sweep text `base`: its sensor variants at every tuning, then
/// the unmodelled dynamics on fewer draws at the defaults and at `prnn-abc`'s speed, each run
/// into `dir/<sample>` (`robustness.json`).
pub(super) fn robustness(
    base: &str,
    tunings: &[(SampleTuning, Option<Gains>)],
    quick: bool,
    dir: &Path,
    fmu: &Path,
) -> Result<Vec<SampleReport>> {
    let mut samples = Vec::new();
    for (tune, gains) in tunings {
        for (variant_name, params, variant) in VARIANTS {
            let name = sample_name(variant_name, tune);
            let text = variant_text(base, params, quick.then_some(QUICK_DRAWS), gains.as_deref())?;
            eprintln!("  sample {name}");
            samples.push(run_sample(
                &name,
                variant_name,
                variant,
                tune,
                &text,
                &dir.join(&name),
                fmu,
            )?);
        }
    }
    // Unmodelled dynamics, on fewer draws, at the defaults and at prnn-abc's speed.
    for (tune, gains) in tunings.iter().take(2) {
        for (variant_name, params, variant, draws) in UNMODELLED {
            let name = sample_name(variant_name, tune);
            let draws = if quick { QUICK_DRAWS } else { draws };
            let text = variant_text(base, params, Some(draws), gains.as_deref())?;
            eprintln!("  sample {name}");
            samples.push(run_sample(
                &name,
                variant_name,
                variant,
                tune,
                &text,
                &dir.join(&name),
                fmu,
            )?);
        }
    }
    Ok(samples)
}

/// The effort front: every controller at each of [`FRONT_GAINS`] on the first draws of the
/// sample `base`; the draws and the points (`front.json`).
pub(super) fn front(fmu: &Fmu, base: &str, quick: bool) -> Result<(usize, Vec<ControllerStats>)> {
    let front_draws = if quick { QUICK_DRAWS } else { FRONT_DRAWS };
    let mut front = Vec::new();
    for (k, &(c, r)) in FRONT_GAINS.iter().enumerate() {
        let gains: Vec<(ControllerKind, f64)> = ControllerKind::ALL
            .iter()
            .map(|&kind| (kind, if tuned_by_r(kind) { r } else { c }))
            .collect();
        let text = variant_text(base, "", Some(front_draws), Some(&gains))?;
        eprintln!(
            "  front point {}/{}: c1 = c2 = {c} 1/s, r = {r} 1/N^2",
            k + 1,
            FRONT_GAINS.len()
        );
        let (sw, outcomes) = run_sweep_text(&text, fmu)?;
        front.extend(sample_stats(&sw, &outcomes));
    }
    Ok((front_draws, front))
}

/// Measurement delay from 1 to 50 ms on the first draws of the sample `base`, at the defaults
/// and at `prnn-abc`'s speed (`delay.json`).
pub(super) fn delays(
    fmu: &Fmu,
    base: &str,
    tunings: &[(SampleTuning, Option<Gains>)],
    quick: bool,
) -> Result<Vec<DelayPoint>> {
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
                base,
                &format!("delay = {steps}\n"),
                Some(delay_draws),
                Some(&kept),
            )?;
            eprintln!("  {} ms of delay, {}", steps, tune.name);
            let (sw, outcomes) = run_sweep_text(&text, fmu)?;
            delays.push(DelayPoint {
                tuning: tune.name.clone(),
                delay_s: steps as f64 * 1e-3,
                delay_ms: steps as f64,
                draws: delay_draws,
                controllers: sample_stats(&sw, &outcomes),
            });
        }
    }
    Ok(delays)
}

/// The network rate of `prnn-abc` under each variant of the sample `base` (`sensitivity.json`).
pub(super) fn sensitivity(fmu: &Fmu, base: &str, quick: bool) -> Result<Vec<SensitivityPoint>> {
    let mut sensitivity = Vec::new();
    let draws = if quick {
        QUICK_DRAWS
    } else {
        SENSITIVITY_DRAWS
    };
    for (name, params, _) in VARIANTS {
        for rate in SENSITIVITY_RATES {
            let text = variant_text(
                base,
                &format!("{params}controller = \"prnn-abc\"\nprnn_rate = {rate:?}\n"),
                Some(draws),
                None,
            )?;
            let (_, outcomes) = run_sweep_text(&text, fmu)?;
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
    Ok(sensitivity)
}
