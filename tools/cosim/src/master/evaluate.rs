//! The figures the sweeps and the report give for a run of one of the master's controllers
//! ([`evaluate`]), and two such runs in lockstep ([`evaluate_pair`]), both on the master's one
//! closed loop ([`crate::master::ClosedLoop`], whose semantics they share: a sensor between the
//! plant and the controller, figures of the true state, the applied force told to the law).

use crate::baselines::{Controller, ControllerKind};
use crate::import::Fmu;
use crate::master::{simulate, ClosedLoop, LoopPlant};
pub use crate::master::{Outcome, Sample, BALANCE_BAND, BOUND_TOLERANCE, FALL_ANGLE};
use crate::scenario::{PlantKind, Scenario};
use anyhow::Result;
use prnn_abc::plant::AnalyticPlant;

/// Runs `scenario` with controller `kind` on `plant`. The PRNN-ABC variants need `fmu`. With
/// `stop_on_fall` the run ends at the first point where the pole has fallen. `observe` sees every
/// point.
pub fn evaluate(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    plant: PlantKind,
    stop_on_fall: bool,
    observe: &mut dyn FnMut(&Sample<'_>),
) -> Result<Outcome> {
    let plant = LoopPlant::new(scenario, plant)?;
    let controller = Controller::Kind(kind, fmu);
    Ok(simulate(controller, scenario, plant, stop_on_fall, observe)?.0)
}

/// [`evaluate`] with nothing observed, ended with an error once it has run longer than `limit`
/// of wall-clock time ([`ClosedLoop::within`]).
pub fn evaluate_within(
    kind: ControllerKind,
    fmu: Option<&Fmu>,
    scenario: &Scenario,
    plant: PlantKind,
    stop_on_fall: bool,
    limit: std::time::Duration,
) -> Result<Outcome> {
    let plant = LoopPlant::new(scenario, plant)?;
    let controller = Controller::Kind(kind, fmu);
    let run = ClosedLoop::new(controller, scenario, plant, stop_on_fall)?.within(limit);
    Ok(run.run(&mut |_| Ok(()))?.0)
}

/// Runs two evaluations (as [`evaluate`] each, with nothing observed) in lockstep, period by
/// period, and steps their plants together where both are analytic with the same substeps
/// ([`AnalyticPlant::step_pair`]): the two integrators' chains of dependent operations then
/// overlap in the processor. Every figure is the one [`evaluate`] gives for each run alone, to
/// the bit; one run that ends first leaves the other to go on alone.
pub fn evaluate_pair<'a>(
    first: (ControllerKind, &'a Scenario, PlantKind),
    second: (ControllerKind, &'a Scenario, PlantKind),
    fmu: Option<&'a Fmu>,
    stop_on_fall: bool,
) -> Result<(Outcome, Outcome)> {
    let loop_of = |(kind, scenario, plant): (ControllerKind, &'a Scenario, PlantKind)| {
        let plant = LoopPlant::new(scenario, plant)?;
        ClosedLoop::new(Controller::Kind(kind, fmu), scenario, plant, stop_on_fall)
    };
    let mut a = loop_of(first)?;
    let mut b = loop_of(second)?;
    let mut a_on = true;
    let mut b_on = true;
    while a_on || b_on {
        a_on = a_on && a.control(&mut |_| Ok(()))?;
        b_on = b_on && b.control(&mut |_| Ok(()))?;
        match (a_on, b_on, &mut a.plant, &mut b.plant) {
            (true, true, LoopPlant::Analytic(pa), LoopPlant::Analytic(pb)) if a.h == b.h => {
                AnalyticPlant::step_pair(pa, pb, a.h);
            }
            _ => {
                if a_on {
                    a.plant.get_mut().step(a.h);
                }
                if b_on {
                    b.plant.get_mut().step(b.h);
                }
            }
        }
        if a_on {
            a.advance()?;
        }
        if b_on {
            b.advance()?;
        }
    }
    Ok((a.outcome(), b.outcome()))
}
