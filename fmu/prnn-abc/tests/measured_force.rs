//! The measured-force input (`force_source = input`): replaying a log that the controller did
//! not produce itself.
//!
//! A closed loop is recorded with a non-adaptive controller at other gains (c1 = c2 = 3, the
//! exact model, tracking a slow sine for excitation) driving the analytic plant. The log (the
//! controller's inputs and the force that drove the plant) is replayed open loop into a fresh
//! adaptive controller in the default mode whose model is 1.5 times the plant's. Its own force
//! never reaches the plant, so with `force_source = command` its estimator explains the
//! recorded response with the wrong force; with `force_source = input` and the recorded force as
//! `u_applied` it must give exactly the estimates of an estimator that watched the recorded loop
//! itself (fed the samples and the force that acted, through the command path of
//! [`prnn_abc::observer::update`]), which identify the plant.

use prnn_abc::model::{CartPoleState, ModelParams, Theta};
use prnn_abc::observer::{update, Sample};
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::rls::Rls;
use prnn_abc::sim::{run_closed_loop, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams, ForceSource, Inputs};

/// Control period in s.
const STEP: f64 = 1e-3;

/// The slow tracking reference of the recorded loop, `(pi/30) sin t` (rad).
const SLOW_SINE: ReferenceSignal = ReferenceSignal::Sine {
    amplitude: core::f64::consts::PI / 30.0,
    omega: 1.0,
};

/// Duration of the recorded loop in s.
const STOP_TIME: f64 = 20.0;

/// The recorded loop: the inputs at every point and the force applied from it on.
fn record() -> (Vec<Inputs>, Vec<f64>) {
    let mut driver_params = ControllerParams {
        c1: 3.0,
        c2: 3.0,
        ..ControllerParams::default()
    };
    driver_params.rls.mode = prnn_abc::rls::RlsMode::Off;
    let mut driver = Controller::new(driver_params).unwrap();
    let x0 = CartPoleState {
        x1: 0.2,
        ..CartPoleState::default()
    };
    let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
    let (mut inputs, mut forces) = (Vec::new(), Vec::new());
    run_closed_loop(
        &mut driver,
        &mut plant,
        STEP,
        (STOP_TIME / STEP).round() as u64,
        |t| SLOW_SINE.at(t),
        |t| 0.1 * (2.0 * t).sin(),
        |r| {
            inputs.push(r.inputs);
            forces.push(r.outputs.u);
        },
    );
    (inputs, forces)
}

/// The adaptive controller of the replay: the default mode, the model 1.5 times the plant's.
fn replay_params(source: ForceSource) -> ControllerParams {
    let plant = ModelParams::default();
    ControllerParams {
        model: ModelParams {
            m_c: 1.5 * plant.m_c,
            m: 1.5 * plant.m,
            l: 1.5 * plant.l,
            ..plant
        },
        force_source: source,
        ..ControllerParams::default()
    }
}

/// The estimates after replaying the log into a controller with `params`, `u_applied` at each
/// point being the force that acted over the step that ended there.
fn replay(params: ControllerParams, inputs: &[Inputs], forces: &[f64]) -> (Theta, f64) {
    let mut c = Controller::new(params).unwrap();
    for (k, i) in inputs.iter().enumerate() {
        if k == 0 {
            c.initialize(i);
        }
        let (_, qp) = c.outputs_and_qp(i);
        let u_applied = if k == 0 { f64::NAN } else { forces[k - 1] };
        c.step_with_force(i, &qp, STEP, u_applied);
    }
    assert_eq!(
        c.substituted_forces, 0,
        "the first point has no update to substitute for"
    );
    (c.rls.theta, c.rls.d_hat)
}

/// An estimator that watched the recorded loop: the same settings, fed each step with the force
/// that acted over it.
fn watched(params: ControllerParams, inputs: &[Inputs], forces: &[f64]) -> (Theta, f64) {
    let mut rls = Rls::new(params.rls, params.model.theta());
    let mut previous: Option<Sample> = None;
    for (i, &u) in inputs.iter().zip(forces) {
        let i = i.saturated();
        update(
            &mut rls,
            previous.as_ref(),
            params.acceleration_source,
            params.model.g,
            &i,
        );
        previous = Some(Sample {
            x1: i.x1,
            x2: i.x2,
            u,
            h: STEP,
        });
    }
    (rls.theta, rls.d_hat)
}

fn relative_errors(theta: &Theta) -> [f64; 2] {
    let truth = ModelParams::default().theta();
    [1, 2].map(|i| ((theta[i] - truth[i]) / truth[i]).abs())
}

#[test]
fn a_foreign_log_replayed_with_the_measured_force_gives_the_estimates_of_its_loop() {
    let (inputs, forces) = record();
    let params = replay_params(ForceSource::Input);
    let (theta, d_hat) = replay(params, &inputs, &forces);
    let (expected, expected_d) = watched(params, &inputs, &forces);
    for k in 0..3 {
        assert_eq!(theta[k].to_bits(), expected[k].to_bits(), "theta{}", k + 1);
    }
    assert_eq!(d_hat.to_bits(), expected_d.to_bits());
    let errors = relative_errors(&theta);
    println!("force_source = input: estimate errors {errors:?}");
    // The prior was 1.5x off (theta2 33 %, theta3 56 %); the excited loop identifies the plant
    // to within 5 % in 20 s (3.8 % and 3.6 %).
    assert!(errors[0] < 0.05 && errors[1] < 0.05, "{errors:?}");
}

#[test]
fn a_foreign_log_replayed_with_the_own_command_misleads_the_estimator() {
    let (inputs, forces) = record();
    let (theta, _) = replay(replay_params(ForceSource::Command), &inputs, &forces);
    let errors = relative_errors(&theta);
    println!("force_source = command: estimate errors {errors:?}");
    assert!(errors[0].max(errors[1]) > 0.2, "{errors:?}");
}

#[test]
fn the_measured_force_equal_to_the_command_changes_nothing() {
    let (inputs, _) = record();
    let mut runs = [ForceSource::Command, ForceSource::Input].map(|source| {
        let mut c = Controller::new(replay_params(source)).unwrap();
        let mut last_u = f64::NAN;
        let mut us = Vec::new();
        for (k, i) in inputs.iter().enumerate() {
            if k == 0 {
                c.initialize(i);
            }
            let (out, qp) = c.outputs_and_qp(i);
            c.step_with_force(i, &qp, STEP, last_u);
            last_u = out.u;
            us.push(out.u.to_bits());
        }
        us
    });
    let input = runs[1].split_off(0);
    assert_eq!(runs[0], input);
}

#[test]
fn a_non_finite_measured_force_takes_the_command_and_is_counted() {
    let (inputs, forces) = record();
    let params = replay_params(ForceSource::Input);
    let mut c = Controller::new(params).unwrap();
    // Told the command explicitly wherever the measurement is missing.
    let mut told = Controller::new(params).unwrap();
    for (k, i) in inputs.iter().take(200).enumerate() {
        if k == 0 {
            c.initialize(i);
            told.initialize(i);
        }
        let measured = if k == 0 { f64::NAN } else { forces[k - 1] };
        // Samples 50 to 59 are not measured: NaN and both infinities.
        let given = match k {
            50..=55 => f64::NAN,
            56..=57 => f64::INFINITY,
            58..=59 => f64::NEG_INFINITY,
            _ => measured,
        };
        let command = told.previous.map_or(f64::NAN, |p| p.u);
        let (_, qp) = c.outputs_and_qp(i);
        c.step_with_force(i, &qp, STEP, given);
        let (_, qp) = told.outputs_and_qp(i);
        let tell = if given.is_finite() { given } else { command };
        told.step_with_force(i, &qp, STEP, if k == 0 { f64::NAN } else { tell });
    }
    assert_eq!(c.substituted_forces, 10);
    assert_eq!(told.substituted_forces, 0);
    assert_eq!(c.rls.theta, told.rls.theta);
    assert_eq!(c.rls.d_hat.to_bits(), told.rls.d_hat.to_bits());
}

#[test]
fn force_source_is_tunable_between_steps() {
    let mut c = Controller::new(replay_params(ForceSource::Command)).unwrap();
    c.set_tunable(&replay_params(ForceSource::Input)).unwrap();
    assert_eq!(c.params.force_source, ForceSource::Input);
}
