//! The informed estimator's targets on the analytic plant, each asserted against the disturbance
//! RLS (`rls_mode = 3`, the earlier default) and against no adaptation: a target that is new
//! fails with mode 3, which the test checks too, so it cannot pass by a change of the case.
//! The rapier plant's tests run the same cases (`plant-rapier/tests/estimator_targets.rs`).

use identification::{run_case, CaseRun, EstimatorCase};
use prnn_abc::model::ModelParams;
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::rls::RlsMode;

fn run(case: EstimatorCase, mode: RlsMode) -> CaseRun {
    let mut plant = AnalyticPlant::new(ModelParams::default(), case.initial_state(), 4);
    let r = run_case(case, case.params(mode), &mut plant);
    println!("{} / {mode:?}: {r:?}", case.name());
    assert!(r.physical, "{mode:?}: estimates left the physical set");
    r
}

#[test]
fn a_step_of_d_without_excitation_goes_to_d_hat_not_to_the_parameters() {
    let case = EstimatorCase::StepDisturbance;
    let informed = run(case, RlsMode::Informed);
    let mode3 = run(case, RlsMode::Disturbance);
    let off = run(case, RlsMode::Off);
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
    assert!(informed.steady_offset <= 1e-3, "{}", informed.steady_offset);
    // Without adaptation the offset is d / (1 + c1 c2) and more (closed_loop.rs derives it).
    assert!(off.steady_offset > 50.0 * informed.steady_offset);
    assert!(
        (informed.d_hat - 2.0).abs() < 0.02,
        "d-hat {}",
        informed.d_hat
    );
}

#[test]
fn sensor_noise_leaves_the_estimates_at_the_truth() {
    let case = EstimatorCase::NoisyExactModel;
    let informed = run(case, RlsMode::Informed);
    let mode3 = run(case, RlsMode::Disturbance);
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
    assert!(informed.worst_error_after_step < mode3.worst_error_after_step);
}

#[test]
fn a_step_of_d_after_identification_leaves_the_parameters_identified() {
    let case = EstimatorCase::SmallModelStep;
    let informed = run(case, RlsMode::Informed);
    let mode3 = run(case, RlsMode::Disturbance);
    let off = run(case, RlsMode::Off);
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
    // Without adaptation the pole falls.
    assert!(off.max_abs_x1 > 1.0, "{}", off.max_abs_x1);
    assert!(informed.max_abs_x1 < 0.5);
}

#[test]
fn with_excitation_the_parameters_converge_as_fast_as_mode_3() {
    let case = EstimatorCase::LargeModelSine;
    let informed = run(case, RlsMode::Informed);
    let mode3 = run(case, RlsMode::Disturbance);
    let off = run(case, RlsMode::Off);
    assert!(informed.rms_error <= 3.2e-4, "{}", informed.rms_error);
    assert!(
        informed.final_error() <= 0.02,
        "{:?}",
        informed.final_errors
    );
    assert!(
        off.rms_error > 10.0 * informed.rms_error,
        "off {}",
        off.rms_error
    );
    // Mode 3 stays within 5 % of the truth from about 6 s on; the prior and the slower
    // disturbance of the identification filter must not make that much later.
    assert!(
        informed.within_five_percent_from <= 1.5 * mode3.within_five_percent_from.max(0.1),
        "informed {} s, mode 3 {} s",
        informed.within_five_percent_from,
        mode3.within_five_percent_from
    );
}

#[test]
fn a_noisy_measured_acceleration_keeps_the_tracking_error_below_a_milliradian() {
    let case = EstimatorCase::LargeModelNoisy;
    let informed = run(case, RlsMode::Informed);
    let off = run(case, RlsMode::Off);
    assert!(informed.rms_error <= 1e-3, "{}", informed.rms_error);
    assert!(
        off.rms_error > 5.0 * informed.rms_error,
        "off {}",
        off.rms_error
    );
}

#[test]
fn the_noise_estimate_keeps_an_untold_noise_from_moving_the_estimates() {
    let case = EstimatorCase::NoisyExactModel;
    let mut params = case.params(RlsMode::Informed);
    // rls_noise left at its default (0.01 rad/s^2) under 0.5 rad/s^2 of noise.
    params.rls.noise = prnn_abc::rls::RlsParams::default().noise;
    let mut plant = AnalyticPlant::new(ModelParams::default(), case.initial_state(), 4);
    let untold = run_case(case, params, &mut plant);
    println!("untold noise: {untold:?}");
    assert!(untold.final_error() <= 0.05, "{:?}", untold.final_errors);
    let mode3 = run(case, RlsMode::Disturbance);
    assert!(mode3.final_error() > 2.0 * untold.final_error());
}
