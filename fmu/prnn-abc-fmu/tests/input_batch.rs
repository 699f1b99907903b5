//! The batch of Real inputs of a communication point after initialization, which the layer writes
//! straight into the model's input array: every input lands where its getter reads it and the
//! outputs follow it; a batch with one non-finite value among valid ones changes nothing and the
//! error names that variable.

use fmi_export::fmi2::api as f2;
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use fmi_export::CoSimModel;
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::{CStr, CString};
use std::sync::Mutex;

/// The inputs in an order other than the table's, so that a batch checks the slot of each.
const IN: [u32; 6] = [4, 0, 5, 2, 3, 1];
/// Distinct values for [`IN`].
const VALUES: [f64; 6] = [0.25, 0.125, -1.5, 3.0, 0.0625, -0.75];
/// `S1 = x1 - x1d`.
const S1: u32 = 14;

fn fmi2_initialized() -> fmi2Component {
    let guid = CString::new(M::guid()).unwrap();
    let functions = fmi2CallbackFunctions::silent();
    // SAFETY: valid strings and callbacks.
    let c = unsafe {
        f2::fmi2Instantiate::<M>(
            c"batch".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &functions,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    assert_eq!(
        f2::fmi2SetupExperiment::<M>(c, 0, 0.0, 0.0, 0, 0.0),
        FMI2_OK
    );
    assert_eq!(f2::fmi2EnterInitializationMode::<M>(c), FMI2_OK);
    assert_eq!(f2::fmi2ExitInitializationMode::<M>(c), FMI2_OK);
    c
}

fn get2(c: fmi2Component, vr: u32) -> f64 {
    let mut v = f64::NAN;
    // SAFETY: one-element arrays.
    assert_eq!(unsafe { f2::fmi2GetReal::<M>(c, &vr, 1, &mut v) }, FMI2_OK);
    v
}

fn set2(c: fmi2Component, vrs: &[u32], values: &[f64]) -> fmi2Status {
    assert_eq!(vrs.len(), values.len());
    // SAFETY: arrays of the given length.
    unsafe { f2::fmi2SetReal::<M>(c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
}

#[test]
fn a_batch_after_initialization_writes_every_input_where_its_getter_reads_it() {
    let c = fmi2_initialized();
    // An evaluation of the outputs first, so that a stale cache would show.
    let s1_before = get2(c, S1);
    assert_eq!(s1_before, 0.0);
    assert_eq!(set2(c, &IN, &VALUES), FMI2_OK);
    for (&vr, &v) in IN.iter().zip(&VALUES) {
        assert_eq!(get2(c, vr).to_bits(), v.to_bits(), "value reference {vr}");
    }
    // The batch read back at once, in table order.
    let table = [0u32, 1, 2, 3, 4, 5];
    let mut back = [f64::NAN; 6];
    // SAFETY: arrays of length 6.
    let s = unsafe { f2::fmi2GetReal::<M>(c, table.as_ptr(), 6, back.as_mut_ptr()) };
    assert_eq!(s, FMI2_OK);
    assert_eq!(back, [0.125, -0.75, 3.0, 0.0625, 0.25, -1.5]);
    // The outputs are those of the new inputs: S1 = x1 - x1d.
    assert_eq!(get2(c, S1), 0.125 - 0.0625);
    // A second batch over the first, then a step: the model runs on what was written.
    let again: Vec<f64> = VALUES.iter().map(|v| 2.0 * v).collect();
    assert_eq!(set2(c, &IN, &again), FMI2_OK);
    for (&vr, &v) in IN.iter().zip(&again) {
        assert_eq!(get2(c, vr), v, "value reference {vr}");
    }
    assert_eq!(f2::fmi2DoStep::<M>(c, 0.0, 1e-3, 1), FMI2_OK);
    for (&vr, &v) in IN.iter().zip(&again) {
        assert_eq!(get2(c, vr), v, "value reference {vr} after the step");
    }
    f2::fmi2FreeInstance::<M>(c);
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
    let set = |values: &[f64]| {
        // SAFETY: arrays of the given length.
        unsafe { f3::fmi3SetFloat64::<M>(c, IN.as_ptr(), 6, values.as_ptr(), 6) }
    };
    let get = || {
        let mut out = [f64::NAN; 6];
        // SAFETY: arrays of the given length.
        let s = unsafe { f3::fmi3GetFloat64::<M>(c, IN.as_ptr(), 6, out.as_mut_ptr(), 6) };
        assert_eq!(s, FMI3_OK);
        out
    };
    assert_eq!(set(&VALUES), FMI3_OK);
    assert_eq!(get(), VALUES);
    let mut s1 = f64::NAN;
    // SAFETY: one-element arrays.
    assert_eq!(
        unsafe { f3::fmi3GetFloat64::<M>(c, &S1, 1, &mut s1, 1) },
        FMI3_OK
    );
    // The fourth value of the batch, x2_dot (value reference 2), is NaN; the others are valid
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
        unsafe { f3::fmi3GetFloat64::<M>(c, &S1, 1, &mut s1_after, 1) },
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
