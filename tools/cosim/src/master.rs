//! The co-simulation master: fixed-step closed loop of a controller slave with a [`Plant`].
//!
//! Lifecycle of a slave, as the master drives it: the caller instantiates it, enters
//! initialization, sets start values, sets the first inputs ([`set_controller_inputs`]) and exits
//! initialization; then at each communication point `t = t0 + k h` (integer step count `k`, the
//! conversion to seconds is the only rounding) the master reads the plant, sets the controller's
//! inputs, reads its outputs, holds `u` on the plant, and steps both. An error from the slave
//! stops the run and is returned with the slave's message.
//!
//! With [`ControllerPorts::u_applied`] the controller's inputs at each point also carry the
//! force the master held on the plant over the step that just ended (0 N at the first point):
//! what the controller's `u_applied` takes with `force_source = input`. In this loop that force
//! is the controller's own `u` of the previous point, so the run is bit-identical to one with
//! `force_source = command`. Without it (the default) the master never sets `u_applied`.

use anyhow::{Context, Result};
use prnn_abc::backstepping::Reference;
use prnn_abc::model::CartPoleState;
use prnn_abc::plant::Plant;
use std::collections::HashMap;

/// What the master needs of a co-simulation slave (an FMU instance or a mock).
pub trait Slave {
    /// Sets Real variables.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()>;
    /// Reads Real variables.
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()>;
    /// Advances from communication point `t` by `h` seconds.
    fn do_step(&mut self, t: f64, h: f64) -> Result<()>;
}

impl Slave for crate::fmi_import::Instance<'_> {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        crate::fmi_import::Instance::set_real(self, vrs, values)
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        crate::fmi_import::Instance::get_real(self, vrs, values)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        crate::fmi_import::Instance::do_step(self, t, h)
    }
}

/// The controller's ports by value reference: the inputs in the order
/// `x1, x2, x2_dot, x1d, x1d_dot, x1d_ddot`, the measured force `u_applied` if the master feeds
/// it, the force output `u`, and every output recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerPorts {
    /// Value references of `x1, x2, x2_dot, x1d, x1d_dot, x1d_ddot`.
    pub inputs: [u32; 6],
    /// Value reference of the input `u_applied` (N) when the master sets it at every point to
    /// the force the plant applied over the step that just ended; `None` (what
    /// [`ControllerPorts::resolve`] gives): never set.
    pub u_applied: Option<u32>,
    /// Index of `u` within `outputs`.
    pub u_index: usize,
    /// Names and value references of the outputs read at every point.
    pub outputs: Vec<(String, u32)>,
}

impl ControllerPorts {
    /// Resolves the ports by name with `lookup` (name to value reference); `outputs` lists the
    /// outputs to record and must contain `u`.
    pub fn resolve(lookup: impl Fn(&str) -> Result<u32>, outputs: &[String]) -> Result<Self> {
        let mut inputs = [0u32; 6];
        for (slot, name) in inputs
            .iter_mut()
            .zip(["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"])
        {
            *slot =
                lookup(name).with_context(|| format!("the controller needs an input {name}"))?;
        }
        let outputs = outputs
            .iter()
            .map(|n| Ok((n.clone(), lookup(n)?)))
            .collect::<Result<Vec<_>>>()?;
        let u_index = outputs
            .iter()
            .position(|(n, _)| n == "u")
            .context("the controller needs an output u")?;
        Ok(Self {
            inputs,
            u_applied: None,
            u_index,
            outputs,
        })
    }

    /// These ports with the measured force fed to the input of value reference `vr`
    /// (`u_applied`, see [`ControllerPorts::u_applied`]).
    pub fn with_u_applied(self, vr: u32) -> Self {
        Self {
            u_applied: Some(vr),
            ..self
        }
    }
}

/// One communication point as the observer sees it.
#[derive(Debug, Clone, Copy)]
pub struct Point<'a> {
    /// Step count.
    pub k: u64,
    /// Time in s (`t0 + k h`).
    pub t: f64,
    /// The reference at `t`.
    pub reference: Reference,
    /// The disturbance applied over the following step, in rad/s^2.
    pub disturbance: f64,
    /// The plant's state at `t`.
    pub state: CartPoleState,
    /// The controller's outputs at `t`, in the order of [`ControllerPorts::outputs`].
    pub outputs: &'a [f64],
}

/// A fixed-step experiment.
pub struct Experiment<'a> {
    /// Start time in s.
    pub start_time: f64,
    /// Step size in s.
    pub step_size: f64,
    /// Number of steps.
    pub steps: u64,
    /// The reference signal.
    pub reference: &'a dyn Fn(f64) -> Reference,
    /// The disturbance in rad/s^2.
    pub disturbance: &'a dyn Fn(f64) -> f64,
}

impl Experiment<'_> {
    /// Time of communication point `k` in s (lossy: `k` is converted to f64).
    pub fn time(&self, k: u64) -> f64 {
        self.start_time + k as f64 * self.step_size
    }
}

/// Sets the controller's inputs from the plant and the reference at `t` (the first point: with
/// [`ControllerPorts::u_applied`], `u_applied = 0` N, as no step has ended yet).
pub fn set_controller_inputs(
    slave: &mut dyn Slave,
    ports: &ControllerPorts,
    plant: &dyn Plant,
    reference: &Reference,
) -> Result<()> {
    set_inputs(slave, ports, plant, reference, 0.0)
}

/// Sets the controller's inputs from the plant and the reference, and `u_applied` (N) to
/// `applied` if the ports have it, in one batch.
fn set_inputs(
    slave: &mut dyn Slave,
    ports: &ControllerPorts,
    plant: &dyn Plant,
    reference: &Reference,
    applied: f64,
) -> Result<()> {
    let values = [
        plant.x1(),
        plant.x2(),
        plant.x2_dot(),
        reference.x1d,
        reference.x1d_dot,
        reference.x1d_ddot,
        applied,
    ];
    match ports.u_applied {
        None => slave.set_real(&ports.inputs, &values[..6]),
        Some(vr) => {
            let i = &ports.inputs;
            slave.set_real(&[i[0], i[1], i[2], i[3], i[4], i[5], vr], &values)
        }
    }
}

/// Runs the closed loop of an initialized controller `slave` with `plant`. `observe` sees every
/// communication point, the last one included. With [`ControllerPorts::u_applied`] each point
/// also sets the force held on the plant over the step that just ended (0 N at the first).
pub fn run_closed_loop(
    slave: &mut dyn Slave,
    ports: &ControllerPorts,
    plant: &mut dyn Plant,
    experiment: &Experiment<'_>,
    observe: &mut dyn FnMut(&Point<'_>),
) -> Result<()> {
    let out_vrs: Vec<u32> = ports.outputs.iter().map(|(_, vr)| *vr).collect();
    let mut outputs = vec![0.0; out_vrs.len()];
    // The force in N held on the plant over the last step (none before the first).
    let mut applied = 0.0;
    for k in 0..=experiment.steps {
        let t = experiment.time(k);
        let reference = (experiment.reference)(t);
        set_inputs(slave, ports, plant, &reference, applied)
            .with_context(|| format!("at t = {t} s"))?;
        slave
            .get_real(&out_vrs, &mut outputs)
            .with_context(|| format!("at t = {t} s"))?;
        let disturbance = (experiment.disturbance)(t);
        observe(&Point {
            k,
            t,
            reference,
            disturbance,
            state: plant.state(),
            outputs: &outputs,
        });
        if k == experiment.steps {
            break;
        }
        applied = outputs[ports.u_index];
        plant.set_force(applied);
        plant.set_disturbance(disturbance);
        plant.step(experiment.step_size);
        slave
            .do_step(t, experiment.step_size)
            .with_context(|| format!("at t = {t} s"))?;
    }
    Ok(())
}

/// Values set on a mock slave, by value reference.
pub type MockValues = HashMap<u32, f64>;
/// Computes a mock output from its value reference and the values set so far.
pub type MockOutput = Box<dyn FnMut(u32, &MockValues) -> Result<f64>>;
/// Called by a mock's `do_step(t, h)` with the values set so far.
pub type MockStep = Box<dyn FnMut(f64, f64, &MockValues) -> Result<()>>;

/// A slave made of closures, for testing the master without an FMU.
pub struct MockSlave {
    /// The Real values set so far, by value reference.
    pub values: MockValues,
    /// Computes an output from the values set so far.
    pub output: MockOutput,
    /// Called by `do_step(t, h)` with the values set so far.
    pub step: MockStep,
}

impl Slave for MockSlave {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        for (vr, v) in vrs.iter().zip(values) {
            self.values.insert(*vr, *v);
        }
        Ok(())
    }

    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            *v = (self.output)(*vr, &self.values)?;
        }
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        (self.step)(t, h, &self.values)
    }
}
