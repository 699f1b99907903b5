//! The legal range of every parameter, inclusive at both ends. The FMU's variable table declares
//! exactly these as FMI `min` and `max`, the FMI layer enforces them on every set, and the
//! controller's own checks ([`crate::ControllerParams::validate`]) use the same numbers, so a
//! declared range is always the enforced one.
//!
//! The limits keep every derived quantity finite for any finite input (see docs/robustness.md,
//! the FMUs' answer to bad input); they are far outside any physically sensible value.

use crate::error::ParamError;

/// An inclusive range `[min, max]` of one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// The parameter's name, as in the FMU's variable table.
    pub name: &'static str,
    /// Smallest legal value.
    pub min: f64,
    /// Largest legal value.
    pub max: f64,
}

impl Limit {
    /// Rejects a value that is not finite or outside `[min, max]`, naming the parameter.
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        ParamError::check_range(self.name, value, self.min, self.max)
    }
}

const fn limit(name: &'static str, min: f64, max: f64) -> Limit {
    Limit { name, min, max }
}

/// Backstepping gain `c1` in 1/s.
pub const C1: Limit = limit("c1", 1e-6, 1e6);
/// Backstepping gain `c2` in 1/s.
pub const C2: Limit = limit("c2", 1e-6, 1e6);
/// Tracking weight `T` (dimensionless).
pub const T: Limit = limit("T", 1e-12, 1e12);
/// Effort weight `R` in rad^2/(N^2 s^4).
pub const R: Limit = limit("R", 1e-12, 1e12);
/// Network rate `lambda` in 1/s.
pub const PRNN_RATE: Limit = limit("prnn_rate", 1e-6, 1e12);
/// Lower force bound in N (must also lie below `u_max`).
pub const U_MIN: Limit = limit("u_min", -1e12, 1e12);
/// Upper force bound in N (must also lie above `u_min`).
pub const U_MAX: Limit = limit("u_max", -1e12, 1e12);
/// Gravitational acceleration in m/s^2.
pub const G: Limit = limit("g", 0.0, 1e4);
/// Cart mass in kg.
pub const M_C: Limit = limit("m_c", 1e-6, 1e6);
/// Pole mass in kg.
pub const M: Limit = limit("m", 1e-6, 1e6);
/// Pivot to centre of mass distance in m.
pub const L: Limit = limit("l", 1e-6, 1e6);
/// RLS forgetting factor (dimensionless); below 0.5 the estimator would forget more than half
/// of its information at every sample.
pub const RLS_FORGETTING: Limit = limit("rls_forgetting", 0.5, 1.0);
/// Initial RLS covariance (dimensionless).
pub const RLS_P0: Limit = limit("rls_p0", 1e-12, 1e12);
/// Lower projection bound of `1/l` in 1/m.
pub const THETA2_MIN: Limit = limit("theta2_min", 1e-12, 1e12);
/// Upper projection bound of `1/l` in 1/m.
pub const THETA2_MAX: Limit = limit("theta2_max", 1e-12, 1e12);
/// Lower projection bound of `1/(l (m_c + m))` in 1/(kg m).
pub const THETA3_MIN: Limit = limit("theta3_min", 1e-12, 1e12);
/// Upper projection bound of `1/(l (m_c + m))` in 1/(kg m).
pub const THETA3_MAX: Limit = limit("theta3_max", 1e-12, 1e12);
/// Random-walk drift rate `q` of the disturbance estimate in 1/s (disturbance mode).
pub const RLS_DISTURBANCE_DRIFT: Limit = limit("rls_disturbance_drift", 0.0, 1e12);
/// Standard deviation of the acceleration sample's noise in rad/s^2 (informed mode).
pub const RLS_NOISE: Limit = limit("rls_noise", 1e-9, 1e6);
/// Relative standard deviation of the parameters' prior around the model (informed mode,
/// dimensionless).
pub const RLS_PRIOR_SPREAD: Limit = limit("rls_prior_spread", 1e-9, 1e6);
/// Random-walk drift rate of the identification filter's disturbance in (rad/s^2)^2/s
/// (informed mode).
pub const RLS_IDENTIFICATION_DRIFT: Limit = limit("rls_identification_drift", 0.0, 1e12);
/// Jump threshold of the informed mode in predicted standard deviations (dimensionless).
pub const RLS_JUMP_THRESHOLD: Limit = limit("rls_jump_threshold", 1.0, 1e6);
