//! prnn-cosim, the co-simulation master of prnn-abc, floors from the bottom: the FMI 2.0 and
//! 3.0 importer ([`import`], the crate fmi-import, with [`cleanup`], what an interrupt removes),
//! scenario files ([`scenario`]), the controllers
//! behind one interface ([`baselines`]: PRNN-ABC through the FMU and the baselines), the one
//! closed loop and what runs it ([`master`]: runs, SSP, open loop, lockstep evaluations, the
//! plant with unmodelled dynamics, output as CSV and PNG), then the studies (the demo, sweeps,
//! the report, the benchmarks) and the commands ([`cli`]). It never builds anything: the
//! workspace's chores (packaging the FMUs, their reference results, the soak run) are the
//! `xtask` crate's, which uses this one.
#![warn(missing_docs)]

pub mod baselines;
pub use fmi_import::cleanup;
pub mod cli;
pub use fmi_import as import;
pub mod master;
pub mod scenario;
pub mod studies;
