//! Running a sweep, or a shard of it, in parallel.

use super::file::{run_scenario, RunValue, Sweep};
use super::partial::Partial;
use super::results::{aggregate, header, row, write_rows, write_summary, Summary};
use super::shard::Shard;
use crate::import::Fmu;
use crate::master::evaluate::{evaluate, evaluate_pair, Outcome};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct Options {
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// The part to run (`None`: all of it).
    pub shard: Option<Shard>,
    /// The packaged FMU for the PRNN-ABC rows (needed only if the sweep has them).
    pub fmu: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
    /// Finish an interrupted run of the same sweep and shard in the output folder: keep the rows
    /// of its `runs.partial.csv` and run only the missing runs (see [`super::partial`]).
    pub resume: bool,
}

/// The parameter values and the outcome of each run.
pub type RunOutcomes = Vec<(Vec<RunValue>, Outcome)>;

/// The outcomes of the runs `ids` of `sweep`, in parallel on `threads` workers (each worker
/// runs its runs one after another, each with its own FMU instance). `fmu` is needed for the
/// PRNN-ABC runs.
pub fn run_ids(
    sweep: &Sweep,
    ids: &[usize],
    fmu: Option<&Fmu>,
    threads: Option<usize>,
    progress: Option<&ProgressBar>,
) -> Result<RunOutcomes> {
    run_ids_recording(sweep, ids, fmu, threads, progress, None)
}

/// What is called with the rows of the runs just finished (for [`Partial::append`]).
type Record<'a> = &'a (dyn Fn(&[Vec<String>]) -> Result<()> + Sync);

/// [`run_ids`], calling `record` with the rows of each pair of runs as it ends.
fn run_ids_recording(
    sweep: &Sweep,
    ids: &[usize],
    fmu: Option<&Fmu>,
    threads: Option<usize>,
    progress: Option<&ProgressBar>,
    record: Option<Record<'_>>,
) -> Result<RunOutcomes> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    // Runs go in pairs, each pair in lockstep on one thread (evaluate_pair: the two plants'
    // integrators overlap in the processor); every run's figures are those it gives alone.
    let pairs: Vec<RunOutcomes> = pool.install(|| {
        ids.par_chunks(2)
            .map(|pair| {
                let runs = pair
                    .iter()
                    .map(|&id| {
                        // The scenario of the run, its noise seeded from the draw.
                        let (kind, plant, scenario) =
                            sweep.scenario(id).with_context(|| format!("run {id}"))?;
                        Ok((id, kind, plant, scenario))
                    })
                    .collect::<Result<Vec<_>>>()?;
                let outcomes = match runs.as_slice() {
                    [(ia, ka, pa, sa), (ib, kb, pb, sb)] => {
                        let (a, b) = evaluate_pair((*ka, sa, *pa), (*kb, sb, *pb), fmu, true)
                            .with_context(|| format!("runs {ia} and {ib}"))?;
                        vec![a, b]
                    }
                    runs => runs
                        .iter()
                        .map(|(id, kind, plant, scenario)| {
                            evaluate(*kind, fmu, scenario, *plant, true, &mut |_| {})
                                .with_context(|| format!("run {id}"))
                        })
                        .collect::<Result<Vec<_>>>()?,
                };
                let done: RunOutcomes = pair
                    .iter()
                    .map(|&id| sweep.values(id))
                    .zip(outcomes)
                    .collect();
                if let Some(record) = record {
                    let rows: Vec<Vec<String>> = pair
                        .iter()
                        .zip(&done)
                        .map(|(&id, (values, o))| row(id, values, o))
                        .collect();
                    record(&rows)?;
                }
                if let Some(p) = progress {
                    p.inc(pair.len() as u64);
                }
                Ok(done)
            })
            .collect::<Result<_>>()
    })?;
    Ok(pairs.into_iter().flatten().collect())
}

/// Runs `sweep` (or its shard) and writes `out/runs.csv` and `out/summary.json`.
pub fn run(sweep: &Sweep, out: &Path, options: &Options) -> Result<Summary> {
    run_with_outcomes(sweep, out, options).map(|(summary, _)| summary)
}

/// [`run`], also returning the values and outcome of each run made by this call, in run order
/// (with [`Options::resume`], the runs an interrupted call finished are not among them).
pub fn run_with_outcomes(
    sweep: &Sweep,
    out: &Path,
    options: &Options,
) -> Result<(Summary, RunOutcomes)> {
    let ids: Vec<usize> = (0..sweep.len())
        .filter(|&i| options.shard.is_none_or(|s| s.contains(i)))
        .collect();
    let needs_fmu = (0..sweep.len())
        .any(|i| run_scenario(&sweep.values(i)).is_ok_and(|(k, _, _)| k.rls_mode().is_some()));
    let fmu = match (&options.fmu, needs_fmu) {
        (Some(p), true) => Some(Fmu::load(p)?),
        (None, true) => bail!("the sweep has PRNN-ABC runs: give the packaged FMU"),
        _ => None,
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let hash = sweep.hash();
    let header = header();
    let (partial, mut rows) = Partial::open(out, &header, hash, options.shard, options.resume)?;
    // The results of an earlier run in this folder go before any new row is written: a
    // folder under way holds runs.partial.csv and no runs.csv that could pass for current.
    for stale in ["runs.csv", "summary.json"] {
        let path = out.join(stale);
        if path.exists() {
            std::fs::remove_file(&path)
                .with_context(|| format!("removing the earlier {}", path.display()))?;
        }
    }
    let todo: Vec<usize> = ids
        .iter()
        .copied()
        .filter(|i| !rows.contains_key(i))
        .collect();
    if !rows.is_empty() {
        eprintln!(
            "resuming: {} of {} runs were done, {} to run",
            rows.len(),
            ids.len(),
            todo.len()
        );
    }
    let bar = options.progress.then(|| {
        let b = ProgressBar::new(todo.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
                .expect("a valid template"),
        );
        b
    });
    let started = Instant::now();
    let threads = options.threads.unwrap_or_else(rayon::current_num_threads);
    let append = |rows: &[Vec<String>]| partial.append(rows);
    let outcomes = run_ids_recording(
        sweep,
        &todo,
        fmu.as_ref(),
        Some(threads),
        bar.as_ref(),
        Some(&append),
    )?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    for (&id, (values, o)) in todo.iter().zip(&outcomes) {
        rows.insert(id, row(id, values, o));
    }
    let rows: Vec<Vec<String>> = rows.into_values().collect();
    let column = header
        .iter()
        .position(|c| c == "periods")
        .expect("a periods column");
    let periods: u64 = rows
        .iter()
        .filter_map(|r| r[column].parse::<u64>().ok())
        .sum();
    let periods_here: u64 = outcomes.iter().map(|(_, o)| o.periods).sum();
    write_rows(&out.join("runs.csv"), &header, &rows)?;
    let summary = Summary {
        description: sweep.description.clone(),
        sweep_hash: Some(format!("{hash:016x}")),
        total_runs: sweep.len(),
        shard: options.shard,
        runs: rows.len(),
        periods,
        wall_time_s: wall,
        threads,
        periods_per_second: periods_here as f64 / wall,
        controllers: aggregate(&header, &rows)?,
    };
    write_summary(&out.join("summary.json"), &summary)?;
    partial.finish()?;
    Ok((summary, outcomes))
}
