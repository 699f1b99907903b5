//! The linearised pole subsystem and the linear-quadratic machinery of the `lqr` and `mpc`
//! baselines: exact zero-order-hold discretisation and the discrete algebraic Riccati equation.
//!
//! The baselines regulate the same two states as PRNN-ABC, the angle error and its rate; the cart
//! is left free, as in the paper (ERRATA B.9). Linearising eq. 1-3 at the upright
//! (`x1 = x2 = 0`, `u = 0`) gives `x1'' = a x1 + b u` with, in terms of
//! `theta = [m/(mc+m), 1/l, 1/(l (mc+m))]` (eq. 36),
//! `a = g theta2 / (4/3 - theta1)` in 1/s^2 and `b = theta3 / (4/3 - theta1)` in rad/(s^2 N).

use nalgebra::{Matrix2, RowVector2, Vector2};
use prnn_abc::model::{ModelParams, Theta};

/// `x1'' = a x1 + b u`: the pole subsystem linearised at the upright.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleLinearisation {
    /// Gravity term `a = dA/dx1` at the upright, in 1/s^2 (> 0: the upright is unstable).
    pub a: f64,
    /// Input gain `b = B(0)` in rad/(s^2 N).
    pub b: f64,
}

impl PoleLinearisation {
    /// The linearisation of the analytic model with parameters `p`.
    pub fn of(p: &ModelParams) -> Self {
        Self::of_theta(&p.theta(), p.g)
    }

    /// The linearisation of the model with regression parameters `theta` (eq. 36; estimated
    /// ones, e.g.) and gravity `g` in m/s^2: the same bits as [`PoleLinearisation::of`] for
    /// `theta = p.theta()`, `g = p.g`.
    pub fn of_theta(theta: &Theta, g: f64) -> Self {
        let den = 4.0 / 3.0 - theta[0];
        Self {
            a: g * theta[1] / den,
            b: theta[2] / den,
        }
    }

    /// The exact zero-order-hold discretisation over `h` seconds of `z' = F z + G u` with
    /// `F = [[0, 1], [a, 0]]`, `G = [0, b]`: with `w = sqrt(a)`,
    /// `Ad = [[cosh wh, sinh(wh)/w], [w sinh wh, cosh wh]]` and
    /// `Bd = b [(cosh wh - 1)/a, sinh(wh)/w]`.
    pub fn discretise(&self, h: f64) -> Discrete {
        let w = self.a.sqrt();
        let (c, s) = ((w * h).cosh(), (w * h).sinh());
        Discrete {
            ad: Matrix2::new(c, s / w, w * s, c),
            bd: Vector2::new(self.b * (c - 1.0) / self.a, self.b * s / w),
            h,
        }
    }
}

/// A discrete-time pair `z(k+1) = Ad z(k) + Bd u(k)` for a step of `h` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    /// State transition over one step.
    pub ad: Matrix2<f64>,
    /// Input matrix over one step, in (rad, rad/s) per N.
    pub bd: Vector2<f64>,
    /// Step in s.
    pub h: f64,
}

pub use crate::scenario::Weights;

/// One step of the Riccati recursion: from the cost-to-go `p` of step `k+1`, the gain `K` of
/// step `k` (`u = -K z`) and the cost-to-go of step `k`:
/// `K = (r + Bd' P Bd)^-1 Bd' P Ad`, `P_k = Q + Ad' P (Ad - Bd K)`.
pub fn riccati_step(
    d: &Discrete,
    w: &Weights,
    p: &Matrix2<f64>,
) -> (RowVector2<f64>, Matrix2<f64>) {
    let pb = p * d.bd;
    let k = (pb.transpose() * d.ad) / (w.r + (d.bd.transpose() * pb)[0]);
    let next = w.q() + d.ad.transpose() * p * (d.ad - d.bd * k);
    // Symmetrise against round-off.
    (k, (next + next.transpose()) * 0.5)
}

/// The stabilising solution of the discrete algebraic Riccati equation
/// `P = Q + Ad' P Ad - Ad' P Bd (r + Bd' P Bd)^-1 Bd' P Ad` and the infinite-horizon gain `K`
/// (`u = -K z`), by the structure-preserving doubling algorithm (E. K.-W. Chu, H.-Y. Fan,
/// W.-W. Lin, *A structure-preserving doubling algorithm for continuous-time algebraic
/// Riccati equations*, Linear Algebra Appl. 396, 2005, in its discrete form): with `A0 = Ad`,
/// `G0 = Bd r^-1 Bd'`, `H0 = Q`, each step `W = (I + G H)^-1`, `A <- A W A`,
/// `G <- G + A W G A'`, `H <- H + A' H W A` doubles the horizon, and `H` converges
/// quadratically to `P` (about 15 steps at a 1 ms step, where the plain recursion needs
/// thousands). It stops when the relative change of `H` falls below 1e-15 (at most 64 steps);
/// `K` then comes from one step of [`riccati_step`]'s gain formula at `P`.
pub fn dare(d: &Discrete, w: &Weights) -> (Matrix2<f64>, RowVector2<f64>) {
    let mut a = d.ad;
    let mut g = d.bd * d.bd.transpose() / w.r;
    let mut h = w.q();
    for _ in 0..64 {
        let Some(inv) = (Matrix2::identity() + g * h).try_inverse() else {
            break;
        };
        let a_inv = a * inv;
        let h_next = h + a.transpose() * h * inv * a;
        let g_next = g + a_inv * g * a.transpose();
        a = a_inv * a;
        let change = (h_next - h).norm() / h_next.norm();
        // Symmetrise against round-off.
        h = (h_next + h_next.transpose()) * 0.5;
        g = (g_next + g_next.transpose()) * 0.5;
        if change < 1e-15 {
            break;
        }
    }
    let pb = h * d.bd;
    let k = (pb.transpose() * d.ad) / (w.r + (d.bd.transpose() * pb)[0]);
    (h, k)
}
