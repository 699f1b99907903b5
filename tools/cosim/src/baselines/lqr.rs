//! `lqr` (and `lqr-dob`): the discrete LQR on the linearised pole, and the error state and
//! feedforward the linear baselines share.

use super::law::*;
use crate::baselines::linear::{dare, PoleLinearisation, Weights};
use anyhow::Result;
use nalgebra::{RowVector2, Vector2};

/// The error state `z = [x1 - x1d, x2 - x1d']` and the linearised feedforward
/// `u_ff = (x1d'' - a x1d - d_hat) / b` that holds the linear model `x1'' = a x1 + b u + d` on
/// the reference (`d_hat` in rad/s^2; 0 without a disturbance estimate).
pub(crate) fn error_and_feedforward(
    lin: &PoleLinearisation,
    m: &Measurement,
    d_hat: f64,
) -> (Vector2<f64>, f64) {
    let r = &m.reference;
    (
        Vector2::new(m.state.x1 - r.x1d, m.state.x2 - r.x1d_dot),
        (r.x1d_ddot - lin.a * r.x1d - d_hat) / lin.b,
    )
}

/// `lqr`: `u = clip(u_ff - K z)` with the infinite-horizon gain `K` of the exact ZOH
/// discretisation at the communication step (see [`crate::baselines::linear`]; weights
/// [`Weights::default`]); `lqr-dob` with the disturbance feedforward `-d-hat / b` in `u_ff`.
#[derive(Debug, Clone)]
pub struct Lqr {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    gain: RowVector2<f64>,
    dob: Option<Dob>,
}

impl Lqr {
    /// The LQR for the controller's model in `settings` at the communication step `h` (s), with
    /// the disturbance observer if `with_dob`.
    pub fn new(settings: BaselineSettings, weights: Weights, h: f64, with_dob: bool) -> Self {
        let lin = PoleLinearisation::of(&settings.model);
        Self {
            settings,
            lin,
            gain: dare(&lin.discretise(h), &weights).1,
            dob: settings.observer(with_dob),
        }
    }

    /// The gain `K` (N/rad, N s/rad), `u = u_ff - K z`.
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }
}

impl ControlLaw for Lqr {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.dob));
        let raw = u_ff - (self.gain * z)[0];
        let u = self.settings.clip(raw);
        Dob::record(&mut self.dob, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}
