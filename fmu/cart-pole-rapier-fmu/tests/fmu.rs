//! CartPoleRapier through the FMI 2.0 and FMI 3.0 functions: its trajectory is the rapier plant's
//! driven directly, bit for bit, in both versions (the FMU steps a clone of the world each step,
//! so this also checks the clone); FMU states, the rapier world included, restore bit-identically
//! (also serialized into a fresh instance); every declared range and rule is enforced; bad blobs
//! are rejected.

use fmu_testing::harness;
use fmu_testing::model_structure;

use cart_pole_rapier_fmu::CartPoleRapierModel as M;
use fmi_export::snapshot::{self, Snapshot};
use fmi_export::{CoSimModel, State};
use harness::{outputs, run, vr, Fmi, V2, V3};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::{CartPoleState, ModelParams};

const STEPS: usize = 1500;

/// Non-default parameters, so that every one of them matters.
fn configure(fmu: &mut impl Fmi) {
    let names = ["g", "m_c", "m", "l", "x1_0", "x2_0", "x_0", "v_0"];
    let values = [9.81, 1.3, 0.2, 0.4, 0.1, -0.2, 0.5, 0.05];
    let vrs: Vec<u32> = names.iter().map(|n| vr::<M>(n)).collect();
    assert!(fmu.set(&vrs, &values));
    assert!(fmu.set_int("substeps", 3));
    let names = [
        "dt",
        "cart_friction",
        "joint_damping",
        "rail_min",
        "rail_max",
    ];
    let vrs: Vec<u32> = names.iter().map(|n| vr::<M>(n)).collect();
    assert!(fmu.set(&vrs, &[5e-4, 0.3, 0.01, -3.0, 4.0]));
    assert!(fmu.set_int("rail_limits", 1));
}

fn settings() -> RapierSettings {
    RapierSettings {
        dt: 5e-4,
        substeps: 3,
        rail_limits: Some([-3.0, 4.0]),
        cart_friction: 0.3,
        joint_damping: 0.01,
    }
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
    let mut p = RapierCartPole::new(params, x0, settings());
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
    assert_eq!(checked, 14);
    // The ranges are the plants' limits (spot checks against the numbers themselves).
    let l = M::variable_by_name("l").unwrap();
    assert_eq!((l.min, l.max), (Some(1e-6), Some(1e6)));
    let s = M::variable_by_name("dt").unwrap();
    assert_eq!((s.min, s.max), (Some(1e-6), Some(1.0)));
    // rail_limits is an enumeration: only its items.
    let mut fmu = V2::<M>::new();
    assert!(fmu.set_int("rail_limits", 1) && fmu.set_int("rail_limits", 0));
    assert!(!fmu.set_int("rail_limits", 2));
    // Parameters are fixed after initialization.
    let mut fmu = initialized(V2::<M>::new());
    assert!(!fmu.set(&[vr::<M>("g")], &[9.8]));
    assert!(!fmu.set_int("substeps", 2));
}

#[test]
fn rail_rules_are_checked_at_the_end_of_initialization() {
    let mut fmu = V2::<M>::new();
    assert!(fmu.set_int("rail_limits", 1));
    assert!(fmu.set(&[vr::<M>("rail_min"), vr::<M>("rail_max")], &[2.0, 1.0]));
    assert!(!fmu.exit_init(), "rail_min >= rail_max accepted");
    assert!(fmu.set(&[vr::<M>("rail_min"), vr::<M>("x_0")], &[0.5, 3.0]));
    assert!(!fmu.exit_init(), "x_0 outside the rails accepted");
    assert!(fmu.set(&[vr::<M>("x_0")], &[1.0]));
    assert!(fmu.exit_init());
    // With the rails off their values do not matter.
    let mut fmu = V2::<M>::new();
    assert!(fmu.set(&[vr::<M>("rail_min"), vr::<M>("rail_max")], &[2.0, 1.0]));
    assert!(fmu.exit_init());
}

#[test]
fn a_step_needing_too_many_rapier_steps_is_refused() {
    let mut fmu = V2::<M>::new();
    assert!(fmu.set(&[vr::<M>("dt")], &[1e-6]));
    assert!(fmu.exit_init());
    assert!(!fmu.step(0.0, 10.0));
    assert!(fmu.step(0.0, 1e-3));
}

#[test]
fn a_step_that_would_end_in_a_non_finite_state_fails_and_changes_nothing() {
    // Default parameters: no rails, which would hold the cart.
    let mut fmu = V2::<M>::new();
    assert!(fmu.exit_init());
    let outs = outputs::<M>();
    let before = fmu.get(&outs);
    // 10^4 rapier steps of 1e308 N: the cart's speed overflows (rapier's speed caps are off).
    assert!(fmu.set(&[vr::<M>("u")], &[1e308]));
    assert!(!fmu.step(0.0, 10.0));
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
    model.params.settings.rail_limits = 1;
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
    for n in (0..blob.len()).step_by(7) {
        assert!(snapshot::deserialize::<M>(&blob[..n], 2).is_err());
        let mut bad = blob.clone();
        bad[n] ^= 0x10;
        assert!(snapshot::deserialize::<M>(&bad, 2).is_err(), "byte {n}");
    }
    assert!(snapshot::deserialize::<M>(&blob, 3).is_err());
}

#[test]
fn instances_on_threads_match_a_sequential_run_bit_for_bit() {
    let one = || run::<M>(&mut initialized(V2::<M>::new()), 0, 0.0, 500).0;
    let sequential = one();
    let threads: Vec<_> = (0..4).map(|_| std::thread::spawn(one)).collect();
    for t in threads {
        assert!(t.join().unwrap() == sequential);
    }
}

#[test]
fn a_state_saved_before_initialization_with_rules_broken_comes_back() {
    let mut fmu = V2::<M>::new();
    assert!(fmu.set_int("rail_limits", 1));
    assert!(fmu.set(&[vr::<M>("rail_min"), vr::<M>("rail_max")], &[2.0, 1.0]));
    let saved = fmu.get_state();
    let blob = fmu.serialize(saved);
    let mut fresh = V2::<M>::new();
    let state = fresh
        .deserialize(&blob)
        .expect("any state the FMU hands out comes back");
    assert!(fresh.set_state(state));
    assert_eq!(fresh.get(&[vr::<M>("rail_min")]), [2.0]);
    assert!(
        !fresh.exit_init(),
        "exit of initialization judges the rails"
    );
}
