//! `prnn-cosim`: the co-simulation master of the prnn-abc workspace: scenario runs, open-loop
//! runs of any FMU, the demo, sweeps (also sharded on a batch system), their merge, the report
//! and the benchmarks.

use clap::Parser;
use prnn_cosim::cli::{execute, exit_status, Find, UserCommand};

#[derive(Parser)]
#[command(
    name = "prnn-cosim",
    about = "Co-simulation master for the PRNN-ABC cart-pole controller FMU",
    version
)]
struct Cli {
    #[command(subcommand)]
    command: UserCommand,
}

fn main() -> std::process::ExitCode {
    restore_sigpipe();
    prnn_cosim::cleanup::on_interrupt();
    exit_status(execute(Cli::parse().command, &Find))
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
