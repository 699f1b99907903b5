//! The batch of Real outputs after initialization, which the layer reads straight from the
//! model's output array: every output is the controller's value of that name (a controller run
//! alongside on the same inputs), read alone, in a batch in any order, or mixed with variables
//! that take the table's path; and an unknown value reference in a batch is still an error.

use fmu_testing::harness;

use fmi_export::fmi2::api as f2;
use fmi_export::fmi3::api as f3;
use fmi_export::CoSimModel;
use harness::{outputs, vr, Fmi, V2, V3};
use prnn_abc::backstepping::Reference;
use prnn_abc::controller::{Controller, Inputs, Outputs};
use prnn_abc_fmu::PrnnAbcModel as M;

/// The inputs in the table's order.
const INPUTS: [&str; 6] = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"];
/// The control period in s.
const H: f64 = 1e-3;

/// Inputs of period `k`: a swinging pole against a moving reference, so that the estimates, the
/// network state and every error term move.
fn inputs_at(k: usize) -> Inputs {
    let t = k as f64 * H;
    Inputs {
        x1: 0.2 * (3.0 * t).cos(),
        x2: -0.6 * (3.0 * t).sin(),
        x2_dot: -1.8 * (3.0 * t).cos(),
        reference: Reference {
            x1d: 0.05 * t.sin(),
            x1d_dot: 0.05 * t.cos(),
            x1d_ddot: -0.05 * t.sin(),
        },
    }
}

fn values(i: &Inputs) -> [f64; 6] {
    let r = &i.reference;
    [i.x1, i.x2, i.x2_dot, r.x1d, r.x1d_dot, r.x1d_ddot]
}

/// The controller's value of output `name`.
fn named(o: &Outputs, name: &str) -> f64 {
    match name {
        "u" => o.u,
        "u_prnn" => o.u_prnn,
        "u_qp" => o.u_qp,
        "phi" => o.phi,
        "S1" => o.terms.s1,
        "S2" => o.terms.s2,
        "V" => o.terms.v,
        "theta1_hat" => o.theta[0],
        "theta2_hat" => o.theta[1],
        "theta3_hat" => o.theta[2],
        "d_hat" => o.d_hat,
        other => panic!("output {other} is not known to this test"),
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Runs 300 periods through `fmu` and a controller alongside, and checks the outputs of the last.
fn outputs_are_the_controllers<F: Fmi>(mut fmu: F) {
    let inputs: Vec<u32> = INPUTS.iter().map(|n| vr::<M>(n)).collect();
    let mut law = Controller::new(M::new().params).expect("the default parameters are valid");
    let first = inputs_at(0);
    assert!(fmu.set(&inputs, &values(&first)));
    assert!(fmu.exit_init());
    law.initialize(&first);
    let periods = 300;
    for k in 0..periods {
        let now = inputs_at(k);
        assert!(fmu.set(&inputs, &values(&now)));
        assert!(fmu.step(k as f64 * H, H));
        law.step(&now, H);
    }
    let now = inputs_at(periods);
    assert!(fmu.set(&inputs, &values(&now)));
    let (expected, _) = law.outputs_and_qp(&now);

    let outs = outputs::<M>();
    let names: Vec<&str> = outs
        .iter()
        .map(|&r| M::variables().iter().find(|v| v.vr == r).unwrap().name)
        .collect();
    let want: Vec<f64> = names.iter().map(|n| named(&expected, n)).collect();
    // Read alone, each from the output array.
    let alone: Vec<f64> = outs.iter().map(|&r| fmu.get(&[r])[0]).collect();
    assert_eq!(bits(&alone), bits(&want), "outputs read alone: {names:?}");
    // Read at once, in the table's order and reversed.
    assert_eq!(bits(&fmu.get(&outs)), bits(&want), "the batch of outputs");
    let reversed: Vec<u32> = outs.iter().rev().copied().collect();
    let mut want_reversed = want.clone();
    want_reversed.reverse();
    assert_eq!(bits(&fmu.get(&reversed)), bits(&want_reversed), "reversed");
    // Mixed with the time and an input, which the array does not hold: the table's path.
    let (time, x1, s1, u) = (vr::<M>("time"), vr::<M>("x1"), vr::<M>("S1"), vr::<M>("u"));
    let mixed = fmu.get(&[s1, time, u, x1]);
    assert_eq!(
        bits(&mixed),
        bits(&[expected.terms.s1, periods as f64 * H, expected.u, now.x1]),
        "S1, time, u, x1"
    );
    // The equations of the error terms, from the inputs (eq. 4, 6 and 14).
    let c1 = fmu.get(&[vr::<M>("c1")])[0];
    let s1 = now.x1 - now.reference.x1d;
    let s2 = now.x2 - now.reference.x1d_dot + c1 * s1;
    let got = fmu.get(&[vr::<M>("S1"), vr::<M>("S2"), vr::<M>("V")]);
    assert!((got[0] - s1).abs() <= 1e-15, "S1 {} against {s1}", got[0]);
    assert!((got[1] - s2).abs() <= 1e-12, "S2 {} against {s2}", got[1]);
    let v = 0.5 * (s1 * s1 + s2 * s2);
    assert!(
        (got[2] - v).abs() <= 1e-12 * v.max(1.0),
        "V {} against {v}",
        got[2]
    );
    // The estimates moved, so that a slot read from another estimate would show.
    let model = law.params.model.theta();
    assert!(
        (expected.theta[1] - model[1]).abs() > 1e-9 || (expected.theta[2] - model[2]).abs() > 1e-9,
        "the estimates did not move: {:?}",
        expected.theta
    );
}

#[test]
fn fmi2_outputs_after_initialization_are_the_controllers() {
    let fmu = V2::<M>::new();
    let c = fmu.0;
    outputs_are_the_controllers(fmu);
    f2::fmi2FreeInstance::<M>(c);
}

#[test]
fn fmi3_outputs_after_initialization_are_the_controllers() {
    let fmu = V3::<M>::new();
    let c = fmu.0;
    outputs_are_the_controllers(fmu);
    f3::fmi3FreeInstance::<M>(c);
}

#[test]
fn an_unknown_value_reference_among_outputs_is_an_error() {
    let mut fmu = V2::<M>::new();
    assert!(fmu.exit_init());
    let (u, s1) = (vr::<M>("u"), vr::<M>("S1"));
    let unknown = 9_999;
    assert!(M::variables().iter().all(|v| v.vr != unknown));
    for batch in [vec![u, unknown], vec![unknown, s1], vec![u, s1, unknown]] {
        let mut out = vec![0.0; batch.len()];
        // SAFETY: arrays of the given length.
        let status =
            unsafe { f2::fmi2GetReal::<M>(fmu.0, batch.as_ptr(), batch.len(), out.as_mut_ptr()) };
        assert_eq!(status, fmi_export::fmi2::types::FMI2_ERROR, "{batch:?}");
    }
    f2::fmi2FreeInstance::<M>(fmu.0);
}
