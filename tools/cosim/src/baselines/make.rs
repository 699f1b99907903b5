//! Which controller a loop runs ([`Controller`]) and the law of each ([`make_controller`]): in
//! a file of its own because it stands on every law of the room, which stand on `mod.rs`.

use super::law::*;
use super::{
    fmu_law, Adaptation, ExactQp, FmuOptions, Lqr, LqrAdaptive, Mpc, MpcSettings,
    SaturatedBackstepping,
};
use crate::import::Fmu;
use crate::scenario::Scenario;
use anyhow::Context;
use anyhow::{bail, Result};
use prnn_abc::ControllerParams;

/// Which controller a closed loop runs.
#[derive(Clone, Copy)]
pub enum Controller<'a> {
    /// One of the master's controllers; the PRNN-ABC variants through `fmu`, instantiated for
    /// evaluation ([`FmuOptions::EVALUATION`]).
    Kind(ControllerKind, Option<&'a Fmu>),
    /// The controller FMU with the scenario's start values as they are (its own `rls_mode`),
    /// instantiated as `options` say.
    Fmu(&'a Fmu, FmuOptions<'a>),
}

impl Controller<'_> {
    /// Its name in messages: the controller's, or `the FMU`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Kind(kind, _) => kind.name(),
            Self::Fmu(..) => "the FMU",
        }
    }

    /// The `rls_mode` it sets instead of the scenario's (a PRNN-ABC variant's).
    pub fn rls_mode(&self) -> Option<i32> {
        match self {
            Self::Kind(kind, _) => kind.rls_mode(),
            Self::Fmu(..) => None,
        }
    }

    /// Whether it reads the measured acceleration `x2_dot` with `acceleration_source =
    /// measured`: the FMU and every controller with an estimator.
    pub fn reads_acceleration(&self) -> bool {
        match self {
            Self::Kind(kind, _) => kind.rls_mode().is_some() || kind.estimates_disturbance(),
            Self::Fmu(..) => true,
        }
    }

    /// Its parameters: the scenario's start values decoded by the FMU's variable table
    /// ([`controller_params`]) with its `rls_mode`.
    pub fn params(&self, scenario: &Scenario) -> Result<ControllerParams> {
        controller_params(&scenario.controller, self.rls_mode())
    }
}

/// The law of `controller` for `scenario`, whose decoded start values are `params`, set up with
/// the first measurement `first`; the PRNN-ABC variants need the packaged FMU.
pub fn make_controller<'a>(
    controller: Controller<'a>,
    scenario: &Scenario,
    params: &ControllerParams,
    first: &Measurement,
) -> Result<Box<dyn ControlLaw + 'a>> {
    let kind = match controller {
        Controller::Fmu(fmu, options) => {
            return Ok(Box::new(fmu_law(
                fmu, scenario, params, None, first, options,
            )?))
        }
        Controller::Kind(kind, fmu) => {
            if let Some(mode) = kind.rls_mode() {
                let fmu = fmu.with_context(|| format!("{} needs the packaged FMU", kind.name()))?;
                return Ok(Box::new(fmu_law(
                    fmu,
                    scenario,
                    params,
                    Some(mode),
                    first,
                    FmuOptions::EVALUATION,
                )?));
            }
            kind
        }
    };
    let s = BaselineSettings::from_params(params);
    let dob = kind.estimates_disturbance();
    let h = scenario.step_size;
    Ok(match kind {
        ControllerKind::ExactQp | ControllerKind::ExactQpDob => Box::new(ExactQp::new(s, dob)),
        ControllerKind::SaturatedBackstepping => Box::new(SaturatedBackstepping(s)),
        ControllerKind::Lqr | ControllerKind::LqrDob => {
            Box::new(Lqr::new(s, scenario.lqr_weights, h, dob))
        }
        ControllerKind::LqrAdaptive => Box::new(LqrAdaptive::new(
            s,
            scenario.lqr_weights,
            h,
            Adaptation::Informed,
        )),
        ControllerKind::Mpc | ControllerKind::MpcDob => {
            let mpc = MpcSettings {
                weights: scenario.lqr_weights,
                ..MpcSettings::default()
            };
            Box::new(Mpc::new(s, mpc, h, dob)?)
        }
        other => bail!("{} runs through the FMU", other.name()),
    })
}

/// The controller `kind` for `scenario`; the PRNN-ABC variants need the packaged `fmu`.
pub fn make_law<'a>(
    kind: ControllerKind,
    fmu: Option<&'a Fmu>,
    scenario: &Scenario,
    first: &Measurement,
) -> Result<Box<dyn ControlLaw + 'a>> {
    let controller = Controller::Kind(kind, fmu);
    let params = controller.params(scenario)?;
    make_controller(controller, scenario, &params, first)
}
