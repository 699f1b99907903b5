//! CartPole through the FMI 2.0 and FMI 3.0 functions: its trajectory is the analytic plant's
//! driven directly, bit for bit, in both versions; FMU states restore bit-identically (also
//! serialized into a fresh instance); every declared range is enforced; bad blobs are rejected.

use fmu_testing::harness;
use fmu_testing::model_structure;

use cart_pole_fmu::CartPoleModel as M;
use fmi_export::snapshot::{self, Snapshot};
use fmi_export::{CoSimModel, State};
use harness::{outputs, run, vr, Fmi, V2, V3};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::AnalyticPlant;

const STEPS: usize = 3000;

/// Non-default parameters, so that every one of them matters.
fn configure(fmu: &mut impl Fmi) {
    let names = ["g", "m_c", "m", "l", "x1_0", "x2_0", "x_0", "v_0"];
    let values = [9.81, 1.3, 0.2, 0.4, 0.1, -0.2, 0.5, 0.05];
    let vrs: Vec<u32> = names.iter().map(|n| vr::<M>(n)).collect();
    assert!(fmu.set(&vrs, &values));
    assert!(fmu.set_int("substeps", 3));
}

/// The same plant driven directly: its readings at every communication point, bitwise.
fn run_plant() -> Vec<u64> {
    let params = ModelParams {
        g: 9.81,
        m_c: 1.3,
        m: 0.2,
        l: 0.4,
    };
    let x0 = CartPoleState {
        x1: 0.1,
        x2: -0.2,
        xc: 0.5,
        vc: 0.05,
    };
    let mut p = AnalyticPlant::new(params, x0, 3);
    harness::drive_directly(&mut p, STEPS)
}

fn initialized<F: Fmi>(mut fmu: F) -> F {
    configure(&mut fmu);
    assert!(fmu.exit_init());
    fmu
}

#[test]
fn outputs_are_the_plant_driven_directly_in_both_versions_bit_for_bit() {
    harness::assert_outputs_are_the_plant::<M>(
        initialized(V2::<M>::new()),
        initialized(V3::<M>::new()),
        &run_plant(),
        STEPS,
    );
}

#[test]
fn u_applied_is_the_force_held_over_the_last_step_in_both_versions() {
    let mut v2 = V2::<M>::new();
    configure(&mut v2);
    harness::assert_u_applied_is_the_force_of_the_last_step::<M>(v2);
    let mut v3 = V3::<M>::new();
    configure(&mut v3);
    harness::assert_u_applied_is_the_force_of_the_last_step::<M>(v3);
    let var = M::variable_by_name("u_applied").unwrap();
    assert_eq!((var.vr, var.unit), (15, Some("N")));
}

#[test]
fn every_output_u_applied_included_declares_no_dependencies_in_both_versions() {
    assert_eq!(
        model_structure::assert_outputs_declare_no_dependencies::<M>(),
        ["x1", "x2", "x2_dot", "x", "v", "u_applied"]
    );
}

#[test]
fn fmu_states_restore_bit_identically_in_both_versions() {
    harness::state_round_trips::<M>(initialized(V2::<M>::new()), V2::<M>::new());
    harness::state_round_trips::<M>(initialized(V3::<M>::new()), V3::<M>::new());
}

#[test]
fn every_declared_range_is_enforced_at_its_ends() {
    let checked = harness::check_declared_ranges::<M>();
    assert_eq!(checked, 9);
    // The ranges are the plants' limits (spot checks against the numbers themselves).
    let l = M::variable_by_name("l").unwrap();
    assert_eq!((l.min, l.max), (Some(1e-6), Some(1e6)));
    let s = M::variable_by_name("substeps").unwrap();
    assert_eq!((s.min, s.max), (Some(1.0), Some(1e5)));
    // Parameters are fixed after initialization.
    let mut fmu = initialized(V2::<M>::new());
    assert!(!fmu.set(&[vr::<M>("g")], &[9.8]));
    assert!(!fmu.set_int("substeps", 2));
}

#[test]
fn a_step_that_would_end_in_a_non_finite_state_fails_and_changes_nothing() {
    let mut fmu = initialized(V2::<M>::new());
    let outs = outputs::<M>();
    let before = fmu.get(&outs);
    assert!(fmu.set(&[vr::<M>("u")], &[1e308]));
    assert!(!fmu.step(0.0, 1.0));
    assert_eq!(fmu.get(&outs), before);
    assert!(fmu.set(&[vr::<M>("u")], &[1.0]));
    assert!(
        fmu.step(0.0, 1e-3),
        "the time did not move and the state is usable"
    );
}

fn stepped_snapshot() -> Snapshot<M> {
    let mut model = M::new();
    model.params.initial.x1 = 0.2;
    model.exit_initialization(&|_| false).unwrap();
    for k in 0..20 {
        model.inputs.u = 0.1 * k as f64;
        model.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    Snapshot {
        model,
        state: State::StepMode,
        start_time: 0.0,
        stop_time: None,
        time: 0.02,
    }
}

#[test]
fn every_truncated_or_flipped_blob_is_rejected() {
    let s = stepped_snapshot();
    let blob = snapshot::serialize(&s, 2);
    let back = snapshot::deserialize::<M>(&blob, 2).unwrap();
    assert_eq!(snapshot::serialize(&back, 2), blob);
    for n in 0..blob.len() {
        assert!(snapshot::deserialize::<M>(&blob[..n], 2).is_err());
        let mut bad = blob.clone();
        bad[n] ^= 0x10;
        assert!(snapshot::deserialize::<M>(&bad, 2).is_err(), "byte {n}");
    }
    assert!(snapshot::deserialize::<M>(&blob, 3).is_err());
}

#[test]
fn the_fmi3_time_variable_reads_the_current_time() {
    use fmi_export::fmi3::api;
    let mut fmu = initialized(V3::<M>::new());
    let (_, t) = run::<M>(&mut fmu, 0, 0.0, 10);
    let time = vr::<M>("time");
    let vrs = [vr::<M>("x1"), time];
    let mut v = [0.0; 2];
    // SAFETY: arrays of the given length.
    let s = unsafe { api::fmi3GetFloat64::<M>(fmu.0, vrs.as_ptr(), 2, v.as_mut_ptr(), 2) };
    assert_eq!(s, fmi_export::fmi3::types::FMI3_OK);
    assert_eq!(v[1], t);
    assert_eq!(v[0], fmu.get(&[vrs[0]])[0]);
    // The independent variable cannot be set.
    assert!(!fmu.set(&[time], &[1.0]));
}
