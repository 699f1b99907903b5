//! The informed estimator's targets on the rapier cart-pole: the cases of
//! the `identification` crate (also run on the analytic plant in
//! `tools/identification/tests/estimator_targets.rs`), each against the disturbance RLS
//! (`rls_mode = 3`) where the target is new. On the rigid-body plant the acceleration the
//! estimator sees is rapier's, so the model is exact only up to the integrator.

use identification::{run_case, CaseRun, EstimatorCase};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::ModelParams;
use prnn_abc::rls::RlsMode;

fn run(case: EstimatorCase, mode: RlsMode) -> CaseRun {
    let mut plant = RapierCartPole::new(
        ModelParams::default(),
        case.initial_state(),
        RapierSettings::default(),
    );
    let r = run_case(case, case.params(mode), &mut plant);
    println!("rapier, {} / {mode:?}: {r:?}", case.name());
    assert!(r.physical, "{mode:?}: estimates left the physical set");
    r
}

#[test]
fn a_step_of_d_without_excitation_goes_to_d_hat_on_the_rigid_body_plant() {
    let informed = run(EstimatorCase::StepDisturbance, RlsMode::Informed);
    let mode3 = run(EstimatorCase::StepDisturbance, RlsMode::Disturbance);
    assert!(
        informed.final_error() <= 0.05,
        "{:?}",
        informed.final_errors
    );
    assert!(informed.steady_offset <= 1e-3, "{}", informed.steady_offset);
    assert!(
        mode3.final_error() > 0.05,
        "mode 3 {:?}",
        mode3.final_errors
    );
}

#[test]
fn sensor_noise_leaves_the_estimates_at_the_truth_on_the_rigid_body_plant() {
    let informed = run(EstimatorCase::NoisyExactModel, RlsMode::Informed);
    let mode3 = run(EstimatorCase::NoisyExactModel, RlsMode::Disturbance);
    assert!(
        informed.final_error() <= 0.05,
        "{:?}",
        informed.final_errors
    );
    assert!(
        mode3.final_error() > 0.05,
        "mode 3 {:?}",
        mode3.final_errors
    );
}

#[test]
fn a_step_of_d_after_identification_on_the_rigid_body_plant() {
    let informed = run(EstimatorCase::SmallModelStep, RlsMode::Informed);
    let mode3 = run(EstimatorCase::SmallModelStep, RlsMode::Disturbance);
    assert!(
        informed.worst_error_after_step <= 0.25,
        "{}",
        informed.worst_error_after_step
    );
    assert!(
        informed.final_error() <= 0.10,
        "{:?}",
        informed.final_errors
    );
    assert!(
        mode3.worst_error_after_step > 0.25,
        "mode 3 {}",
        mode3.worst_error_after_step
    );
    assert!(
        mode3.final_error() > 0.10,
        "mode 3 {:?}",
        mode3.final_errors
    );
}

#[test]
fn a_model_too_large_on_the_rigid_body_plant() {
    let informed = run(EstimatorCase::LargeModelSine, RlsMode::Informed);
    assert!(informed.rms_error <= 3.2e-4, "{}", informed.rms_error);
    assert!(
        informed.final_error() <= 0.02,
        "{:?}",
        informed.final_errors
    );
    let noisy = run(EstimatorCase::LargeModelNoisy, RlsMode::Informed);
    assert!(noisy.rms_error <= 1e-3, "{}", noisy.rms_error);
}
