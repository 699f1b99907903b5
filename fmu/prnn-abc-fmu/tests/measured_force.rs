//! The measured force across the FMI boundary: `u_applied` takes a non-finite value as "not
//! measured" (every other Real input rejects it), and with `force_source = input` the first step
//! that lacks a measurement returns a warning and says so once through the logger, naming the
//! variable; with `force_source = command` such a value changes nothing. `force_source` is
//! tunable. The estimator's arithmetic is tested in the controller crate
//! (`fmu/prnn-abc/tests/measured_force.rs`).

use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use fmi_export::CoSimModel;
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::{CStr, CString};
use std::sync::Mutex;

/// The messages an instance logged, with their status, behind its instance environment.
type Log = Mutex<Vec<(fmi3Status, String)>>;

unsafe extern "C" fn record(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    _category: fmi3String,
    message: fmi3String,
) {
    // SAFETY: the environment is the test's `Log`, the message a C string.
    let (log, message) = unsafe { (&*(env as *const Log), CStr::from_ptr(message)) };
    log.lock()
        .unwrap()
        .push((status, message.to_string_lossy().into_owned()));
}

fn vr(name: &str) -> u32 {
    M::variable_by_name(name).unwrap().vr
}

/// An instance in step mode with `force_source` = `source` (0 command, 1 input), logging on.
fn instance(log: &Log, source: i64) -> fmi3Instance {
    let token = CString::new(M::guid()).unwrap();
    // SAFETY: valid strings; the environment outlives the instance.
    let c = unsafe {
        f3::fmi3InstantiateCoSimulation::<M>(
            c"measured".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            1,
            0,
            0,
            std::ptr::null(),
            0,
            log as *const Log as fmi3InstanceEnvironment,
            Some(record),
            None,
        )
    };
    assert!(!c.is_null());
    assert_eq!(
        f3::fmi3EnterInitializationMode::<M>(c, 0, 0.0, 0.0, 0, 0.0),
        FMI3_OK
    );
    // SAFETY: one-element arrays.
    unsafe {
        assert_eq!(
            f3::fmi3SetInt64::<M>(c, &vr("force_source"), 1, &source, 1),
            FMI3_OK
        );
        assert_eq!(f3::fmi3SetFloat64::<M>(c, &vr("x1"), 1, &0.1, 1), FMI3_OK);
    }
    assert_eq!(f3::fmi3ExitInitializationMode::<M>(c), FMI3_OK);
    c
}

/// Sets `x1` and `u_applied` and steps from `t`: the statuses of the set and the step.
fn period(c: fmi3Instance, t: f64, x1: f64, u_applied: f64) -> (fmi3Status, fmi3Status) {
    let vrs = [vr("x1"), vr("u_applied")];
    let values = [x1, u_applied];
    let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
    // SAFETY: arrays of the given lengths, valid output pointers.
    unsafe {
        let set = f3::fmi3SetFloat64::<M>(c, vrs.as_ptr(), 2, values.as_ptr(), 2);
        let step = f3::fmi3DoStep::<M>(
            c,
            t,
            1e-3,
            1,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        );
        (set, step)
    }
}

fn warnings(log: &Log) -> Vec<String> {
    log.lock()
        .unwrap()
        .iter()
        .filter(|(s, _)| *s == FMI3_WARNING)
        .map(|(_, m)| m.clone())
        .collect()
}

#[test]
fn a_missing_measurement_with_force_source_input_warns_once_and_names_u_applied() {
    let log: Log = Mutex::new(Vec::new());
    let c = instance(&log, 1);
    let mut statuses = Vec::new();
    for k in 0..20 {
        let u_applied = match k {
            5..=7 => f64::NAN,
            12 => f64::INFINITY,
            _ => 0.5,
        };
        statuses.push(period(c, k as f64 * 1e-3, 0.1 - 1e-4 * k as f64, u_applied));
    }
    for (k, &(set, step)) in statuses.iter().enumerate() {
        assert_eq!(
            set, FMI3_OK,
            "set at {k}: a non-finite u_applied is accepted"
        );
        let expected = if k == 5 { FMI3_WARNING } else { FMI3_OK };
        assert_eq!(step, expected, "step at {k}");
    }
    let w = warnings(&log);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("u_applied") && w[0].contains("force_source = input"),
        "{w:?}"
    );
    f3::fmi3FreeInstance::<M>(c);
}

#[test]
fn with_force_source_command_a_missing_measurement_changes_nothing() {
    let log: Log = Mutex::new(Vec::new());
    let (a, b) = (instance(&log, 0), instance(&log, 0));
    let out = [vr("u"), vr("theta2_hat"), vr("d_hat")];
    for k in 0..50 {
        let x1 = 0.1 - 1e-4 * k as f64;
        let t = k as f64 * 1e-3;
        assert_eq!(period(a, t, x1, f64::NAN), (FMI3_OK, FMI3_OK));
        assert_eq!(period(b, t, x1, 3.0), (FMI3_OK, FMI3_OK));
    }
    let (mut va, mut vb) = ([0.0; 3], [0.0; 3]);
    // SAFETY: arrays of the given lengths.
    unsafe {
        assert_eq!(
            f3::fmi3GetFloat64::<M>(a, out.as_ptr(), 3, va.as_mut_ptr(), 3),
            FMI3_OK
        );
        assert_eq!(
            f3::fmi3GetFloat64::<M>(b, out.as_ptr(), 3, vb.as_mut_ptr(), 3),
            FMI3_OK
        );
    }
    assert_eq!(va.map(f64::to_bits), vb.map(f64::to_bits));
    assert!(warnings(&log).is_empty());
    f3::fmi3FreeInstance::<M>(a);
    f3::fmi3FreeInstance::<M>(b);
}

#[test]
fn every_other_input_still_rejects_a_non_finite_value() {
    let log: Log = Mutex::new(Vec::new());
    let c = instance(&log, 1);
    for name in ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"] {
        // SAFETY: one-element arrays.
        let s = unsafe { f3::fmi3SetFloat64::<M>(c, &vr(name), 1, &f64::NAN, 1) };
        assert_eq!(s, FMI3_ERROR, "{name}");
    }
    f3::fmi3FreeInstance::<M>(c);
}

#[test]
fn force_source_is_tunable_in_step_mode_and_checks_its_items() {
    let log: Log = Mutex::new(Vec::new());
    let c = instance(&log, 0);
    let fs = vr("force_source");
    let get = || {
        let mut v = -1i64;
        // SAFETY: one-element arrays.
        assert_eq!(
            unsafe { f3::fmi3GetInt64::<M>(c, &fs, 1, &mut v, 1) },
            FMI3_OK
        );
        v
    };
    assert_eq!(period(c, 0.0, 0.1, 0.0), (FMI3_OK, FMI3_OK));
    // SAFETY: one-element arrays.
    assert_eq!(unsafe { f3::fmi3SetInt64::<M>(c, &fs, 1, &1, 1) }, FMI3_OK);
    assert_eq!(get(), 1);
    // SAFETY: one-element arrays.
    assert_eq!(
        unsafe { f3::fmi3SetInt64::<M>(c, &fs, 1, &2, 1) },
        FMI3_ERROR
    );
    assert_eq!(get(), 1, "a rejected value changes nothing");
    let errors: Vec<_> = log
        .lock()
        .unwrap()
        .iter()
        .filter(|(s, _)| *s == FMI3_ERROR)
        .map(|(_, m)| m.clone())
        .collect();
    assert!(
        errors.iter().any(|m| m.contains("force_source")),
        "{errors:?}"
    );
    f3::fmi3FreeInstance::<M>(c);
}
