//! The estimator's robustness sweep: seeded draws of model error, disturbance and noise
//! ([`identification::SweepDraw`]), each run with the disturbance RLS
//! (`rls_mode = 3`) and with the informed estimator (`rls_mode = 5`, the FMU's default), in
//! process on the analytic or the rapier plant. The figure it reports is the share of runs
//! whose final estimates of `1/l` and `1/(l (m_c + m))` are closer to the truth than the
//! prior (the controller's model), with its Wilson interval, overall and per disturbance kind
//! and noise.

use crate::scenario::PlantKind;
use crate::studies::stats::wilson;
use anyhow::{Context, Result};
use identification::{run_draw, DrawRun, DrawnDisturbance, SweepDraw};
use indicatif::{ProgressBar, ProgressStyle};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::ModelParams;
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::rls::RlsMode;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// The estimators compared, the disturbance RLS and the informed one (the FMU's default), with
/// their names in files.
pub const MODES: [(RlsMode, &str); 2] = [
    (RlsMode::Disturbance, "disturbance"),
    (RlsMode::Informed, "informed"),
];

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Number of draws (each run with every mode of [`MODES`]).
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// The largest amplitude of a sine disturbance in rad/s^2.
    pub sine_amplitude: f64,
    /// The plant.
    pub plant: PlantKind,
    /// Whether a noisy draw's estimator is told the noise (`rls_noise`); if not it keeps the
    /// default and relies on its own estimate of the noise.
    pub tell_noise: bool,
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// Show a progress bar.
    pub progress: bool,
}

/// A share of runs with its 95 % Wilson interval.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Share {
    /// Runs that count.
    pub count: usize,
    /// All runs.
    pub runs: usize,
    /// `count / runs`.
    pub share: f64,
    /// The 95 % Wilson interval of the share.
    pub ci: (f64, f64),
}

impl Share {
    fn of(count: usize, runs: usize) -> Self {
        Self {
            count,
            runs,
            share: count as f64 / runs.max(1) as f64,
            ci: wilson(count, runs),
        }
    }
}

/// One estimator's figures.
#[derive(Debug, Clone, Serialize)]
pub struct ModeSummary {
    /// The mode's name (`rls_mode` item).
    pub mode: &'static str,
    /// Runs whose final estimates are closer to the truth than the prior (and the pole up).
    pub closer: Share,
    /// Runs in which the pole fell.
    pub fell: usize,
    /// [`ModeSummary::closer`] per disturbance kind and noise: `(kind, noisy, share)`.
    pub by_case: Vec<(&'static str, bool, Share)>,
    /// Median of the final error norm over the prior's (1 = no better than the model).
    pub median_error_ratio: f64,
}

/// The sweep's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Number of draws.
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// The largest sine amplitude in rad/s^2.
    pub sine_amplitude: f64,
    /// The plant's name.
    pub plant: &'static str,
    /// Whether the estimators were told the noise.
    pub tell_noise: bool,
    /// Wall time of the runs in s.
    pub wall_time: f64,
    /// Per estimator, in the order of [`MODES`].
    pub modes: Vec<ModeSummary>,
}

fn plant_for(kind: PlantKind, draw: &SweepDraw) -> Box<dyn Plant> {
    let state = draw.initial_state();
    match kind {
        PlantKind::Analytic => Box::new(AnalyticPlant::new(ModelParams::default(), state, 4)),
        PlantKind::Rapier => Box::new(RapierCartPole::new(
            ModelParams::default(),
            state,
            RapierSettings::default(),
        )),
    }
}

/// The disturbance's parameters as CSV fields: kind, value or amplitude (rad/s^2), time (s) or
/// angular frequency (rad/s).
fn disturbance_fields(d: &DrawnDisturbance) -> [String; 3] {
    let (a, b) = match *d {
        DrawnDisturbance::None => (0.0, 0.0),
        DrawnDisturbance::Constant(v) => (v, 0.0),
        DrawnDisturbance::Step { time, value } => (value, time),
        DrawnDisturbance::Sine { amplitude, omega } => (amplitude, omega),
    };
    [d.kind().to_string(), a.to_string(), b.to_string()]
}

fn norm(e: [f64; 2]) -> f64 {
    (e[0] * e[0] + e[1] * e[1]).sqrt()
}

/// Runs the sweep and writes `out/runs.csv` (a row per draw and mode) and `out/summary.json`.
pub fn run(options: &Options, out: &Path) -> Result<Summary> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let draws: Vec<SweepDraw> = (0..options.runs as u64)
        .map(|i| SweepDraw::new(options.seed, i, options.sine_amplitude))
        .collect();
    let bar = options.progress.then(|| {
        let b = ProgressBar::new((draws.len() * MODES.len()) as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
                .expect("a valid template"),
        );
        b
    });
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = options.threads {
        pool = pool.num_threads(n);
    }
    let started = std::time::Instant::now();
    let results: Vec<[DrawRun; 2]> = pool.build()?.install(|| {
        draws
            .par_iter()
            .map(|draw| {
                MODES.map(|(mode, _)| {
                    let mut plant = plant_for(options.plant, draw);
                    let mut params = draw.params(mode);
                    if !options.tell_noise {
                        params.rls.noise = prnn_abc::rls::RlsParams::default().noise;
                    }
                    let r = run_draw(draw, params, plant.as_mut());
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    r
                })
            })
            .collect()
    });
    let wall_time = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let path = out.join("runs.csv");
    let mut w =
        csv::Writer::from_path(&path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record([
        "draw",
        "rls_mode",
        "model_error_m_c",
        "model_error_m",
        "model_error_l",
        "disturbance",
        "disturbance_value",
        "disturbance_time_or_omega",
        "noise",
        "x1",
        "prior_error_theta2",
        "prior_error_theta3",
        "final_error_theta2",
        "final_error_theta3",
        "closer",
        "fell",
        "rms_error_after_5s",
    ])?;
    for (i, (draw, runs)) in draws.iter().zip(&results).enumerate() {
        for ((_, name), r) in MODES.iter().zip(runs) {
            let [kind, a, b] = disturbance_fields(&draw.disturbance);
            let mut row = vec![i.to_string(), name.to_string()];
            row.extend(draw.model_errors.iter().map(|v| v.to_string()));
            row.extend([kind, a, b, draw.noise.to_string(), draw.x1.to_string()]);
            row.extend(r.prior_errors.iter().map(|v| v.to_string()));
            row.extend(r.run.final_errors.iter().map(|v| v.to_string()));
            row.extend([
                r.closer_than_prior().to_string(),
                r.fell().to_string(),
                r.run.rms_error.to_string(),
            ]);
            w.write_record(&row)?;
        }
    }
    w.flush()?;

    let modes = MODES
        .iter()
        .enumerate()
        .map(|(m, &(_, name))| {
            let runs: Vec<(&SweepDraw, &DrawRun)> =
                draws.iter().zip(results.iter().map(|r| &r[m])).collect();
            let count = |f: &dyn Fn(&SweepDraw, &DrawRun) -> bool| {
                runs.iter().filter(|(d, r)| f(d, r)).count()
            };
            let mut by_case = Vec::new();
            for kind in ["none", "constant", "step", "sine"] {
                for noisy in [false, true] {
                    let in_case =
                        |d: &SweepDraw| d.disturbance.kind() == kind && (d.noise > 0.0) == noisy;
                    by_case.push((
                        kind,
                        noisy,
                        Share::of(
                            count(&|d, r| in_case(d) && r.closer_than_prior()),
                            count(&|d, _| in_case(d)),
                        ),
                    ));
                }
            }
            let mut ratios: Vec<f64> = runs
                .iter()
                .map(|(_, r)| norm(r.run.final_errors) / norm(r.prior_errors))
                .collect();
            ratios.sort_by(f64::total_cmp);
            ModeSummary {
                mode: name,
                closer: Share::of(count(&|_, r| r.closer_than_prior()), runs.len()),
                fell: count(&|_, r| r.fell()),
                by_case,
                median_error_ratio: ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN),
            }
        })
        .collect();
    let summary = Summary {
        runs: options.runs,
        seed: options.seed,
        sine_amplitude: options.sine_amplitude,
        plant: options.plant.name(),
        tell_noise: options.tell_noise,
        wall_time,
        modes,
    };
    let path = out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(summary)
}

/// Prints `summary` as a table.
pub fn print(summary: &Summary) {
    println!(
        "{} draws on the {} plant (seed {}, sines up to {} rad/s^2, noise {}), {:.1} s",
        summary.runs,
        summary.plant,
        summary.seed,
        summary.sine_amplitude,
        if summary.tell_noise {
            "told to the estimator"
        } else {
            "not told to the estimator"
        },
        summary.wall_time
    );
    println!("final estimates closer to the truth than the prior:");
    for m in &summary.modes {
        let c = m.closer;
        println!(
            "  {:<12} {:>5} / {} = {:.1} % [{:.1}, {:.1}], median error / prior error {:.3}, fell {}",
            m.mode,
            c.count,
            c.runs,
            100.0 * c.share,
            100.0 * c.ci.0,
            100.0 * c.ci.1,
            m.median_error_ratio,
            m.fell
        );
        let cases: Vec<String> = m
            .by_case
            .iter()
            .map(|(kind, noisy, s)| {
                format!(
                    "{kind}{}: {}/{}",
                    if *noisy { "+noise" } else { "" },
                    s.count,
                    s.runs
                )
            })
            .collect();
        println!("               {}", cases.join(", "));
    }
}
