//! `exact-qp` (and `exact-qp-dob`) and `saturated-backstepping`: the backstepping baselines
//! on the controller's fixed model.

use super::law::*;
use anyhow::Result;
use prnn_abc::qp::Qp;

/// `exact-qp`: `u = clip(-P/Q, u_min, u_max)` with `P = T B E`, `Q = T B^2 + R` (eq. 19-23,
/// ERRATA B.3), the limit of the network for an infinite rate, with a fixed model;
/// `exact-qp-dob` with `A + d-hat` in `E`.
#[derive(Debug, Clone)]
pub struct ExactQp {
    settings: BaselineSettings,
    dob: Option<Dob>,
}

impl ExactQp {
    /// The law for `settings`, with the disturbance observer if `with_dob`.
    pub fn new(settings: BaselineSettings, with_dob: bool) -> Self {
        Self {
            settings,
            dob: settings.observer(with_dob),
        }
    }
}

impl ControlLaw for ExactQp {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let s = &self.settings;
        let (terms, b) = s.terms(m, Dob::d_hat(&self.dob));
        let qp = Qp::new(b, terms.e, s.t, s.r, s.u_min, s.u_max);
        let u = qp.solution();
        Dob::record(&mut self.dob, m, u);
        Ok(Command {
            u,
            u_raw: -qp.p / qp.q,
        })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}

/// `saturated-backstepping`: `u = clip(-E/B, u_min, u_max)`, the QP's minimiser for `R = 0`
/// (ERRATA 11, B.3), with a fixed model.
#[derive(Debug, Clone)]
pub struct SaturatedBackstepping(pub BaselineSettings);

impl ControlLaw for SaturatedBackstepping {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (terms, b) = self.0.terms(m, 0.0);
        let raw = -terms.e / b;
        Ok(Command {
            u: self.0.clip(raw),
            u_raw: raw,
        })
    }
    fn advance(&mut self, _t: f64, _h: f64) -> Result<()> {
        Ok(())
    }
}
