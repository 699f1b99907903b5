//! The controller's inputs at a sample time and their saturation: what the controller, the
//! estimator's sampling ([`crate::observer`]) and the closed loops ([`crate::sim`]) all take.

use crate::backstepping::Reference;

/// The controller's inputs at a sample time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs {
    /// Measured pole angle in rad.
    pub x1: f64,
    /// Measured pole angular velocity in rad/s.
    pub x2: f64,
    /// Measured angular acceleration in rad/s^2 (used only with
    /// [`crate::observer::AccelerationSource::Measured`]).
    pub x2_dot: f64,
    /// Reference and its derivatives.
    pub reference: Reference,
}

/// Inputs beyond this magnitude are saturated before use (rad, rad/s, rad/s^2).
pub const INPUT_LIMIT: f64 = 1e100;

/// `v` clamped to `[-limit, limit]`, NaN as 0.
pub fn saturate(v: f64, limit: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(-limit, limit)
    }
}

impl Inputs {
    /// Every component clamped to +-[`INPUT_LIMIT`] (NaN as 0).
    pub fn saturated(&self) -> Self {
        let s = |v: f64| saturate(v, INPUT_LIMIT);
        Self {
            x1: s(self.x1),
            x2: s(self.x2),
            x2_dot: s(self.x2_dot),
            reference: Reference {
                x1d: s(self.reference.x1d),
                x1d_dot: s(self.reference.x1d_dot),
                x1d_ddot: s(self.reference.x1d_ddot),
            },
        }
    }
}
