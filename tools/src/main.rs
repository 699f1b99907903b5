//! `cargo xtask`: the workspace's commands: the demo, packaging, scenario runs, open-loop runs of
//! any FMU, the rapier agreement table and the controller-core closed loop.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, MetricsAccumulator, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams};
use std::path::PathBuf;
use xtask::scenario::{PlantKind, Scenario};
use xtask::{demo, fmi2_import, open_loop, output, package, run};

#[derive(Parser)]
#[command(about = "Commands of the prnn-abc workspace", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Builds and packages the FMU, runs every scenario with both plants through it, writes
    /// out/demo/ (CSV, PNG, summary.json) and prints the table.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Scenario folder.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
    },
    /// Builds the controller in release and writes target/fmu/PrnnAbc.fmu.
    Fmu,
    /// Runs one scenario with a chosen FMU and plant; writes CSV and PNG.
    Run {
        /// The scenario file.
        scenario: PathBuf,
        /// The controller FMU (default: the packaged PrnnAbc.fmu, built if missing).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// The plant: analytic, rapier or both (default: the scenario's).
        #[arg(long)]
        plant: Option<String>,
        /// A start value that overrides the scenario's, e.g. --start c1=4 (repeatable).
        #[arg(long = "start", value_name = "NAME=VALUE")]
        starts: Vec<String>,
        /// Output folder.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
        /// Pass on every log message of the FMU (warnings and errors are always passed on).
        #[arg(long)]
        log: bool,
    },
    /// Runs any FMI 2.0 Co-Simulation FMU in open loop with inputs from a CSV file (time column
    /// then one column per input, linearly interpolated) and writes its outputs as CSV.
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
    },
    /// Prints the agreement of the rapier plant with the analytic model (dt x substeps).
    RapierTable,
    /// Measures the cost of a control period: controller core, FMI functions in process, the
    /// packaged shared library through the importer, and both plants.
    Bench,
    /// Soak test: a very long closed loop through the FMI functions (default 10^8 periods of
    /// 1 ms, about 28 simulated hours); fails on a NaN, a bound violation, non-physical estimates
    /// or an unbounded covariance.
    Soak {
        /// Control periods.
        #[arg(long, default_value_t = 100_000_000)]
        periods: u64,
    },
    /// Runs the controller core in closed loop with the analytic plant (no FMU) and prints its
    /// metrics.
    ClosedLoop,
}

fn parse_starts(starts: &[String]) -> Result<Vec<(String, String)>> {
    starts
        .iter()
        .map(|s| match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                Ok((k.trim().to_string(), v.trim().to_string()))
            }
            _ => bail!("--start {s}: expected NAME=VALUE"),
        })
        .collect()
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Demo { out, scenarios } => {
            let fmu = package::build_fmu()?;
            let started = std::time::Instant::now();
            let summaries = demo::run_all(&fmu, &scenarios, &PlantKind::ALL, &out)?;
            print!("{}", demo::table(&summaries));
            println!(
                "{} scenarios x {} plants in {:.1} s; CSV, PNG and summary.json in {}",
                summaries.len(),
                PlantKind::ALL.len(),
                started.elapsed().as_secs_f64(),
                out.display()
            );
            Ok(())
        }
        Command::Fmu => {
            println!("{}", package::build_fmu()?.display());
            Ok(())
        }
        Command::Run {
            scenario,
            fmu,
            plant,
            starts,
            out,
            log,
        } => {
            let sc = Scenario::load(&scenario)?;
            let starts = parse_starts(&starts)?;
            let fmu_path = match fmu {
                Some(p) => p,
                None => package::build_fmu()?,
            };
            let plants = match plant.as_deref() {
                None => vec![sc.plant.kind],
                Some("both") => PlantKind::ALL.to_vec(),
                Some(p) => vec![p.parse()?],
            };
            let fmu = fmi2_import::Fmu::load(&fmu_path)?;
            std::fs::create_dir_all(&out)?;
            let name = scenario
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            let mut runs = Vec::new();
            for kind in plants {
                let r = run::run_scenario(&fmu, &sc, &name, kind, &starts, log)?;
                let csv = out.join(format!("{name}-{}.csv", kind.name()));
                output::write_csv(&csv, &r.columns, &r.rows)?;
                println!("{} ({}): {:?}", name, kind.name(), r.metrics);
                println!("  wrote {}", csv.display());
                runs.push(r);
            }
            let refs: Vec<_> = runs.iter().collect();
            let png = out.join(format!("{name}.png"));
            output::plot(&png, &name, &refs)?;
            println!("  wrote {}", png.display());
            Ok(())
        }
        Command::OpenLoop {
            fmu,
            input,
            output: out_csv,
            stop_time,
            step_size,
            starts,
        } => {
            let fmu = fmi2_import::Fmu::load(&fmu)?;
            let (columns, rows) = output::read_csv(&input)?;
            let table = open_loop::InputTable::new(columns, rows.clone())?;
            let stop = match stop_time {
                Some(s) => s,
                None => rows.last().map(|r| r[0]).context("empty input")?,
            };
            let (columns, rows) =
                open_loop::run(&fmu, &table, stop, step_size, &parse_starts(&starts)?)?;
            output::write_csv(&out_csv, &columns, &rows)?;
            println!("wrote {} ({} rows)", out_csv.display(), rows.len());
            Ok(())
        }
        Command::Soak { periods } => {
            let r = xtask::soak::soak(periods)?;
            println!("{r:#?}");
            Ok(())
        }
        Command::Bench => xtask::bench::run(&package::build_fmu()?),
        Command::RapierTable => {
            rapier_table();
            Ok(())
        }
        Command::ClosedLoop => closed_loop(),
    }
}

fn closed_loop() -> Result<()> {
    let h = 1e-3;
    let sine = ReferenceSignal::Sine {
        amplitude: std::f64::consts::PI / 30.0,
        omega: 1.0,
    };
    let cases = [
        (
            "regulation 0.2 rad, 10 N",
            0.2,
            10.0,
            ReferenceSignal::Constant(0.0),
        ),
        (
            "regulation 0.5 rad, 10 N",
            0.5,
            10.0,
            ReferenceSignal::Constant(0.0),
        ),
        (
            "regulation 1.0 rad, 30 N",
            1.0,
            30.0,
            ReferenceSignal::Constant(0.0),
        ),
        ("tracking (pi/30) sin t, 4 N", 0.0, 4.0, sine),
    ];
    println!(
        "{:<30} {:>10} {:>12} {:>10} {:>12}",
        "case", "settle/s", "overshoot/%", "max|u|/N", "rms>5s/rad"
    );
    for (name, x1_0, bound, reference) in cases {
        let mut params = ControllerParams {
            u_min: -bound,
            u_max: bound,
            ..ControllerParams::default()
        };
        params.rls.mode = RlsMode::Off;
        let mut controller = Controller::new(params)?;
        let x0 = CartPoleState {
            x1: x1_0,
            ..CartPoleState::default()
        };
        let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
        let mut acc = MetricsAccumulator::new(h, 5.0, (-bound, bound));
        run_closed_loop(
            &mut controller,
            &mut plant,
            h,
            15_000,
            |t| reference.at(t),
            |_| 0.0,
            |r| acc.add(r.t, r.outputs.terms.s1, r.state.x1, r.outputs.u),
        );
        let m = acc.finish(15.0);
        println!(
            "{:<30} {:>10.3} {:>12.4} {:>10.3} {:>12.3e}",
            name, m.settling_time, m.overshoot_percent, m.max_abs_u, m.rms_error
        );
    }
    Ok(())
}

fn rapier_table() {
    use plant_rapier::agreement::{closed_loop, open_loop, OpenLoopForce};
    use plant_rapier::RapierSettings;
    let params = ModelParams::default();
    println!("x1(0) = 0.1 rad, 2 s open loop (10 s closed loop), plant step 1 ms, reference RK4 at 20 us");
    println!(
        "| dt/ms | substeps | free fall max abs dx1 /rad | u=2sin(5t) max abs dx1 /rad | closed loop max abs dx1 /rad | free fall max abs dxc /m | time/step /us |"
    );
    println!("|---|---|---|---|---|---|---|");
    for dt in [1e-3, 5e-4] {
        for substeps in [1, 2, 4, 8, 16] {
            let settings = RapierSettings {
                dt,
                substeps,
                ..RapierSettings::default()
            };
            let free = open_loop(params, settings, 0.1, OpenLoopForce::FreeFall, 1e-3, 2.0);
            let sine = OpenLoopForce::Sine {
                amplitude: 2.0,
                omega: 5.0,
            };
            let forced = open_loop(params, settings, 0.1, sine, 1e-3, 2.0);
            let closed = closed_loop(params, settings, 0.1, 1e-3, 10.0);
            println!(
                "| {:.1} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.1} |",
                dt * 1e3,
                substeps,
                free.max_angle_error,
                forced.max_angle_error,
                closed.max_angle_error,
                free.max_cart_error,
                free.time_per_step * 1e6
            );
        }
    }
}
