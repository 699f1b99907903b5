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
    exit_status(execute(Cli::parse().command, &Find))
}
