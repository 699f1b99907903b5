//! The rules of the layer's batch access that an importer meets first, in process: a value of
//! another type is refused by value reference, an output is never set, an output has no value
//! before initialization (FMI 3.0's Instantiated), and a batch longer than the layer's fast path
//! is written whole, in order. Each test names the rule of `fmi-export/src/access.rs` it holds.

use fmu_testing::harness;

use fmi_export::fmi2::api as f2;
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use harness::{vr, Fmi, V2, V3};
use prnn_abc_fmu::PrnnAbcModel as M;

/// A Real getter of FMI 2.0 on `vrs`: its status.
fn get_real2(c: fmi2Component, vrs: &[u32]) -> fmi2Status {
    let mut out = vec![f64::NAN; vrs.len()];
    // SAFETY: arrays of the given length.
    unsafe { f2::fmi2GetReal::<M>(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
}

#[test]
fn a_real_getter_refuses_the_value_reference_of_an_enumeration() {
    // Access::accepts: the Real getter serves Real variables only.
    let fmu = V2::<M>::new();
    assert_eq!(get_real2(fmu.0, &[vr::<M>("x1")]), FMI2_OK);
    assert_eq!(get_real2(fmu.0, &[vr::<M>("rls_mode")]), FMI2_ERROR);
    f2::fmi2FreeInstance::<M>(fmu.0);
}

#[test]
fn an_output_is_never_set_in_either_version_before_or_after_initialization() {
    // check_settable: (Causality::Output, _).
    let u = vr::<M>("u");
    let mut v2 = V2::<M>::new();
    assert!(!v2.set(&[u], &[1.0]), "FMI 2.0, initialization mode");
    assert!(v2.exit_init());
    assert!(!v2.set(&[u], &[1.0]), "FMI 2.0, step mode");
    f2::fmi2FreeInstance::<M>(v2.0);
    let mut v3 = V3::<M>::new();
    assert!(!v3.set(&[u], &[1.0]), "FMI 3.0, initialization mode");
    assert!(v3.exit_init());
    assert!(!v3.set(&[u], &[1.0]), "FMI 3.0, step mode");
    f3::fmi3FreeInstance::<M>(v3.0);
}

#[test]
fn an_output_has_no_value_before_initialization_in_fmi3() {
    // check_gettable: in Instantiated only variables with a start value have one.
    let c = V3::<M>::instantiated().0;
    let get = |name: &str| {
        let (r, mut v) = (vr::<M>(name), f64::NAN);
        // SAFETY: one-element arrays.
        unsafe { f3::fmi3GetFloat64::<M>(c, &r, 1, &mut v, 1) }
    };
    assert_eq!(get("c1"), FMI3_OK, "a parameter has its start value");
    assert_eq!(get("x1"), FMI3_OK, "an input has its start value");
    assert_eq!(get("u"), FMI3_ERROR, "an output is calculated");
    f3::fmi3FreeInstance::<M>(c);
}

#[test]
fn a_batch_longer_than_the_fast_path_is_written_whole_and_in_order() {
    // set_reals: a batch of more than 16 values (PLAIN_MAX) goes through set_batch; the last
    // value given for a variable is the one it keeps.
    let (x1, x2) = (vr::<M>("x1"), vr::<M>("x2"));
    for initialized in [false, true] {
        let mut fmu = V2::<M>::new();
        if initialized {
            assert!(fmu.exit_init());
        }
        let vrs: Vec<u32> = (0..20).map(|i| if i % 2 == 0 { x1 } else { x2 }).collect();
        let values: Vec<f64> = (0..20).map(|i| 0.01 * i as f64).collect();
        assert!(fmu.set(&vrs, &values));
        assert_eq!(
            fmu.get(&[x1, x2]),
            [0.18, 0.19],
            "initialized: {initialized}"
        );
        f2::fmi2FreeInstance::<M>(fmu.0);
    }
}
