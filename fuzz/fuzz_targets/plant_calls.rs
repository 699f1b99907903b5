//! The FMI 2.0 and 3.0 functions of CartPole, the analytic plant, driven by the call-sequence fuzzer of
//! `driver.rs` (its module documentation lists the calls and the invariants).
#![no_main]

type M = cart_pole_fmu::CartPoleModel;

fmi_export::export_fmi2!(cart_pole_fmu::CartPoleModel);
fmi_export::export_fmi3!(cart_pole_fmu::CartPoleModel);

use fmi2_exports as f2;
use fmi3_exports as f3;

#[path = "driver.rs"]
mod driver;

libfuzzer_sys::fuzz_target!(|data: &[u8]| driver::run(data));
