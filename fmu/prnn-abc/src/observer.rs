//! The estimator's sampling, shared by the controller and by the disturbance observer that any
//! other controller can use.
//!
//! At a sample time the estimator is fed the interval that just ended (ERRATA B.6): the
//! acceleration over it (the finite difference of `x2`, or the measured `x2_dot`), the regressor
//! at the state that belongs to that acceleration, and the force that acted over it. The
//! controller's estimator ([`crate::Controller`]) and [`DisturbanceObserver`] both call
//! [`update`], so the disturbance estimate a baseline gets is the very one of `rls_mode = 3`,
//! with the parameters held at the model ([`RlsMode::DisturbanceOnly`]).

use crate::inputs::Inputs;
use crate::model::ModelParams;
use crate::rls::{regressor_at, Rls, RlsMode, RlsParams};

/// Where the estimator takes the angular acceleration `x2'` from (ERRATA B.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccelerationSource {
    /// `(x2(t) - x2(t-h)) / h` over the actual last step, with the regressor at the midpoint
    /// state and the force that acted over that step (the default).
    #[default]
    FiniteDifference = 0,
    /// The measured input `x2_dot`, with the regressor at the current state and the force held
    /// over the last step.
    Measured = 1,
}

/// Which force the estimator's regressor takes for the step that ended at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ForceSource {
    /// The controller's own last force (the default): right whenever that force is what drove
    /// the plant, as in every closed loop.
    #[default]
    Command = 0,
    /// The measured force that acted over the last step (the FMU's input `u_applied`, e.g. the
    /// plant FMU's output `u_applied`): for replaying a log the controller did not produce (a
    /// lab experiment, another controller's run), where the controller's own force never
    /// reached the plant. A non-finite measurement falls back to the command for that sample.
    Input = 1,
}

impl ForceSource {
    /// The source for its integer code (0 command, 1 input).
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Self::Command),
            1 => Some(Self::Input),
            _ => None,
        }
    }
}

/// The sample remembered for the next estimator update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Pole angle in rad.
    pub x1: f64,
    /// Pole angular velocity in rad/s.
    pub x2: f64,
    /// Force applied from this sample on, in N.
    pub u: f64,
    /// Length of the step that followed the sample, in s.
    pub h: f64,
}

/// Updates `rls` with the step from the sample `previous` (if any) to the current `inputs`
/// (already saturated), with gravity `g` in m/s^2 and the force that acted over that step taken
/// from `previous` (the command the controller applied).
pub fn update(
    rls: &mut Rls,
    previous: Option<&Sample>,
    source: AccelerationSource,
    g: f64,
    inputs: &Inputs,
) {
    update_with_force(rls, previous, source, g, inputs, None);
}

/// [`update`] with the force that acted over the step: `applied` (N, finite) when given (a
/// measured force, [`ForceSource::Input`]), the command remembered in `previous` otherwise.
pub fn update_with_force(
    rls: &mut Rls,
    previous: Option<&Sample>,
    source: AccelerationSource,
    g: f64,
    inputs: &Inputs,
    applied: Option<f64>,
) {
    let Some(prev) = previous else {
        return;
    };
    let force = applied.unwrap_or(prev.u);
    let (y, x1r, x2r) = match source {
        AccelerationSource::FiniteDifference => (
            (inputs.x2 - prev.x2) / prev.h,
            0.5 * (inputs.x1 + prev.x1),
            0.5 * (inputs.x2 + prev.x2),
        ),
        AccelerationSource::Measured => (inputs.x2_dot, inputs.x1, inputs.x2),
    };
    // One sin_cos for both regressors (the same values as computing each on its own).
    let (s, c) = crate::math::sin_cos(x1r);
    let pi = regressor_at(y, s, c, x2r, force, g);
    rls.update_at(y, &pi, c, prev.h);
}

/// A disturbance observer: the random-walk estimate `d-hat` (rad/s^2) of the lumped
/// disturbance entering `x2'`, exactly as the disturbance RLS (`rls_mode = 3`) forms it, with
/// `theta` held at the model ([`RlsMode::DisturbanceOnly`]; the informed mode runs the same
/// update for the law's `d-hat`).
///
/// Feed it every communication point in order with [`DisturbanceObserver::observe`]: the
/// measured state, the force applied from that point on, and the step that follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    /// The estimator (mode [`RlsMode::DisturbanceOnly`]).
    pub rls: Rls,
    /// The last sample, once one has been observed.
    pub previous: Option<Sample>,
    /// Where the acceleration comes from.
    pub source: AccelerationSource,
    /// Gravity in m/s^2 (the model's).
    pub g: f64,
}

impl DisturbanceObserver {
    /// An observer for the controller's `model` with the random walk and initial variance of
    /// `rls` (its `disturbance_drift` in 1/s and `p0`; its mode is replaced by
    /// [`RlsMode::DisturbanceOnly`]) and acceleration `source`; `d-hat` starts at 0.
    pub fn new(model: &ModelParams, rls: RlsParams, source: AccelerationSource) -> Self {
        let params = RlsParams {
            mode: RlsMode::DisturbanceOnly,
            ..rls
        };
        Self {
            rls: Rls::new(params, model.theta()),
            previous: None,
            source,
            g: model.g,
        }
    }

    /// The current estimate `d-hat` in rad/s^2.
    pub fn d_hat(&self) -> f64 {
        self.rls.d_hat
    }

    /// Feeds the communication point with state `(x1, x2)` (rad, rad/s), measured acceleration
    /// `x2_dot` (rad/s^2, read only with [`AccelerationSource::Measured`]), the force `u` (N)
    /// applied from it on and the step `h` (s) that follows; updates `d-hat` with the step that
    /// ended here.
    pub fn observe(&mut self, x1: f64, x2: f64, x2_dot: f64, u: f64, h: f64) {
        let inputs = Inputs {
            x1,
            x2,
            x2_dot,
            ..Inputs::default()
        }
        .saturated();
        update(
            &mut self.rls,
            self.previous.as_ref(),
            self.source,
            self.g,
            &inputs,
        );
        self.previous = Some(Sample {
            x1: inputs.x1,
            x2: inputs.x2,
            u,
            h,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backstepping::Reference;
    use crate::plant::{AnalyticPlant, Plant};
    use crate::{CartPoleState, Controller, ControllerParams};

    /// The controller in `rls_mode = 4` and an observer fed the same samples and forces hold the
    /// same `d-hat` to the bit, and it converges to a constant `d`.
    #[test]
    fn the_observer_is_the_controllers_disturbance_estimate() {
        for source in [
            AccelerationSource::FiniteDifference,
            AccelerationSource::Measured,
        ] {
            let mut params = ControllerParams::default();
            params.rls.mode = RlsMode::DisturbanceOnly;
            params.acceleration_source = source;
            let plant_model = params.model;
            let mut ctrl = Controller::new(params).unwrap();
            let mut obs = DisturbanceObserver::new(&params.model, params.rls, source);
            let state = CartPoleState {
                x1: 0.1,
                ..CartPoleState::default()
            };
            let mut plant = AnalyticPlant::new(plant_model, state, 4);
            let h = 1e-3;
            let d = 0.7;
            for k in 0..5000 {
                let inputs = Inputs {
                    x1: plant.x1(),
                    x2: plant.x2(),
                    x2_dot: plant.x2_dot(),
                    reference: Reference::default(),
                };
                if k == 0 {
                    ctrl.initialize(&inputs);
                }
                let out = ctrl.outputs(&inputs);
                assert_eq!(out.d_hat.to_bits(), obs.d_hat().to_bits(), "step {k}");
                ctrl.step(&inputs, h);
                obs.observe(inputs.x1, inputs.x2, inputs.x2_dot, out.u, h);
                plant.set_force(out.u);
                plant.set_disturbance(d);
                plant.step(h);
            }
            assert!(
                (obs.d_hat() - d).abs() < 1e-2 * d,
                "{source:?}: {}",
                obs.d_hat()
            );
            // The parameters never moved.
            assert_eq!(obs.rls.theta, params.model.theta());
        }
    }
}
