//! The master's user commands, shared by the `prnn-cosim` binary and `cargo xtask`: run,
//! open-loop, ssp, demo, sweep, sweep-merge, estimator-sweep, report and bench.

use crate::baselines::{check_controller_start, parse_controller_start, Controller};
use crate::import::{self, FmiVersion};
use crate::master::{open_loop, output, run};
use crate::scenario::{split_assignment, PlantKind, Scenario, StartValue};
use crate::studies::{demo, sweep};
use anyhow::{bail, Context, Result};
use clap::{Subcommand, ValueEnum};
use std::path::PathBuf;

/// `open-loop --recording`: the order of set, get and step ([`open_loop::Recording`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RecordingArg {
    /// As fmpy and fmusim: set the inputs of t, step, record at t + h.
    Importer,
    /// Set the inputs of t, record at t, step.
    Sampled,
}

/// The user commands.
#[derive(Subcommand)]
pub enum UserCommand {
    /// Runs every scenario with both plants through the packaged FMI 2.0 controller FMU and
    /// again through the FMI 3.0 one (which must agree to the last bit), writes out/demo/ (CSV,
    /// PNG, summary.json) and prints the table. It never builds: `cargo xtask demo` packages
    /// the FMUs first.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Scenario folder.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// The FMI 2.0 controller FMU (default: the packaged PrnnAbc.fmu, see --help of run).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// The FMI 3.0 controller FMU that must give the same results (default: the packaged
        /// fmi3/PrnnAbc.fmu).
        #[arg(long)]
        fmu3: Option<PathBuf>,
    },
    /// Runs one scenario with a controller (the FMU as the scenario sets it, or --controller)
    /// and a plant on the master's one closed loop; writes CSV and PNG, prints the figures,
    /// and fails (exit status 1) if the pole falls.
    Run {
        /// The scenario file.
        scenario: PathBuf,
        /// The controller FMU (default: $PRNN_COSIM_FMU_DIR/PrnnAbc.fmu, else
        /// target/fmu/PrnnAbc.fmu; `cargo xtask` builds and packages it).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// The plant: analytic, rapier or both (default: the scenario's).
        #[arg(long)]
        plant: Option<String>,
        /// A controller start value that overrides the scenario's, e.g. --start c1=4
        /// (repeatable): typed by the variable's declared type in the FMU's variable table and
        /// checked as the FMU checks it, for every controller (the FMU's and --controller's).
        #[arg(long = "start", value_name = "NAME=VALUE")]
        starts: Vec<String>,
        /// Output folder.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
        /// Pass on every log message of the FMU (warnings and errors are always passed on).
        #[arg(long)]
        log: bool,
        /// Run this controller of the master instead of the FMU as the scenario sets it:
        /// prnn-abc-no-rls, exact-qp, saturated-backstepping, lqr, mpc, prnn-abc-dob,
        /// exact-qp-dob, lqr-dob, mpc-dob, prnn-abc, prnn-abc-disturbance-rls, prnn-abc-robust,
        /// prnn-abc-paper-rls or lqr-adaptive (CSV NAME-CONTROLLER-PLANT.csv with time, u,
        /// u_raw, x1d, d and the plant's state; the same table, --json and exit status as the
        /// FMU's run).
        #[arg(long)]
        controller: Option<crate::baselines::ControllerKind>,
        /// Close the loop with this plant FMU (e.g. target/fmu/CartPole.fmu, FMI 2.0 or 3.0)
        /// instead of the built-in plant: the scenario's plant parameters, initial state and
        /// the plant settings the FMU has are its start values (CSV NAME-fmu-MODEL.csv).
        #[arg(long, value_name = "FILE")]
        plant_fmu: Option<PathBuf>,
        /// A run whose pole falls (|x1| reaches pi/2) is a failure (exit status 1) unless this
        /// is given (for studies of where the controller loses the pole).
        #[arg(long)]
        allow_fall: bool,
        /// Print the figures as JSON (one object per plant) instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Runs an SSP 1.0 file (FMI 2.0 or 3.0 components, their connections and parameter
    /// bindings) with a fixed-step Jacobi scheme: at each communication point every connected
    /// output is read, then every connected input set, then every component steps. Writes
    /// DIR/NAME.csv with time and every connected variable as COMPONENT.VARIABLE. FILE is
    /// needed: only `cargo xtask ssp` (without FILE) packages the FMUs and writes
    /// target/ssp/ClosedLoop-CartPole.ssp, ClosedLoop-CartPoleRapier.ssp and their
    /// -MeasuredForce variants (plant.u_applied to the controller's u_applied, force_source =
    /// input).
    Ssp {
        /// The SSP file.
        file: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out/ssp")]
        out: PathBuf,
        /// Stop time in s (default: the SSD's DefaultExperiment stopTime).
        #[arg(long)]
        stop_time: Option<f64>,
        /// Communication step in s (default: the SSD's osp:FixedStepMaster stepSize).
        #[arg(long)]
        step_size: Option<f64>,
        /// No exchange before the first step: connected inputs keep their start values through
        /// initialization and the first step (what fmpy.ssp does).
        #[arg(long)]
        no_initial_exchange: bool,
    },
    /// Runs any FMI 2.0 or 3.0 Co-Simulation FMU in open loop with inputs from a CSV file (time
    /// column then one column per input: continuous Reals interpolated linearly, discrete
    /// inputs held) and writes its outputs as CSV, in the order of calls of fmpy and fmusim.
    OpenLoop {
        /// The FMU.
        fmu: PathBuf,
        /// The input CSV.
        #[arg(long)]
        input: PathBuf,
        /// The output CSV.
        #[arg(long)]
        output: PathBuf,
        /// Stop time in s (default: the last time of the input).
        #[arg(long)]
        stop_time: Option<f64>,
        /// Step size in s.
        #[arg(long, default_value_t = 1e-3)]
        step_size: f64,
        /// A start value, e.g. --start k=2 (repeatable).
        #[arg(long = "start", value_name = "NAME=VALUE")]
        starts: Vec<String>,
        /// The order at each communication point t: `importer` (as fmpy and fmusim: set the
        /// inputs of t, step, record the outputs at t + h, which still see the inputs of t) or
        /// `sampled` (set the inputs of t, record the outputs at t, step: each row pairs outputs
        /// with the inputs of its own time).
        #[arg(long, value_enum, default_value_t = RecordingArg::Importer)]
        recording: RecordingArg,
    },
    /// Runs a sweep file (grid or seeded sample of closed-loop runs) in parallel and writes
    /// DIR/runs.csv and DIR/summary.json. Without --shard, a Slurm job array
    /// (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or a Kubernetes indexed Job
    /// (JOB_COMPLETION_INDEX with --shards N) selects the part.
    Sweep {
        /// The sweep file.
        file: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Worker threads, at least 1 (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        threads: Option<u32>,
        /// Run only part K of N (K from 0 to N-1): the runs with (id + id / N) mod N = K.
        #[arg(long, value_name = "K/N")]
        shard: Option<sweep::Shard>,
        /// The number of parts when the index comes from JOB_COMPLETION_INDEX or
        /// SLURM_ARRAY_TASK_ID (an error without either: use --shard K/N).
        #[arg(long, value_name = "N")]
        shards: Option<usize>,
        /// The controller FMU (default: $PRNN_COSIM_FMU_DIR/PrnnAbc.fmu, else
        /// target/fmu/PrnnAbc.fmu; `cargo xtask` builds and packages it).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// Finish an interrupted run of this sweep in --out: keep the runs its
        /// runs.partial.csv holds and run only the missing ones (without a partial file: a
        /// whole run). Put it in a batch script that may be requeued.
        #[arg(long)]
        resume: bool,
        /// The wall-clock limit of one run, in s: a run that takes longer is recorded as
        /// failed (runs.csv's failure column) and the sweep goes on; a run that does not
        /// return from an FMU call for twice as long ends the command (--resume goes on).
        #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
        run_timeout: Option<f64>,
    },
    /// Joins sweep shards into exactly the rows of the whole sweep; fails on a missing or
    /// repeated run.
    SweepMerge {
        /// The shards' folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Writes the report: every shipped scenario for every controller on both plants, regions
    /// of attraction, the network's lag, a robustness sweep and the paper's claims against the
    /// numbers (REPORT.md, results.json, figures).
    Report {
        /// Output folder.
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
        /// The controller FMU (default: $PRNN_COSIM_FMU_DIR/PrnnAbc.fmu, else
        /// target/fmu/PrnnAbc.fmu; `cargo xtask` builds and packages it).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// Scenario folder.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// The robustness sweep file.
        #[arg(long, default_value = "sweeps/robustness.toml")]
        robustness: PathBuf,
        /// Points per axis of the region-of-attraction grids.
        #[arg(long, default_value_t = 31)]
        roa_points: usize,
        /// A quick version (a few draws per sample, 5 x 5 grids, a short tuning sweep): every
        /// section and file, not the figures to quote.
        #[arg(long)]
        quick: bool,
    },
    /// The estimator's robustness sweep: seeded draws of model error (m_c, m, l each within
    /// +-50 % on its own), disturbance (none, constant, step or sine), sensor noise and initial
    /// angle, tracking (pi/30) sin t for 20 s, each run in process with the disturbance RLS
    /// (rls_mode 3) and the informed estimator (rls_mode 5, the FMU's default). Prints the share of
    /// runs whose final estimates of 1/l and 1/(l (m_c + m)) are closer to the truth than the
    /// controller's model, and writes DIR/runs.csv and DIR/summary.json.
    EstimatorSweep {
        /// Output folder.
        #[arg(long, default_value = "out/estimator-sweep")]
        out: PathBuf,
        /// Number of draws (each run with both estimators).
        #[arg(long, default_value_t = 1000)]
        runs: usize,
        /// Seed of the draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The largest amplitude of a sine disturbance in rad/s^2.
        #[arg(long, default_value_t = 0.2)]
        sine_amplitude: f64,
        /// The plant: analytic or rapier.
        #[arg(long, default_value = "analytic")]
        plant: PlantKind,
        /// Do not tell a noisy draw's estimator the noise (rls_noise keeps its default): the
        /// estimator then relies on its own estimate of the noise.
        #[arg(long)]
        untold_noise: bool,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<u32>,
    },
    /// Measures the cost of a control period piece by piece, the master's period against fmpy
    /// driving the same FMU, and optionally the wall time of a sweep.
    Bench {
        /// Also time this sweep file (e.g. sweeps/monte-carlo.toml) on all cores.
        #[arg(long)]
        sweep: Option<PathBuf>,
        /// Python with fmpy for the comparison (default: .venv/bin/python if present).
        #[arg(long)]
        python: Option<PathBuf>,
        /// The packaged FMI 2.0 PrnnAbc FMU to measure (default: the packaged PrnnAbc.fmu, see
        /// --help of run; `cargo xtask bench` packages it first).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// A folder with the performance anchors ref_law.c (a C period of the law),
        /// fmu_period.c (the period through the FMU's C ABI) and fmpy_loop.py (an fmpy closed
        /// loop): compiles and runs them alternately in this run and prints the ratios.
        #[arg(long, value_name = "DIR")]
        anchors: Option<PathBuf>,
        /// With --anchors: the sweep whose whole command is timed on one thread.
        #[arg(long, default_value = "sweeps/smoke.toml")]
        anchor_sweep: PathBuf,
        /// With --anchors: alternating rounds of the two C harnesses.
        #[arg(long, default_value_t = 5)]
        rounds: usize,
    },
}

/// Parses `NAME=VALUE` start values once into typed values, `parse` typing each by its
/// variable's declared type; an error names the `--start` it refuses.
pub fn parse_starts(
    starts: &[String],
    parse: impl Fn(&str, &str) -> Result<StartValue>,
) -> Result<Vec<(String, StartValue)>> {
    starts
        .iter()
        .map(|s| {
            let (name, text) = split_assignment(s)?;
            let value = parse(&name, &text).with_context(|| format!("--start {s}"))?;
            Ok((name, value))
        })
        .collect()
}

/// Parses the controller's `NAME=VALUE` start values ([`parse_starts`]), typed by the FMU's
/// variable table and checked each as the FMU checks it ([`check_controller_start`]), for
/// every controller alike.
pub fn parse_controller_starts(starts: &[String]) -> Result<Vec<(String, StartValue)>> {
    parse_starts(starts, |name, text| {
        let value = parse_controller_start(name, text)?;
        check_controller_start(name, &value)?;
        Ok(value)
    })
}

/// Where a command without `--fmu` gets the packaged FMUs: the installed `prnn-cosim` finds them
/// ([`Find`]), never building anything; `cargo xtask` packages them first.
pub trait FmuSource {
    /// The packaged FMU `file` (e.g. `PrnnAbc.fmu`) of FMI `version`.
    fn packaged(&self, file: &str, version: FmiVersion) -> Result<PathBuf>;

    /// Writes the shipped SSP closed loops and returns their paths: only the workspace can
    /// (`cargo xtask ssp`); by default an error that asks for an SSP file.
    fn write_shipped_ssp(&self) -> Result<Vec<PathBuf>> {
        bail!(
            "give an SSP file (`cargo xtask ssp` packages the FMUs and writes the shipped closed \
             loops into target/ssp)"
        )
    }
}

/// The installed program's source of FMUs: [`find_packaged`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Find;

impl FmuSource for Find {
    fn packaged(&self, file: &str, version: FmiVersion) -> Result<PathBuf> {
        find_packaged(file, version)
    }
}

/// The environment variable naming a folder with the packaged FMUs (FMI 2.0 ones in it, FMI 3.0
/// ones in its `fmi3/`).
pub const FMU_DIR_VAR: &str = "PRNN_COSIM_FMU_DIR";

/// The packaged FMU `file` (e.g. `PrnnAbc.fmu`) of FMI `version`: from `$PRNN_COSIM_FMU_DIR`,
/// else `target/fmu` of the working directory; an error that says what to pass if neither has
/// it.
pub fn find_packaged(file: &str, version: FmiVersion) -> Result<PathBuf> {
    let sub = |dir: PathBuf| match version {
        FmiVersion::V2 => dir.join(file),
        FmiVersion::V3 => dir.join("fmi3").join(file),
    };
    let mut tried = Vec::new();
    if let Some(dir) = std::env::var_os(FMU_DIR_VAR) {
        tried.push(sub(PathBuf::from(dir)));
    }
    tried.push(sub(PathBuf::from("target").join("fmu")));
    if let Some(found) = tried.iter().find(|p| p.is_file()) {
        return Ok(found.clone());
    }
    let looked: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
    bail!(
        "no packaged {file} (FMI {}) in {}: pass --fmu FILE, set {FMU_DIR_VAR} to a folder with \
         the packaged FMUs, or run `cargo xtask fmu` in the workspace",
        version.name(),
        looked.join(" or ")
    )
}

/// The controller FMU: `fmu` if given, else the packaged FMI 2.0 PrnnAbc.fmu from `source`.
fn controller_fmu(fmu: Option<PathBuf>, source: &dyn FmuSource) -> Result<PathBuf> {
    match fmu {
        Some(p) => Ok(p),
        None => source.packaged("PrnnAbc.fmu", FmiVersion::V2),
    }
}

/// The exit status of a command: an error is printed to stderr on one line, its causes joined
/// by ": " ("error: x.fmu is an FMI 1.0 FMU: ..."), and the status is 1.
pub fn exit_status(result: Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs a user command; without `--fmu`, the packaged FMUs come from `source`.
pub fn execute(command: UserCommand, source: &dyn FmuSource) -> Result<()> {
    match command {
        UserCommand::Demo {
            out,
            scenarios,
            fmu,
            fmu3,
        } => {
            let fmu = controller_fmu(fmu, source)?;
            let fmu3 = match fmu3 {
                Some(p) => p,
                None => source.packaged("PrnnAbc.fmu", FmiVersion::V3)?,
            };
            let started = std::time::Instant::now();
            let summaries = demo::run_all(&fmu, &scenarios, &PlantKind::ALL, &out, Some(&fmu3))?;
            print!("{}", demo::table(&summaries));
            println!(
                "{} scenarios x {} plants in {:.1} s, each through the FMI 2.0 and the FMI 3.0 FMU \
                 with identical results; CSV, PNG and summary.json in {}",
                summaries.len(),
                PlantKind::ALL.len(),
                started.elapsed().as_secs_f64(),
                out.display()
            );
            Ok(())
        }
        UserCommand::Run {
            scenario,
            fmu,
            plant,
            starts,
            out,
            log,
            controller,
            plant_fmu,
            allow_fall,
            json,
        } => {
            let sc = Scenario::load(&scenario)?;
            let sc = run::with_starts(&sc, &parse_controller_starts(&starts)?)?;
            let plants = match plant.as_deref() {
                None => vec![sc.plant.kind],
                Some("both") => PlantKind::ALL.to_vec(),
                Some(p) => vec![p
                    .parse()
                    .map_err(|_| anyhow::anyhow!("--plant {p}: use analytic, rapier or both"))?],
            };
            let fmu_path = controller_fmu(fmu, source)?;
            let fmu = import::Fmu::load(&fmu_path)?;
            let name = scenario
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            // Every controller on the one closed loop: the FMU as the scenario sets it (the
            // files NAME-PLANT.csv), or one of the master's (NAME-CONTROLLER-PLANT.csv).
            let (controller, stem) = match controller {
                Some(kind) => (
                    Controller::Kind(kind, Some(&fmu)),
                    format!("{name}-{}", kind.name()),
                ),
                None => (run::fmu_controller(&fmu, &name, log), name.clone()),
            };
            // The rows go to their files as they are made (bounded memory however long the
            // run), through temporary names renamed when every run has succeeded; the folder
            // is made with the first row, and removed again if a run fails and it is empty.
            let existed = out.exists();
            let result = (|| {
                if let Some(path) = plant_fmu {
                    anyhow::ensure!(
                        plant.is_none(),
                        "--plant and --plant-fmu exclude each other"
                    );
                    let plant_fmu = import::Fmu::load(&path)?;
                    let csv = out.join(format!("{stem}-fmu-{}.csv", plant_fmu.model_name));
                    let (r, stream) = streamed(&csv, &sc, |sink| {
                        run::run_controller_with_plant_fmu_into(
                            controller,
                            &plant_fmu,
                            &sc,
                            sc.plant.kind,
                            sink,
                        )
                    })?;
                    stream.finish()?;
                    let label = format!("plant FMU {}", plant_fmu.model_name);
                    report_runs(&name, &[(label, &r)], json)?;
                    eprintln!("wrote {}", csv.display());
                    return fail_on_fall(&name, &[(plant_fmu.model_name.clone(), &r)], allow_fall);
                }
                let mut runs = Vec::new();
                let mut streams = Vec::new();
                let mut written = Vec::new();
                for &kind in &plants {
                    let csv = out.join(format!("{stem}-{}.csv", kind.name()));
                    let (r, stream) = streamed(&csv, &sc, |sink| {
                        run::run_controller_into(controller, &sc, kind, sink)
                    })?;
                    runs.push(r);
                    streams.push(stream);
                    written.push(csv);
                }
                for stream in streams {
                    stream.finish()?;
                }
                let refs: Vec<_> = runs.iter().collect();
                let png = out.join(format!("{stem}.png"));
                output::plot(&png, &stem, &refs)?;
                written.push(png);
                let labelled: Vec<(String, &run::RunResult)> = runs
                    .iter()
                    .map(|r| (r.plant.name().to_string(), r))
                    .collect();
                report_runs(&name, &labelled, json)?;
                for f in &written {
                    eprintln!("wrote {}", f.display());
                }
                fail_on_fall(&name, &labelled, allow_fall)
            })();
            if result.is_err() && !existed {
                // Only an empty folder goes: a run that failed leaves nothing behind.
                let _ = std::fs::remove_dir(&out);
            }
            result
        }
        UserCommand::OpenLoop {
            fmu,
            input,
            output: out_csv,
            stop_time,
            step_size,
            starts,
            recording,
        } => {
            let fmu = import::Fmu::load(&fmu)?;
            let (columns, rows) = output::read_csv(&input)?;
            let table = open_loop::InputTable::new(columns, rows.clone())?;
            let stop = match stop_time {
                Some(s) => s,
                None => rows.last().map(|r| r[0]).context("empty input")?,
            };
            let recording = match recording {
                RecordingArg::Importer => open_loop::Recording::Importer,
                RecordingArg::Sampled => open_loop::Recording::Sampled,
            };
            // The rows go to the file as they are made (through a temporary name, renamed
            // when the run has succeeded): bounded memory however long the run.
            let csv = output::LazyCsv::new(&out_csv);
            open_loop::run_with(
                &fmu,
                &table,
                stop,
                step_size,
                &parse_starts(&starts, |name, text| fmu.parse_start(name, text))?,
                recording,
                &mut |columns| csv.start(columns),
                &mut |row| csv.row(row),
            )?;
            let rows = csv.finish()?;
            println!("wrote {} ({rows} rows)", out_csv.display());
            Ok(())
        }
        UserCommand::Sweep {
            file,
            out,
            threads,
            shard,
            shards,
            fmu,
            resume,
            run_timeout,
        } => {
            let sw = sweep::Sweep::load(&file)?;
            let shard = match shard {
                Some(s) => Some(s),
                None => sweep::Shard::from_env(|k| std::env::var(k).ok(), shards)?,
            };
            if let (Some(n), None) = (shards, shard) {
                bail!(
                    "--shards {n} without a shard index: neither JOB_COMPLETION_INDEX nor SLURM_ARRAY_TASK_ID is set; give --shard K/{n}"
                );
            }
            let needs_fmu = (0..sw.len()).any(|i| {
                sweep::run_scenario(&sw.values(i)).is_ok_and(|(k, _, _)| k.rls_mode().is_some())
            });
            let fmu = if needs_fmu {
                Some(controller_fmu(fmu, source)?)
            } else {
                None
            };
            let options = sweep::Options {
                threads: threads.map(|n| n as usize),
                shard,
                fmu,
                progress: true,
                resume,
                run_timeout: run_timeout.map(std::time::Duration::from_secs_f64),
            };
            let s = sweep::run(&sw, &out, &options)?;
            print_summary(&s, &out);
            if s.failed > 0 {
                bail!(
                    "{} of {} runs failed: their rows in {} say why (the failure column)",
                    s.failed,
                    s.runs,
                    out.join("runs.csv").display()
                );
            }
            Ok(())
        }
        UserCommand::EstimatorSweep {
            out,
            runs,
            seed,
            sine_amplitude,
            plant,
            untold_noise,
            threads,
        } => {
            if runs == 0 {
                bail!("--runs must be at least 1");
            }
            if !(sine_amplitude.is_finite() && sine_amplitude >= 0.0) {
                bail!("--sine-amplitude must be a finite value >= 0, got {sine_amplitude}");
            }
            let options = crate::studies::estimator_sweep::Options {
                runs,
                seed,
                sine_amplitude,
                plant,
                tell_noise: !untold_noise,
                threads: threads.map(|n| n as usize),
                progress: true,
            };
            let s = crate::studies::estimator_sweep::run(&options, &out)?;
            crate::studies::estimator_sweep::print(&s);
            println!(
                "wrote {} and {}",
                out.join("runs.csv").display(),
                out.join("summary.json").display()
            );
            Ok(())
        }
        UserCommand::SweepMerge { dirs, out } => {
            let s = sweep::merge(&dirs, &out)?;
            print_summary(&s, &out);
            Ok(())
        }
        UserCommand::Report {
            out,
            fmu,
            scenarios,
            robustness,
            roa_points,
            quick,
        } => {
            let options = crate::studies::report::Options {
                out,
                fmu: controller_fmu(fmu, source)?,
                scenarios,
                robustness,
                roa_points,
                quick,
            };
            let path = crate::studies::report::run(&options)?;
            println!("wrote {}", path.display());
            Ok(())
        }
        UserCommand::Ssp {
            file,
            out,
            stop_time,
            step_size,
            no_initial_exchange,
        } => {
            let Some(file) = file else {
                for ssp in source.write_shipped_ssp()? {
                    println!("wrote {}", ssp.display());
                }
                return Ok(());
            };
            let options = crate::master::ssp::Options {
                stop_time,
                step_size,
                no_initial_exchange,
                limits: crate::import::ImportLimits::configured(),
                progress: true,
            };
            let name = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "ssp".into());
            let csv = out.join(format!("{name}.csv"));
            // The rows go to the file as they are made: bounded memory however long the run.
            // Nothing is written before the system has passed its checks and is instantiated.
            let stream = output::LazyCsv::new(&csv);
            crate::master::ssp::run_with(
                &file,
                &options,
                &mut |columns| stream.start(columns),
                &mut |row| stream.row(row),
            )?;
            let rows = stream.finish()?;
            println!("wrote {} ({rows} rows)", csv.display());
            Ok(())
        }
        UserCommand::Bench {
            sweep,
            python,
            fmu,
            anchors,
            anchor_sweep,
            rounds,
        } => {
            let fmu = controller_fmu(fmu, source)?;
            crate::studies::bench::run(&fmu, sweep.as_deref(), python.as_deref())?;
            if let Some(dir) = anchors {
                let python = python.or_else(crate::studies::bench::default_python);
                crate::studies::bench::anchors(
                    &dir,
                    &fmu,
                    &anchor_sweep,
                    python.as_deref(),
                    rounds.max(1),
                )?;
            }
            Ok(())
        }
    }
}

/// A duration in s that is finite and above 0 (`--run-timeout`).
fn positive_seconds(text: &str) -> std::result::Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{text}: give a duration in s above 0")),
    }
}

/// How many rows of a streamed run stay in memory for its plot.
const PLOTTED_ROWS: usize = 20_000;

/// Runs `f` with its rows streamed to the CSV file `csv` (its folder made with the first row; a
/// progress bar on stderr for a run of 10^5 points or more); the run and its file, to be
/// finished when every run of the command has succeeded.
fn streamed(
    csv: &std::path::Path,
    scenario: &Scenario,
    f: impl FnOnce(&mut run::RowSink<'_>) -> Result<run::RunResult>,
) -> Result<(run::RunResult, output::LazyCsv)> {
    let points = scenario.steps() + 1;
    let bar = (points >= 100_000).then(|| {
        let b = indicatif::ProgressBar::new(points);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} points, {elapsed} elapsed, eta {eta}",
            )
            .expect("a valid template"),
        );
        b
    });
    let stream = output::LazyCsv::new(csv);
    let result = f(&mut run::RowSink {
        start: &mut |columns| stream.start(columns),
        row: &mut |row| {
            if let Some(b) = &bar {
                b.inc(1);
            }
            stream.row(row)
        },
        keep: PLOTTED_ROWS,
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok((result?, stream))
}

/// The first communication point at which the pole of `r` has fallen (|x1| reached pi/2, or the
/// state is no longer finite), in s.
pub fn fall_time(r: &run::RunResult) -> Option<f64> {
    r.fell_at
}

/// Prints the figures of the runs of scenario `name`, one row per (label, run): a table, or
/// with `json` one JSON object per run.
fn report_runs(name: &str, runs: &[(String, &run::RunResult)], json: bool) -> Result<()> {
    if json {
        let objects: Vec<_> = runs
            .iter()
            .map(|(label, r)| {
                serde_json::json!({
                    "scenario": name,
                    "plant": label,
                    "fell_at_s": fall_time(r),
                    "metrics": r.metrics,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&objects)?);
        return Ok(());
    }
    println!(
        "{:<20} {:<22} {:>9} {:>10} {:>9} {:>10} {:>11} {:>10} {:>11} {:>9}  result",
        "scenario",
        "plant",
        "settle/s",
        "overshoot%",
        "max|u|/N",
        "outside/s",
        "rms>5s/rad",
        "int u^2",
        "est. err %",
        "max|x1|"
    );
    for (label, r) in runs {
        let m = &r.metrics;
        let result = match fall_time(r) {
            Some(t) => format!("FELL at t = {t} s"),
            None => "balanced".to_string(),
        };
        println!(
            "{:<20} {:<22} {:>9.3} {:>10.3} {:>9.2} {:>10.3} {:>11.2e} {:>10.2} {:>11.2} {:>9.3}  {result}",
            name,
            label,
            m.settling_time,
            m.overshoot_percent,
            m.max_abs_u,
            m.time_outside_bound,
            m.rms_error_after_5s,
            m.integral_u2,
            m.final_estimate_error_percent,
            m.max_abs_x1
        );
    }
    Ok(())
}

/// Fails, naming the scenario, the plant and the time, if a pole fell and `allow_fall` is off.
fn fail_on_fall(name: &str, runs: &[(String, &run::RunResult)], allow_fall: bool) -> Result<()> {
    let fallen: Vec<String> = runs
        .iter()
        .filter_map(|(label, r)| fall_time(r).map(|t| format!("{label} at t = {t} s")))
        .collect();
    if fallen.is_empty() || allow_fall {
        return Ok(());
    }
    bail!(
        "{name}: the pole fell ({}; |x1| reached pi/2); pass --allow-fall to accept a fallen run",
        fallen.join(", ")
    )
}

fn print_summary(s: &sweep::Summary, out: &std::path::Path) {
    let part = s
        .shard
        .map(|sh| format!(" (shard {}/{})", sh.index, sh.count))
        .unwrap_or_default();
    println!(
        "{} of {} runs{part}, {} periods in {:.2} s ({:.3e} periods/s, {} threads)",
        s.runs, s.total_runs, s.periods, s.wall_time_s, s.periods_per_second, s.threads
    );
    println!(
        "{:<24} {:>6} {:>6} {:>9} {:>14}",
        "controller", "runs", "fell", "success", "mean rms>5s/rad"
    );
    for (name, c) in &s.controllers {
        println!(
            "{name:<24} {:>6} {:>6} {:>8.1}% {:>14.3e}",
            c.runs,
            c.fell,
            100.0 * c.success_rate,
            c.mean_rms_error_after_5s
        );
    }
    println!("wrote {}/runs.csv and summary.json", out.display());
}
