//! `prnn-cosim`: the co-simulation master of the prnn-abc workspace: scenario runs, open-loop
//! runs of any FMU, the demo, sweeps (also sharded on a batch system), their merge, the report
//! and the benchmarks.

use clap::Parser;
use prnn_cosim::cli::{execute, exit_status, Find, UserCommand};
use prnn_cosim::import::ImportLimits;

#[derive(Parser)]
#[command(
    name = "prnn-cosim",
    about = "Co-simulation master for the PRNN-ABC cart-pole controller FMU",
    version
)]
struct Cli {
    #[command(subcommand)]
    command: UserCommand,
    /// A limit every FMU and SSP file the command loads is held to, FIELD=VALUE (repeatable):
    /// max_unpacked_bytes (default 1073741824), max_ratio (1000), max_entries (10000),
    /// max_description_bytes (67108864), max_depth (256), max_variables (100000).
    #[arg(long = "import-limit", value_name = "FIELD=VALUE", global = true)]
    import_limits: Vec<String>,
}

fn main() -> std::process::ExitCode {
    restore_sigpipe();
    prnn_cosim::cleanup::on_interrupt();
    let cli = Cli::parse();
    let configured = (|| {
        let mut limits = ImportLimits::DEFAULT;
        for setting in &cli.import_limits {
            limits.set(setting)?;
        }
        ImportLimits::configure(limits)
    })();
    if let Err(e) = configured {
        return exit_status(Err(e));
    }
    exit_status(execute(cli.command, &Find))
}

/// A closed stdout (`prnn-cosim run ... --json | head`) ends the program quietly, as it ends
/// every Unix filter: Rust ignores SIGPIPE and would panic on the failed write instead.
#[cfg(unix)]
fn restore_sigpipe() {
    extern "C" {
        fn signal(signum: i32, handler: usize) -> usize;
    }
    const SIGPIPE: i32 = 13;
    const SIG_DFL: usize = 0;
    // SAFETY: installs the default action for SIGPIPE before any thread is started.
    unsafe {
        signal(SIGPIPE, SIG_DFL);
    }
}

/// Windows has no SIGPIPE.
#[cfg(not(unix))]
fn restore_sigpipe() {}
