//! The master's one closed loop against controller slaves made of closures: what it sets, when
//! it steps, and that an error stops the run with the slave's message.

use anyhow::anyhow;
use prnn_abc::plant::Plant;
use prnn_cosim::baselines::{ControlLaw, SlaveLaw};
use prnn_cosim::master::run::analytic_plant;
use prnn_cosim::master::{ClosedLoop, ControllerPorts, LoopPlant, MockSlave, Slave};
use prnn_cosim::scenario::Scenario;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

const NAMES: [&str; 7] = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot", "u"];

fn ports() -> ControllerPorts {
    let vr = |n: &str| Ok(NAMES.iter().position(|x| *x == n).unwrap() as u32);
    ControllerPorts::resolve(vr, &["u".to_string()]).unwrap()
}

/// A scenario of `steps` steps of `h` s from x1 = 0.1 rad, tracking a sine.
fn scenario(steps: u32, h: f64) -> Scenario {
    Scenario::parse(&format!(
        "stop_time = {}\nstep_size = {h}\n[initial]\nx1 = 0.1\n\
         [reference]\nkind = \"sine\"\namplitude = 0.05\nomega = 2.0\n",
        f64::from(steps) * h
    ))
    .unwrap()
}

/// Runs the loop of `slave` with `ports` on the scenario's analytic plant; `observe` sees every
/// point. Returns the plant's final state.
fn run<S: Slave + 'static>(
    slave: S,
    ports: ControllerPorts,
    sc: &Scenario,
    observe: &mut dyn FnMut(&prnn_cosim::master::Sample<'_>),
) -> anyhow::Result<prnn_abc::model::CartPoleState> {
    let mut plant = analytic_plant(sc);
    let mut law = Some(SlaveLaw::new(slave, ports, false));
    let mut make = |m: &prnn_cosim::baselines::Measurement| {
        let mut law = law.take().unwrap();
        law.set_inputs(m)?;
        Ok(Box::new(law) as Box<dyn ControlLaw>)
    };
    let run = ClosedLoop::with_law(
        "mock",
        &mut make,
        (-10.0, 10.0),
        false,
        sc,
        LoopPlant::Borrowed(&mut plant),
        false,
    )?;
    run.run(&mut |s| {
        observe(s);
        Ok(())
    })?;
    Ok(plant.state())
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
fn the_loop_sets_the_plant_state_and_reference_and_steps_at_integer_multiples_of_h() {
    let steps = Rc::new(RefCell::new(Vec::new()));
    let h = 1e-3;
    let sc = scenario(3000, h);
    let mut seen = Vec::new();
    let mut last = None;
    let mut shadow = analytic_plant(&sc);
    let end = run(pd_slave(steps.clone()), ports(), &sc, &mut |p| {
        // The observer sees the state the slave was given, and the slave's force.
        assert_eq!(p.state, shadow.state());
        assert_eq!(p.reference, sc.reference.at(p.t));
        let u = 40.0 * p.state.x1 + 10.0 * p.state.x2;
        assert_eq!(p.command.u, u);
        assert_eq!(p.outputs, [u, u], "u and u_raw (the slave has no u_prnn)");
        last = Some(p.state);
        shadow.set_force(u);
        shadow.step(h);
        seen.push(p.t);
    })
    .unwrap();
    assert_eq!(
        seen,
        (0..=3000).map(|k| k as f64 * h).collect::<Vec<_>>(),
        "every point, the last included, at k h"
    );
    let steps = steps.borrow();
    assert_eq!(steps.len(), 3000);
    for (k, &(t, step)) in steps.iter().enumerate() {
        assert_eq!(t, k as f64 * h, "time is an integer count of steps");
        assert_eq!(step, h);
    }
    assert_eq!(
        Some(end),
        last,
        "the plant ends at the last point, not stepped after it"
    );
    assert_ne!(end, analytic_plant(&sc).state(), "the plant was driven");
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

/// A mock slave that also records what the loop sets, batch by batch.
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
fn with_u_applied_the_loop_sets_the_force_it_held_over_the_last_step_and_otherwise_never() {
    const U_APPLIED: u32 = 7;
    let sc = scenario(200, 1e-3);
    let record = |ports: ControllerPorts| {
        let sets = Rc::new(RefCell::new(Vec::new()));
        let mut forces = Vec::new();
        run(recording_slave(sets.clone()), ports, &sc, &mut |p| {
            forces.push(p.command.u)
        })
        .unwrap();
        let sets = sets.borrow().clone();
        (sets, forces)
    };
    let (plain, forces) = record(ports());
    // The set-up's batch at initialization, then one per point.
    assert_eq!(plain.len(), 202, "one batch per point");
    assert!(plain.iter().all(|b| b.iter().map(|&(vr, _)| vr).eq(0..6)));
    let (fed, same_forces) = record(ports().with_u_applied(U_APPLIED));
    assert_eq!(
        fed.len(),
        202,
        "u_applied goes in the batch of the other inputs"
    );
    for (k, (batch, plain_batch)) in fed.iter().skip(1).zip(&plain[1..]).enumerate() {
        assert_eq!(batch[..6], plain_batch[..], "the other inputs are the same");
        let held = if k == 0 { 0.0 } else { forces[k - 1] };
        assert_eq!(batch[6].0, U_APPLIED);
        assert_eq!(
            batch[6].1.to_bits(),
            held.to_bits(),
            "at point {k}: u_applied is the force held over the step that just ended"
        );
    }
    assert_eq!(fed[0][6], (U_APPLIED, 0.0), "0 N before the first step");
    assert_eq!(forces, same_forces);
    assert!(
        forces.windows(2).all(|w| w[0] != w[1]),
        "u changes at every point"
    );
}

#[test]
fn an_error_from_the_slave_stops_the_run_with_its_message() {
    let slave = MockSlave {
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
    let mut points = 0;
    let err = run(slave, ports(), &scenario(100, 1e-2), &mut |_| points += 1).unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("the model blew up"), "{text}");
    assert!(text.contains("mock at t = 0.05 s"), "{text}");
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
