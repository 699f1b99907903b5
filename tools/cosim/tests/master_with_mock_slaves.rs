//! The co-simulation master against slaves made of closures: what it sets, when it steps, and
//! that an error stops the run with the slave's message.

use anyhow::anyhow;
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_cosim::master::{run_closed_loop, ControllerPorts, Experiment, MockSlave};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

const NAMES: [&str; 7] = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot", "u"];

fn ports() -> ControllerPorts {
    let vr = |n: &str| Ok(NAMES.iter().position(|x| *x == n).unwrap() as u32);
    ControllerPorts::resolve(vr, &["u".to_string()]).unwrap()
}

/// A PD law `u = kp x1 + kd x2` as a mock slave that also records the times it was stepped at.
fn pd_slave(steps: Rc<RefCell<Vec<(f64, f64)>>>) -> MockSlave {
    MockSlave {
        values: HashMap::new(),
        output: Box::new(|vr, v| {
            assert_eq!(vr, 6, "only u is read");
            Ok(40.0 * v[&0] + 10.0 * v[&1])
        }),
        step: Box::new(move |t, h, _| {
            steps.borrow_mut().push((t, h));
            Ok(())
        }),
    }
}

#[test]
fn master_sets_the_plant_state_and_reference_and_steps_at_integer_multiples_of_h() {
    let steps = Rc::new(RefCell::new(Vec::new()));
    let mut slave = pd_slave(steps.clone());
    let x0 = CartPoleState {
        x1: 0.1,
        ..CartPoleState::default()
    };
    let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
    let h = 1e-3;
    let reference = |t: f64| prnn_abc::backstepping::Reference {
        x1d: t,
        x1d_dot: 1.0,
        x1d_ddot: 0.0,
    };
    let no_d = |_: f64| 0.0;
    let experiment = Experiment {
        start_time: 0.0,
        step_size: h,
        steps: 3000,
        reference: &reference,
        disturbance: &no_d,
    };
    let mut seen = Vec::new();
    let mut shadow = AnalyticPlant::new(ModelParams::default(), x0, 4);
    run_closed_loop(&mut slave, &ports(), &mut plant, &experiment, &mut |p| {
        // The observer sees the state the slave was given, and the slave's force.
        assert_eq!(p.state, shadow.state());
        assert_eq!(p.reference.x1d, p.t);
        let u = 40.0 * p.state.x1 + 10.0 * p.state.x2;
        assert_eq!(p.outputs[0], u);
        shadow.set_force(u);
        shadow.step(h);
        seen.push(p.k);
    })
    .unwrap();
    assert_eq!(seen, (0..=3000).collect::<Vec<_>>());
    let steps = steps.borrow();
    assert_eq!(steps.len(), 3000);
    for (k, &(t, step)) in steps.iter().enumerate() {
        assert_eq!(t, k as f64 * h, "time is an integer count of steps");
        assert_eq!(step, h);
    }
    // With the reference ramp the PD law does not hold the pole, but the plant was driven by it.
    assert_ne!(plant.state(), x0);
}

#[test]
fn an_error_from_the_slave_stops_the_run_with_its_message() {
    let mut slave = MockSlave {
        values: HashMap::new(),
        output: Box::new(|_, _| Ok(0.0)),
        step: Box::new(|t, _, _| {
            if t >= 0.05 - 1e-12 {
                Err(anyhow!("fmi2DoStep returned Error: the model blew up"))
            } else {
                Ok(())
            }
        }),
    };
    let mut plant = AnalyticPlant::new(ModelParams::default(), CartPoleState::default(), 1);
    let r = |_: f64| prnn_abc::backstepping::Reference::default();
    let d = |_: f64| 0.0;
    let experiment = Experiment {
        start_time: 0.0,
        step_size: 1e-2,
        steps: 100,
        reference: &r,
        disturbance: &d,
    };
    let mut points = 0;
    let err = run_closed_loop(&mut slave, &ports(), &mut plant, &experiment, &mut |_| {
        points += 1
    })
    .unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("the model blew up"), "{text}");
    assert!(text.contains("t = 0.05"), "{text}");
    assert_eq!(points, 6, "no point after the failing step");
}

#[test]
fn ports_name_the_missing_variable() {
    let lookup = |n: &str| {
        if n == "x2_dot" {
            Err(anyhow!("no variable {n}"))
        } else {
            Ok(0)
        }
    };
    let err = ControllerPorts::resolve(lookup, &["u".to_string()]).unwrap_err();
    assert!(format!("{err:#}").contains("x2_dot"));
}
