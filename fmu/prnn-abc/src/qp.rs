//! The instantaneous constrained QP (paper eq. 19-23) and its exact solution.

/// The data of `min J(u) = Q u^2 / 2 + P u` subject to `u_min <= u <= u_max` (eq. 23).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Qp {
    /// Linear coefficient `P = T B E`, in units of `J` per N.
    pub p: f64,
    /// Quadratic coefficient `Q = T B^2 + R`, always > 0 for `R > 0`.
    pub q: f64,
    /// Lower force bound in N.
    pub u_min: f64,
    /// Upper force bound in N.
    pub u_max: f64,
}

impl Qp {
    /// The QP for input gain `b` (rad/(s^2 N)), residual `e` (rad/s^2), weights `t`, `r` and the
    /// force bounds (eq. 19-22): `P = T B E`, `Q = T B^2 + R`.
    #[inline]
    pub fn new(b: f64, e: f64, t: f64, r: f64, u_min: f64, u_max: f64) -> Self {
        Self {
            p: t * b * e,
            q: t * b * b + r,
            u_min,
            u_max,
        }
    }

    /// The cost `J(u) = Q u^2 / 2 + P u` (eq. 23; the constant third term of eq. 21 dropped).
    pub fn cost(&self, u: f64) -> f64 {
        0.5 * self.q * u * u + self.p * u
    }

    /// Projection onto the box `[u_min, u_max]` (`PR_Psi` of eq. 26).
    #[inline]
    pub fn project(&self, u: f64) -> f64 {
        u.clamp(self.u_min, self.u_max)
    }

    /// The exact minimiser `clip(-P/Q, u_min, u_max)` in N (ERRATA B.3).
    #[inline]
    pub fn solution(&self) -> f64 {
        self.project(-self.p / self.q)
    }
}
