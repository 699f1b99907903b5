//! The batch of Real inputs of a communication point after initialization, which the layer writes
//! straight into the model's input array: every input lands where its getter reads it and the
//! outputs follow it; a batch with one non-finite value among valid ones changes nothing and the
//! error names that variable.

use fmu_testing::harness;

use fmi_export::fmi2::api as f2;
use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use fmi_export::CoSimModel;
use harness::{vr, Fmi, V2};
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::{CStr, CString};
use std::sync::Mutex;

/// The inputs in the table's order.
const TABLE: [&str; 6] = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"];
/// The inputs in an order other than the table's, so that a batch checks the slot of each.
const SHUFFLED: [&str; 6] = ["x1d_dot", "x1", "x1d_ddot", "x2_dot", "x1d", "x2"];
/// Distinct values for [`SHUFFLED`].
const VALUES: [f64; 6] = [0.25, 0.125, -1.5, 3.0, 0.0625, -0.75];

fn vrs(names: [&str; 6]) -> [u32; 6] {
    names.map(vr::<M>)
}

#[test]
fn a_batch_after_initialization_writes_every_input_where_its_getter_reads_it() {
    let (shuffled, s1) = (vrs(SHUFFLED), vr::<M>("S1"));
    let mut fmu = V2::<M>::new();
    assert!(fmu.exit_init());
    // An evaluation of the outputs first, so that a stale cache would show.
    assert_eq!(fmu.get(&[s1]), [0.0]);
    assert!(fmu.set(&shuffled, &VALUES));
    for (&vr, &v) in shuffled.iter().zip(&VALUES) {
        assert_eq!(
            fmu.get(&[vr])[0].to_bits(),
            v.to_bits(),
            "value reference {vr}"
        );
    }
    // The batch read back at once, in table order.
    assert_eq!(
        fmu.get(&vrs(TABLE)),
        [0.125, -0.75, 3.0, 0.0625, 0.25, -1.5]
    );
    // The outputs are those of the new inputs: S1 = x1 - x1d.
    assert_eq!(fmu.get(&[s1]), [0.125 - 0.0625]);
    // A second batch over the first, then a step: the model runs on what was written.
    let again: Vec<f64> = VALUES.iter().map(|v| 2.0 * v).collect();
    assert!(fmu.set(&shuffled, &again));
    assert_eq!(fmu.get(&shuffled), again);
    assert!(fmu.step(0.0, 1e-3));
    assert_eq!(fmu.get(&shuffled), again, "after the step");
    f2::fmi2FreeInstance::<M>(fmu.0);
}

/// The messages an FMI 3.0 instance logged, behind its instance environment.
type Log = Mutex<Vec<String>>;

unsafe extern "C" fn record(
    env: fmi3InstanceEnvironment,
    _status: fmi3Status,
    _category: fmi3String,
    message: fmi3String,
) {
    // SAFETY: the environment is the test's `Log`, the message a C string.
    let (log, message) = unsafe { (&*(env as *const Log), CStr::from_ptr(message)) };
    log.lock()
        .unwrap()
        .push(message.to_string_lossy().into_owned());
}

#[test]
fn a_batch_with_one_nan_changes_nothing_and_names_the_variable() {
    let log: Log = Mutex::new(Vec::new());
    let token = CString::new(M::guid()).unwrap();
    // SAFETY: valid strings; the environment outlives the instance.
    let c = unsafe {
        f3::fmi3InstantiateCoSimulation::<M>(
            c"batch".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            0,
            0,
            std::ptr::null(),
            0,
            &log as *const Log as fmi3InstanceEnvironment,
            Some(record),
            None,
        )
    };
    assert!(!c.is_null());
    assert_eq!(
        f3::fmi3EnterInitializationMode::<M>(c, 0, 0.0, 0.0, 0, 0.0),
        FMI3_OK
    );
    assert_eq!(f3::fmi3ExitInitializationMode::<M>(c), FMI3_OK);
    let (shuffled, s1_vr) = (vrs(SHUFFLED), vr::<M>("S1"));
    let set = |values: &[f64]| {
        // SAFETY: arrays of the given length.
        unsafe { f3::fmi3SetFloat64::<M>(c, shuffled.as_ptr(), 6, values.as_ptr(), 6) }
    };
    let get = || {
        let mut out = [f64::NAN; 6];
        // SAFETY: arrays of the given length.
        let s = unsafe { f3::fmi3GetFloat64::<M>(c, shuffled.as_ptr(), 6, out.as_mut_ptr(), 6) };
        assert_eq!(s, FMI3_OK);
        out
    };
    assert_eq!(set(&VALUES), FMI3_OK);
    assert_eq!(get(), VALUES);
    let mut s1 = f64::NAN;
    // SAFETY: one-element arrays.
    assert_eq!(
        unsafe { f3::fmi3GetFloat64::<M>(c, &s1_vr, 1, &mut s1, 1) },
        FMI3_OK
    );
    // The fourth value of the batch, x2_dot, is NaN; the others are valid
    // and differ from what was set.
    let mut bad: Vec<f64> = VALUES.iter().map(|v| v + 1.0).collect();
    bad[3] = f64::NAN;
    assert!(log.lock().unwrap().is_empty());
    assert_eq!(set(&bad), FMI3_ERROR);
    let messages = log.lock().unwrap().clone();
    assert!(
        messages
            .iter()
            .any(|m| m.contains("x2_dot = NaN") && m.contains("finite")),
        "{messages:?}"
    );
    // Nothing was written: the inputs and the outputs are those of the valid batch.
    assert_eq!(get(), VALUES);
    let mut s1_after = f64::NAN;
    // SAFETY: one-element arrays.
    assert_eq!(
        unsafe { f3::fmi3GetFloat64::<M>(c, &s1_vr, 1, &mut s1_after, 1) },
        FMI3_OK
    );
    assert_eq!(s1_after.to_bits(), s1.to_bits());
    // An infinity at the end of a batch likewise.
    let mut inf = bad.clone();
    inf[3] = 0.5;
    inf[5] = f64::INFINITY;
    assert_eq!(set(&inf), FMI3_ERROR);
    assert!(log.lock().unwrap().iter().any(|m| m.contains("x2 = inf")));
    assert_eq!(get(), VALUES);
    f3::fmi3FreeInstance::<M>(c);
}
