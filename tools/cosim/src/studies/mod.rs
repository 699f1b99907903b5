//! The studies: what runs the master many times and reads the results. The demo over every
//! scenario, sweeps and their samples, their statistics, region-of-attraction maps, loop
//! margins, the estimator sweep, the comparison report and the benchmarks. They stand on the
//! master and the controllers; nothing below uses them.

pub mod bench;
pub mod demo;
pub mod estimator_sweep;
pub mod margins;
pub mod report;
pub mod roa;
pub mod samples;
pub mod stats;
pub mod sweep;
