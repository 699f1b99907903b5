//! prnn-cosim, the co-simulation master of prnn-abc: an FMI 2.0 and 3.0 importer
//! ([`fmi_import`], which depends on nothing above it), the master ([`master`]) with its
//! controllers and baselines, scenario files, runs, SSP, open loop, output (CSV, PNG), the demo,
//! sweeps, the report and the benchmarks. It never builds anything: the workspace's chores
//! (packaging the FMUs, their reference results, the soak run) are the `xtask` crate's, which
//! uses this one.
#![warn(missing_docs)]

pub mod archive;
pub mod bench;
pub mod cli;
pub mod controllers;
pub mod demo;
pub mod estimator_sweep;
pub mod evaluate;
pub mod fmi_import;
pub mod linear;
pub mod margins;
pub mod master;
pub mod open_loop;
pub mod output;
pub mod report;
pub mod roa;
pub mod run;
pub mod samples;
pub mod scenario;
pub mod ssp;
pub mod stats;
pub mod sweep;
pub mod unmodelled;
