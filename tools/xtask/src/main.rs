//! `cargo xtask`: the master's user commands (as `prnn-cosim`: the demo, scenario runs, open-loop
//! runs of any FMU, sweeps, their merge, the report, the benchmarks) and the workspace's chores:
//! packaging, the soak run, the rapier agreement table and the controller-core closed loop.

use anyhow::Result;
use clap::{Parser, Subcommand};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, MetricsAccumulator, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams};
use prnn_cosim::cli::{execute, exit_status, FmuSource, UserCommand};
use prnn_cosim::import::FmiVersion;
use std::cell::Cell;
use std::path::PathBuf;
use xtask::package;

#[derive(Parser)]
#[command(about = "Commands of the prnn-abc workspace", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The master's user commands (the same as the `prnn-cosim` binary's).
    #[command(flatten)]
    User(UserCommand),
    /// Builds and packs every FMU (target/fmu, target/fmu/fmi3), with binaries for x86-64
    /// Linux, x86-64 Windows and aarch64 Linux, and writes the SSP closed loops (target/ssp).
    Fmu {
        /// Only this machine's binary (x86-64 Linux): no cross builds.
        #[arg(long)]
        host_only: bool,
    },
    /// Builds the PrnnAbc FMI 2.0 Windows DLL with the panic guard's fault injection, for its
    /// tests (target/fault-injection/prnn_abc_fmu.dll); it is never packed into an FMU.
    FaultDll,
    /// Prints the agreement of the rapier plant with the analytic model (dt x substeps).
    RapierTable,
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

/// The workspace's source of FMUs for the master's commands: it packages them (once per
/// command) into target/fmu and target/fmu/fmi3.
#[derive(Default)]
struct Build {
    built: Cell<bool>,
}

impl Build {
    fn ensure_built(&self) -> Result<()> {
        if !self.built.get() {
            package::build_fmu(false)?;
            self.built.set(true);
        }
        Ok(())
    }
}

impl FmuSource for Build {
    fn packaged(&self, file: &str, version: FmiVersion) -> Result<PathBuf> {
        self.ensure_built()?;
        Ok(package::out_dir(version).join(file))
    }

    fn write_shipped_ssp(&self) -> Result<Vec<PathBuf>> {
        self.ensure_built()?;
        package::write_shipped_ssp()
    }
}

fn main() -> std::process::ExitCode {
    exit_status(run(Cli::parse().command))
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::User(command) => execute(command, &Build::default()),
        Command::FaultDll => {
            println!("{}", package::build_fault_dll()?.display());
            Ok(())
        }
        Command::Fmu { host_only } => {
            println!("{}", package::build_fmu(host_only)?.display());
            for ssp in package::write_shipped_ssp()? {
                println!("{}", ssp.display());
            }
            Ok(())
        }
        Command::Soak { periods } => {
            let r = xtask::soak::soak(periods)?;
            println!("{r:#?}");
            Ok(())
        }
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
