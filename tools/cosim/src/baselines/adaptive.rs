//! `lqr-adaptive`: certainty-equivalence LQR on the informed estimator's estimates.

use super::error_and_feedforward;
use super::law::*;
use crate::baselines::linear::{dare, PoleLinearisation, Weights};
use anyhow::Result;
use nalgebra::RowVector2;
use prnn_abc::model::Theta;
use prnn_abc::rls::{Rls, RlsMode, RlsParams};

/// How `lqr-adaptive`'s estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adaptation {
    /// The informed estimator of `prnn-abc` (`rls_mode = 5`): `theta-hat` and `d-hat` adapt
    /// (the controller `lqr-adaptive`).
    Informed,
    /// `theta-hat` held at the model: the estimator in the disturbance-only mode
    /// (`rls_mode = 4`), which is `lqr-dob`'s disturbance observer, so the law is `lqr-dob`'s.
    Frozen,
}

/// The relative change of any component of `theta-hat` since the last design beyond which
/// [`LqrAdaptive`] solves the Riccati equation again.
pub const REDESIGN_THRESHOLD: f64 = 1e-3;

/// `lqr-adaptive`: certainty-equivalence LQR, `lqr-dob`'s law on the model that the
/// controller crate's informed estimator identifies (the estimates of `prnn-abc`).
///
/// The estimator is [`prnn_abc::rls::Rls`] in [`RlsMode::Informed`] with the scenario's settings
/// (the FMU's defaults otherwise), sampled by [`prnn_abc::observer`] exactly as the FMU's
/// controller and the `-dob` baselines sample theirs: at every communication point it is fed
/// the step that just ended (the finite difference of `x2` with the regressor at the midpoint,
/// or the measured `x2_dot`, and the force applied over the step). It gives `theta-hat` and
/// `d-hat`; before it has data `theta-hat` is the controller's model and `d-hat = 0`.
///
/// The law is `u = clip(u_ff - K z)`, `u_ff = (x1d'' - a x1d - d-hat) / b`, as `lqr-dob`'s, with
/// the linearisation `a`, `b` ([`PoleLinearisation::of_theta`]) and the gain `K` (the DARE
/// solution at the communication step for the scenario's weights, [`dare`]) of the *design*
/// estimate `theta-d`, the `theta-hat` of the last design.
///
/// The redesign rule: after each estimator update (in [`ControlLaw::advance`]) the design is
/// redone, `theta-d = theta-hat`, when some component has moved by more than
/// [`REDESIGN_THRESHOLD`] relative to `theta-d`, `|theta-hat_i - theta-d_i| >
/// 1e-3 |theta-d_i|`; otherwise `a`, `b` and `K` are kept. So `theta-d` never lags `theta-hat`
/// by more than 0.1 % in any component, and a `theta-hat` that stays at the model (the exact
/// model without excitation, or [`Adaptation::Frozen`]) never triggers a design after the first.
/// A design is one linearisation, one ZOH discretisation and one [`dare`] from `P = Q`, iterated
/// to convergence: measured at 1 ms on the default model, about 75 us, the cost of some 200
/// periods of `lqr-dob` with its plant (see [`LqrAdaptive::designs`] for the count). A period
/// without one costs `lqr-dob`'s law plus the informed update: measured over 10 s of
/// `regulation-0.2` (one design), 470 ns a period with the analytic plant against 380 ns for
/// `lqr-dob`; with the controller's `l` 40 % long and `d = 0.1 sin 2t` (93 designs in 10 s),
/// 1.7 us against 0.9 us. Designing every period would cost some 75 us a period.
#[derive(Debug, Clone)]
pub struct LqrAdaptive {
    settings: BaselineSettings,
    weights: Weights,
    h: f64,
    lin: PoleLinearisation,
    gain: RowVector2<f64>,
    designed: Theta,
    estimator: Option<Dob>,
    designs: u64,
}

impl LqrAdaptive {
    /// The law for the controller's model and estimator settings in `settings`, the stage
    /// `weights` and the communication step `h` (s); `adaptation` chooses the estimator. The
    /// first design is on the model.
    pub fn new(
        settings: BaselineSettings,
        weights: Weights,
        h: f64,
        adaptation: Adaptation,
    ) -> Self {
        let mut estimator = settings.observer(true);
        if let (Adaptation::Informed, Some(dob)) = (adaptation, estimator.as_mut()) {
            let params = RlsParams {
                mode: RlsMode::Informed,
                ..settings.rls
            };
            dob.observer.rls = Rls::new(params, settings.model.theta());
        }
        let designed = settings.model.theta();
        let lin = PoleLinearisation::of_theta(&designed, settings.model.g);
        Self {
            settings,
            weights,
            h,
            lin,
            gain: dare(&lin.discretise(h), &weights).1,
            designed,
            estimator,
            designs: 1,
        }
    }

    /// The current estimate `theta-hat = [m/(mc+m), 1/l, 1/(l (mc+m))]` (eq. 36).
    pub fn theta(&self) -> Theta {
        self.estimator
            .as_ref()
            .map_or(self.settings.model.theta(), |d| d.observer.rls.theta)
    }

    /// The current disturbance estimate `d-hat` in rad/s^2.
    pub fn d_hat(&self) -> f64 {
        Dob::d_hat(&self.estimator)
    }

    /// The estimate `theta-d` the law is designed on (the `theta-hat` of the last design).
    pub fn designed_theta(&self) -> Theta {
        self.designed
    }

    /// The linearisation of the design estimate.
    pub fn linearisation(&self) -> PoleLinearisation {
        self.lin
    }

    /// The gain `K` (N/rad, N s/rad) of the design estimate, `u = u_ff - K z`.
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }

    /// How many designs (Riccati solutions) it has made, the first, on the model, included.
    pub fn designs(&self) -> u64 {
        self.designs
    }

    /// Whether `theta` has moved from the design estimate by more than [`REDESIGN_THRESHOLD`]
    /// in some component (relative to the design estimate).
    pub fn needs_design(&self, theta: &Theta) -> bool {
        theta
            .iter()
            .zip(self.designed.iter())
            .any(|(v, d)| (v - d).abs() > REDESIGN_THRESHOLD * d.abs())
    }
}

impl ControlLaw for LqrAdaptive {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.estimator));
        let raw = u_ff - (self.gain * z)[0];
        let u = self.settings.clip(raw);
        Dob::record(&mut self.estimator, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.estimator, h);
        let theta = self.theta();
        if self.needs_design(&theta) {
            let lin = PoleLinearisation::of_theta(&theta, self.settings.model.g);
            let gain = dare(&lin.discretise(self.h), &self.weights).1;
            if lin.a.is_finite() && lin.b.is_finite() && gain.iter().all(|k| k.is_finite()) {
                self.lin = lin;
                self.gain = gain;
                self.designed = theta;
                self.designs += 1;
            }
        }
        Ok(())
    }
}
