//! PRNN-ABC through the packaged FMU: a controller slave behind [`ControlLaw`] ([`SlaveLaw`]),
//! its ports, and the instantiation with the scenario's typed start values ([`fmu_law`]).

use super::law::*;
use crate::import::{Fmu, Instance, Slave};
use crate::scenario::{Scenario, StartValue};
use anyhow::Context;
use anyhow::Result;
use prnn_abc::{ControllerParams, ForceSource};

/// The controller's ports by value reference: the inputs in the order
/// `x1, x2, x2_dot, x1d, x1d_dot, x1d_ddot`, the measured force `u_applied` if the master feeds
/// it, the force output `u`, and every output read at each communication point.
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
    /// outputs to read and must contain `u`.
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

/// A controller slave (an FMU instance, or any [`Slave`]) behind the [`ControlLaw`]
/// interface: at each point it sets the inputs of the measurement (and, with
/// [`ControllerPorts::u_applied`], the force held on the plant over the step that just ended, 0
/// N before the first step), reads the outputs, and steps the slave in
/// [`ControlLaw::advance`]. The command is `u`, its raw value `u_prnn` if read (else `u`).
pub struct SlaveLaw<S: Slave> {
    slave: S,
    ports: ControllerPorts,
    out_vrs: Vec<u32>,
    names: Vec<String>,
    /// The outputs read at the last point, in the order of the ports.
    values: Vec<f64>,
    raw_index: Option<usize>,
    /// Whether every output read is recorded under its own name (else `u`, `u_raw`).
    records_outputs: bool,
    /// The force in N held on the plant over the step that ends at the next point.
    held: f64,
}

impl<S: Slave> SlaveLaw<S> {
    /// The law of `slave` (in initialization or initialized) with `ports`; with
    /// `records_outputs` the run records every output of the ports under its own name.
    pub fn new(slave: S, ports: ControllerPorts, records_outputs: bool) -> Self {
        let names: Vec<String> = ports.outputs.iter().map(|(n, _)| n.clone()).collect();
        Self {
            slave,
            out_vrs: ports.outputs.iter().map(|(_, vr)| *vr).collect(),
            values: vec![0.0; names.len()],
            raw_index: names.iter().position(|n| n == "u_prnn"),
            names,
            ports,
            records_outputs,
            held: 0.0,
        }
    }

    /// Sets the inputs of the measurement `m` (and `u_applied`, if fed) in one batch.
    pub fn set_inputs(&mut self, m: &Measurement) -> Result<()> {
        let r = &m.reference;
        let values = [
            m.state.x1, m.state.x2, m.x2_dot, r.x1d, r.x1d_dot, r.x1d_ddot, self.held,
        ];
        let i = &self.ports.inputs;
        match self.ports.u_applied {
            None => self.slave.set_real(i, &values[..6]),
            Some(vr) => self
                .slave
                .set_real(&[i[0], i[1], i[2], i[3], i[4], i[5], vr], &values),
        }
    }

    /// The slave.
    pub fn slave_mut(&mut self) -> &mut S {
        &mut self.slave
    }
}

impl<S: Slave> ControlLaw for SlaveLaw<S> {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        self.set_inputs(m)?;
        self.slave.get_real(&self.out_vrs, &mut self.values)?;
        let u = self.values[self.ports.u_index];
        Ok(Command {
            u,
            u_raw: self.raw_index.map_or(u, |i| self.values[i]),
        })
    }
    fn advance(&mut self, t: f64, h: f64) -> Result<()> {
        self.slave.do_step(t, h)
    }
    fn applied(&mut self, u: f64) {
        self.held = u;
    }
    fn output_names(&self) -> Vec<String> {
        if self.records_outputs {
            self.names.clone()
        } else {
            Command::NAMES.iter().map(|s| s.to_string()).collect()
        }
    }
    fn outputs(&self) -> Option<&[f64]> {
        self.records_outputs.then_some(&self.values[..])
    }
}

/// The value reference of the controller FMU's input `u_applied` if the loop feeds it the
/// measured force: `fmu` has that input and the controller's parameters say `force_source =
/// input`.
pub fn measured_force_input(fmu: &Fmu, params: &ControllerParams) -> Option<u32> {
    let var = fmu.variable("u_applied").ok()?;
    (params.force_source == ForceSource::Input && var.causality == "input").then_some(var.vr)
}

/// How a loop instantiates the controller FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FmuOptions<'n> {
    /// The instance's name (in the FMU's messages).
    pub instance: &'n str,
    /// Pass on every log message of the FMU (warnings and errors always are).
    pub echo_log: bool,
    /// Read and record every output of the FMU (else `u` and `u_prnn`, recorded as `u`,
    /// `u_raw`).
    pub all_outputs: bool,
}

impl FmuOptions<'static> {
    /// The evaluations' instance: `controller`, no log echo, `u` and `u_prnn` read.
    pub const EVALUATION: Self = Self {
        instance: "controller",
        echo_log: false,
        all_outputs: false,
    };
}

/// PRNN-ABC through an instance of the packaged FMU: a [`SlaveLaw`] of an [`Instance`].
pub type FmuLaw<'a> = SlaveLaw<Instance<'a>>;

/// A new instance of `fmu` as `options` say, in initialization with the scenario's controller
/// start values (typed, as the scenario gives them) and `rls_mode` (if given, instead of the
/// scenario's), its inputs at the first measurement `first`, initialized. With `force_source =
/// input` in `params` (the decoded start values) and an input `u_applied` in the FMU, every
/// point also sets `u_applied` to the force held on the plant over the step that just ended.
pub fn fmu_law<'a>(
    fmu: &'a Fmu,
    scenario: &Scenario,
    params: &ControllerParams,
    rls_mode: Option<i32>,
    first: &Measurement,
    options: FmuOptions<'_>,
) -> Result<FmuLaw<'a>> {
    let mut instance = fmu.instantiate(options.instance, options.echo_log)?;
    instance.enter_initialization(0.0, Some(scenario.stop_time))?;
    for (key, value) in &scenario.controller {
        if key == "rls_mode" && rls_mode.is_some() {
            continue;
        }
        instance
            .set_start(key, value)
            .with_context(|| format!("scenario key controller.{key}"))?;
    }
    if let Some(mode) = rls_mode {
        instance.set_start("rls_mode", &StartValue::Integer(mode.into()))?;
    }
    let outputs: Vec<String> = if options.all_outputs {
        fmu.with_causality("output")
            .map(|v| v.name.clone())
            .collect()
    } else {
        vec!["u".into(), "u_prnn".into()]
    };
    let mut ports = ControllerPorts::resolve(|n| Ok(fmu.variable(n)?.vr), &outputs)?;
    if let Some(vr) = measured_force_input(fmu, params) {
        ports = ports.with_u_applied(vr);
    }
    let mut law = SlaveLaw::new(instance, ports, options.all_outputs);
    law.set_inputs(first)?;
    law.slave.exit_initialization()?;
    Ok(law)
}
