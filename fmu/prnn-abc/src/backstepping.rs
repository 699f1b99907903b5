//! Backstepping error variables (paper eq. 4-18).

/// A reference trajectory sample: the desired angle and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Desired pole angle `x1d` in rad.
    pub x1d: f64,
    /// Its first derivative `x1d'` in rad/s.
    pub x1d_dot: f64,
    /// Its second derivative `x1d''` in rad/s^2.
    pub x1d_ddot: f64,
}

/// The backstepping terms at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BacksteppingTerms {
    /// Tracking error `S1 = x1 - x1d` in rad (eq. 4).
    pub s1: f64,
    /// Virtual control `gamma1 = -c1 S1` in rad/s (after eq. 10).
    pub gamma1: f64,
    /// Second error `S2 = x2 - x1d' - gamma1` in rad/s (eq. 6).
    pub s2: f64,
    /// `E = A - x1d'' + (c1 + c2) S2 + (1 - c1^2) S1` in rad/s^2, the residual that
    /// `B u` must cancel (eq. 17-19); with it `P = T B E` (ERRATA notation).
    pub e: f64,
    /// Lyapunov value `V = S1^2/2 + S2^2/2` (eq. 14, ERRATA 10).
    pub v: f64,
}

/// Evaluates the backstepping terms for state `(x1, x2)` (rad, rad/s), reference `r`, drift
/// `a = A(x)` in rad/s^2 and gains `c1`, `c2` in 1/s.
///
/// With `S2' = A + B u + d - x1d'' + c1 S2 - c1^2 S1` (eq. 13 with the `+ d` of ERRATA 2) the
/// Lyapunov derivative is `V' = -c1 S1^2 + S2 (E + B u + d - c2 S2)`, so `B u = -E` gives
/// `V' = -c1 S1^2 - c2 S2^2 + S2 d` (eq. 18 holds for `d = 0` only). The controller does not know
/// `d`, so `E` leaves it out.
pub fn terms(x1: f64, x2: f64, r: &Reference, a: f64, c1: f64, c2: f64) -> BacksteppingTerms {
    let s1 = x1 - r.x1d;
    let gamma1 = -c1 * s1;
    let s2 = x2 - r.x1d_dot - gamma1;
    let e = a - r.x1d_ddot + (c1 + c2) * s2 + (1.0 - c1 * c1) * s1;
    BacksteppingTerms {
        s1,
        gamma1,
        s2,
        e,
        v: 0.5 * s1 * s1 + 0.5 * s2 * s2,
    }
}
