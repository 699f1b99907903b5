//! Running a sweep, or a shard of it, in parallel.

use super::file::{run_scenario, RunValue, Sweep};
use super::partial::Partial;
use super::results::{aggregate, failed_row, header, row, write_rows, write_summary, Summary};
use super::shard::Shard;
use crate::import::Fmu;
use crate::master::evaluate::{evaluate, evaluate_pair, evaluate_within, Outcome};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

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
    /// The wall-clock limit of one run (`--run-timeout`): a run that takes longer is recorded
    /// as failed and the sweep goes on. Runs then go one by one, not in lockstep pairs, so that
    /// a run that never returns from an FMU call is known: after twice the limit (and at least
    /// 10 s more) without an end, it is recorded as failed, the command says so and exits, and
    /// `--resume` goes on with the rest.
    pub run_timeout: Option<Duration>,
}

/// What became of one run: its outcome, or why it failed (one line).
pub type RunResult = std::result::Result<Outcome, String>;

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
    let results = run_ids_recording(sweep, ids, fmu, threads, progress, None, None)?;
    ids.iter()
        .zip(results)
        .map(|(id, (values, result))| {
            result
                .map(|o| (values, o))
                .map_err(|why| anyhow::anyhow!("run {id}: {why}"))
        })
        .collect()
}

/// What is called with the rows of the runs just finished (for [`Partial::append`]).
type Record<'a> = &'a (dyn Fn(&[Vec<String>]) -> Result<()> + Sync);

/// The runs under way, by id, with the time each started (for the watchdog of
/// [`Options::run_timeout`]).
type InFlight = Mutex<BTreeMap<usize, Instant>>;

/// [`run_ids`], calling `record` with the rows of each pair of runs as it ends, and with a run
/// that fails recorded as failed rather than ending the call. With `timeout` every run goes
/// alone within it ([`evaluate_within`]); without, in pairs in lockstep, and a pair that fails
/// is run again one by one, so that the failure is the run's own.
fn run_ids_recording(
    sweep: &Sweep,
    ids: &[usize],
    fmu: Option<&Fmu>,
    threads: Option<usize>,
    progress: Option<&ProgressBar>,
    record: Option<Record<'_>>,
    timeout: Option<(Duration, &InFlight)>,
) -> Result<Vec<(Vec<RunValue>, RunResult)>> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    let alone = |id: usize| -> Result<RunResult> {
        // The scenario of the run, its noise seeded from the draw: a sweep that cannot make it
        // is wrong as a whole and ends the call.
        let (kind, plant, scenario) = sweep.scenario(id).with_context(|| format!("run {id}"))?;
        let result = match timeout {
            Some((limit, in_flight)) => {
                in_flight
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(id, Instant::now());
                let r = evaluate_within(kind, fmu, &scenario, plant, true, limit);
                in_flight
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .remove(&id);
                r
            }
            None => evaluate(kind, fmu, &scenario, plant, true, &mut |_| {}),
        };
        Ok(result.map_err(|e| format!("{e:#}")))
    };
    // Runs go in pairs, each pair in lockstep on one thread (evaluate_pair: the two plants'
    // integrators overlap in the processor); every run's figures are those it gives alone.
    let pairs: Vec<Vec<(Vec<RunValue>, RunResult)>> = pool.install(|| {
        ids.par_chunks(2)
            .map(|pair| {
                let results: Vec<RunResult> = match (pair, timeout) {
                    ([ia, ib], None) => {
                        let (ka, pa, sa) =
                            sweep.scenario(*ia).with_context(|| format!("run {ia}"))?;
                        let (kb, pb, sb) =
                            sweep.scenario(*ib).with_context(|| format!("run {ib}"))?;
                        match evaluate_pair((ka, &sa, pa), (kb, &sb, pb), fmu, true) {
                            Ok((a, b)) => vec![Ok(a), Ok(b)],
                            Err(_) => vec![alone(*ia)?, alone(*ib)?],
                        }
                    }
                    _ => pair.iter().map(|&id| alone(id)).collect::<Result<_>>()?,
                };
                let done: Vec<(Vec<RunValue>, RunResult)> = pair
                    .iter()
                    .map(|&id| sweep.values(id))
                    .zip(results)
                    .collect();
                if let Some(record) = record {
                    let rows: Vec<Vec<String>> = pair
                        .iter()
                        .zip(&done)
                        .map(|(&id, (values, r))| match r {
                            Ok(o) => row(id, values, o),
                            Err(why) => failed_row(id, values, why),
                        })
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

/// Watches the runs under way in `in_flight` until `done`: a run that has not ended `grace`
/// after it started (it is inside a call that never returns) is handed to `hung` with how long
/// it has run, once.
pub fn watch(
    in_flight: &InFlight,
    done: &std::sync::atomic::AtomicBool,
    grace: Duration,
    hung: &dyn Fn(usize, Duration),
) {
    use std::sync::atomic::Ordering;
    while !done.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        let late = in_flight
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .find(|(_, started)| started.elapsed() > grace)
            .map(|(&id, started)| (id, started.elapsed()));
        if let Some((id, after)) = late {
            hung(id, after);
            return;
        }
    }
}

/// Runs `sweep` (or its shard) and writes `out/runs.csv` and `out/summary.json`.
pub fn run(sweep: &Sweep, out: &Path, options: &Options) -> Result<Summary> {
    run_with_outcomes(sweep, out, options).map(|(summary, _)| summary)
}

/// [`run`], also returning the values and outcome of each run made by this call that did not
/// fail, in run order (with [`Options::resume`], the runs an interrupted call finished are not
/// among them). A run that fails is a row of `runs.csv` with its reason in the `failure` column
/// and counted in [`Summary::failed`]; the call goes on.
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
    let in_flight = InFlight::default();
    let finished = std::sync::atomic::AtomicBool::new(false);
    let results = std::thread::scope(|scope| {
        if let Some(limit) = options.run_timeout {
            let grace = (2 * limit).max(limit + Duration::from_secs(10));
            let (in_flight, finished, append) = (&in_flight, &finished, &append);
            scope.spawn(move || {
                watch(in_flight, finished, grace, &|id, after| {
                    let why = format!(
                        "did not return from a call into the FMU for {:.1} s (the run timeout is {} s): a hang inside the FMU",
                        after.as_secs_f64(),
                        limit.as_secs_f64()
                    );
                    let recorded = append(&[failed_row(id, &sweep.values(id), &why)]);
                    eprintln!(
                        "\nerror: run {id} {why}; it is recorded as failed in {}{}; the runs under way are lost: the same command with --resume runs the rest",
                        out.join(super::partial::PARTIAL).display(),
                        recorded.err().map(|e| format!(" (could not record it: {e:#})")).unwrap_or_default()
                    );
                    std::process::exit(1);
                });
            });
        }
        let results = run_ids_recording(
            sweep,
            &todo,
            fmu.as_ref(),
            Some(threads),
            bar.as_ref(),
            Some(&append),
            options.run_timeout.map(|limit| (limit, &in_flight)),
        );
        finished.store(true, std::sync::atomic::Ordering::Relaxed);
        results
    })?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut outcomes = RunOutcomes::new();
    for (&id, (values, result)) in todo.iter().zip(results) {
        match result {
            Ok(o) => {
                rows.insert(id, row(id, &values, &o));
                outcomes.push((values, o));
            }
            Err(why) => {
                rows.insert(id, failed_row(id, &values, &why));
            }
        }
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
    let controllers = aggregate(&header, &rows)?;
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
        failed: controllers.values().map(|c| c.failed).sum(),
        controllers,
    };
    write_summary(&out.join("summary.json"), &summary)?;
    partial.finish()?;
    Ok((summary, outcomes))
}
