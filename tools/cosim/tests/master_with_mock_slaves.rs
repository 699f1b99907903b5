//! The co-simulation master against slaves made of closures: what it sets, when it steps, and
//! that an error stops the run with the slave's message.

use anyhow::anyhow;
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_cosim::master::{run_closed_loop, ControllerPorts, Experiment, MockSlave, Slave};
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

/// Every batch of (value reference, value) set on a slave, in order.
type Batches = Rc<RefCell<Vec<Vec<(u32, f64)>>>>;

/// The PD law of [`pd_slave`], recording every batch of values set on it.
fn recording_slave(sets: Batches) -> RecordingSlave {
    let inner = MockSlave {
        values: HashMap::new(),
        output: Box::new(|_, v| Ok(40.0 * v[&0] + 10.0 * v[&1])),
        step: Box::new(|_, _, _| Ok(())),
    };
    RecordingSlave { inner, sets }
}

/// A mock slave that also records what the master sets, batch by batch.
struct RecordingSlave {
    inner: MockSlave,
    sets: Batches,
}

impl Slave for RecordingSlave {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> anyhow::Result<()> {
        let batch = vrs.iter().copied().zip(values.iter().copied()).collect();
        self.sets.borrow_mut().push(batch);
        self.inner.set_real(vrs, values)
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> anyhow::Result<()> {
        self.inner.get_real(vrs, values)
    }
    fn do_step(&mut self, t: f64, h: f64) -> anyhow::Result<()> {
        self.inner.do_step(t, h)
    }
}

#[test]
fn with_u_applied_the_master_sets_the_force_it_held_over_the_last_step_and_otherwise_never() {
    const U_APPLIED: u32 = 7;
    let run = |ports: ControllerPorts| {
        let sets = Rc::new(RefCell::new(Vec::new()));
        let mut slave = recording_slave(sets.clone());
        let x0 = CartPoleState {
            x1: 0.1,
            ..CartPoleState::default()
        };
        let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
        let r = |_: f64| prnn_abc::backstepping::Reference::default();
        let d = |_: f64| 0.0;
        let experiment = Experiment {
            start_time: 0.0,
            step_size: 1e-3,
            steps: 200,
            reference: &r,
            disturbance: &d,
        };
        let mut forces = Vec::new();
        run_closed_loop(&mut slave, &ports, &mut plant, &experiment, &mut |p| {
            forces.push(p.outputs[0])
        })
        .unwrap();
        let sets = sets.borrow().clone();
        (sets, forces)
    };
    let (plain, forces) = run(ports());
    assert_eq!(plain.len(), 201, "one batch per point");
    assert!(plain.iter().all(|b| b.iter().map(|&(vr, _)| vr).eq(0..6)));
    let (fed, same_forces) = run(ports().with_u_applied(U_APPLIED));
    assert_eq!(
        fed.len(),
        201,
        "u_applied goes in the batch of the other inputs"
    );
    for (k, (batch, plain_batch)) in fed.iter().zip(&plain).enumerate() {
        assert_eq!(batch[..6], plain_batch[..], "the other inputs are the same");
        let held = if k == 0 { 0.0 } else { forces[k - 1] };
        assert_eq!(batch[6].0, U_APPLIED);
        assert_eq!(
            batch[6].1.to_bits(),
            held.to_bits(),
            "at point {k}: u_applied is the force held over the step that just ended"
        );
    }
    assert_eq!(forces, same_forces);
    assert!(
        forces.windows(2).all(|w| w[0] != w[1]),
        "u changes at every point"
    );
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
