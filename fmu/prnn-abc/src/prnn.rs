//! The projection recurrent neural network (paper eq. 28-32) that solves the QP of [`crate::qp`],
//! in rate form with its exact flow over a step.
//!
//! The network state `phi` obeys (eq. 31 in rate form, ERRATA 6)
//!
//! ```text
//! phi' = lambda (PR(u - phi) - u),   u = (phi - P) / Q   (eq. 32),   lambda = 1 / vartheta
//! ```
//!
//! With `P` and `Q` frozen the right-hand side is piecewise linear in `phi`:
//! - interior (`u_min <= u - phi <= u_max`, ERRATA 7): `phi' = -lambda phi`, rate `lambda`;
//! - active upper bound (`u - phi > u_max`): `phi' = -(lambda / Q) (phi - (P + Q u_max))`;
//! - active lower bound (`u - phi < u_min`): `phi' = -(lambda / Q) (phi - (P + Q u_min))`.
//!
//! It is continuous with the single equilibrium `phi* = Q clip(-P/Q) + P` (ERRATA 8), at which
//! `u = clip(-P/Q)`, the QP's solution. Every trajectory moves monotonically towards `phi*`, and
//! `u - phi` is affine in `phi`, so a step crosses at most two region boundaries: the flow is a
//! chain of at most three exponentials, evaluated here in closed form for any `lambda h`.

use crate::qp::Qp;

/// Which constraint, if any, is active for the network's projection `PR(u - phi)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    /// `u - phi < u_min`.
    Lower,
    /// `u_min <= u - phi <= u_max`.
    Interior,
    /// `u - phi > u_max`.
    Upper,
}

/// The network's raw output `u = (phi - P) / Q` in N (eq. 32); not projected (ERRATA B.2).
pub fn raw_output(phi: f64, qp: &Qp) -> f64 {
    (phi - qp.p) / qp.q
}

/// The right-hand side `phi' = lambda (PR(u - phi) - u)` for network rate `lambda` in 1/s.
pub fn rate(phi: f64, qp: &Qp, lambda: f64) -> f64 {
    let u = raw_output(phi, qp);
    lambda * (qp.project(u - phi) - u)
}

/// The equilibrium `phi* = Q clip(-P/Q, u_min, u_max) + P` (ERRATA 8).
pub fn equilibrium(qp: &Qp) -> f64 {
    qp.q * qp.solution() + qp.p
}

/// The exponential rate in 1/s and the target of the linear ODE that holds in `regime`.
fn linear_piece(regime: Regime, qp: &Qp, lambda: f64) -> (f64, f64) {
    match regime {
        Regime::Interior => (lambda, 0.0),
        Regime::Upper => (lambda / qp.q, qp.p + qp.q * qp.u_max),
        Regime::Lower => (lambda / qp.q, qp.p + qp.q * qp.u_min),
    }
}

/// The value of `phi` at which `u - phi` equals `bound`, if `u - phi` depends on `phi`.
fn boundary_phi(qp: &Qp, bound: f64) -> Option<f64> {
    let denom = 1.0 - qp.q;
    (denom != 0.0).then(|| (qp.q * bound + qp.p) / denom)
}

/// The regime at `phi`; on a boundary, the one the trajectory enters, given the sign `w_dir` of
/// the motion of `u - phi`.
fn classify(phi: f64, qp: &Qp, w_dir: f64) -> Regime {
    let w = raw_output(phi, qp) - phi;
    if w > qp.u_max || (w == qp.u_max && w_dir > 0.0) {
        Regime::Upper
    } else if w < qp.u_min || (w == qp.u_min && w_dir < 0.0) {
        Regime::Lower
    } else {
        Regime::Interior
    }
}

/// The exact solution at time `h` (s) of the network ODE from `phi0` with `qp` frozen, for rate
/// `lambda` in 1/s. Stable for any `lambda h >= 0`.
pub fn flow(phi0: f64, qp: &Qp, lambda: f64, h: f64) -> f64 {
    let f0 = rate(phi0, qp, lambda);
    if f0 == 0.0 || h <= 0.0 {
        return phi0;
    }
    let dir = f0.signum();
    // d(u - phi)/d(phi) = 1/Q - 1: the direction in which u - phi moves.
    let w_dir = dir * (1.0 / qp.q - 1.0);
    let mut regime = classify(phi0, qp, w_dir);
    let mut phi = phi0;
    let mut remaining = h;
    // At most two boundary crossings, so at most three pieces.
    for _ in 0..3 {
        let (k, target) = linear_piece(regime, qp, lambda);
        let exit = match (regime, w_dir > 0.0, w_dir < 0.0) {
            (Regime::Lower, true, _) => Some((qp.u_min, Regime::Interior)),
            (Regime::Interior, true, _) => Some((qp.u_max, Regime::Upper)),
            (Regime::Upper, _, true) => Some((qp.u_max, Regime::Interior)),
            (Regime::Interior, _, true) => Some((qp.u_min, Regime::Lower)),
            _ => None,
        };
        if let Some((bound, next)) = exit {
            if let Some(pb) = boundary_phi(qp, bound) {
                let ahead = (pb - phi) * dir >= 0.0 && (target - pb) * dir > 0.0;
                if ahead {
                    let tau = crate::math::ln((phi - target) / (pb - target)) / k;
                    if tau < remaining {
                        phi = pb;
                        remaining -= tau;
                        regime = next;
                        continue;
                    }
                }
            }
        }
        return target + (phi - target) * crate::math::exp(-k * remaining);
    }
    phi
}
