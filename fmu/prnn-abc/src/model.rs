//! The analytic cart-pole model of the paper (eq. 1-3) and the cart's own motion.
//!
//! # Sign convention
//! - `x1` is the pole angle from upright in rad, counter-clockwise positive: a positive `x1` leans
//!   the top of the pole towards -x.
//! - `x2 = x1'` in rad/s.
//! - `u` is the horizontal force on the cart along +x in N.
//! - `d` is a disturbance that enters `x2'` directly, in rad/s^2 (ERRATA B.5).
//!
//! With these conventions the paper's equation (1) is exact for a frictionless cart with a uniform
//! rod of length `2 l` (inertia `m l^2 / 3` about its centre) on a frictionless pivot:
//!
//! ```text
//! x2' = A(x) + B(x) u + d
//! A = (g sin x1 - m l x2^2 cos x1 sin x1 / (mc + m)) / (l (4/3 - m cos^2 x1 / (mc + m)))
//! B = (cos x1 / (mc + m))                            / (l (4/3 - m cos^2 x1 / (mc + m)))
//! ```
//!
//! The cart follows from the horizontal momentum of the whole system,
//! `d/dt((mc + m) xc' - m l cos(x1) x1') = u`, i.e.
//! `xc'' = (u + m l (x2' cos x1 - x2^2 sin x1)) / (mc + m)`.
//! The disturbance is modelled as a torque on the pole, which changes no horizontal momentum.

use crate::error::ParamError;

/// Physical parameters of the cart-pole (paper, Table 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelParams {
    /// Gravitational acceleration in m/s^2; typical 9.8.
    pub g: f64,
    /// Mass of the cart in kg; typical 1.
    pub m_c: f64,
    /// Mass of the pole in kg; typical 0.1.
    pub m: f64,
    /// Distance from the pivot to the pole's centre of mass in m (half the rod length); typical 0.5.
    pub l: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            g: 9.8,
            m_c: 1.0,
            m: 0.1,
            l: 0.5,
        }
    }
}

/// The state of the pendulum alone: angle and angular velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoleState {
    /// Pole angle from upright in rad, counter-clockwise positive.
    pub x1: f64,
    /// Pole angular velocity in rad/s.
    pub x2: f64,
}

/// The full cart-pole state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartPoleState {
    /// Pole angle from upright in rad, counter-clockwise positive.
    pub x1: f64,
    /// Pole angular velocity in rad/s.
    pub x2: f64,
    /// Cart position along +x in m.
    pub xc: f64,
    /// Cart velocity along +x in m/s.
    pub vc: f64,
}

/// The regression parameters `theta = [m/(mc+m), 1/l, 1/(l (mc+m))]` (eq. 36, ERRATA 14).
pub type Theta = nalgebra::Vector3<f64>;

impl ModelParams {
    /// Checks the ranges of [`crate::limits`]: `g` in [0, 1e4] m/s^2, the masses and the length
    /// in [1e-6, 1e6] (kg, m). The limits keep every derived quantity finite.
    pub fn validate(&self) -> Result<(), ParamError> {
        use crate::limits::{G, L, M, M_C};
        G.check(self.g)?;
        M_C.check(self.m_c)?;
        M.check(self.m)?;
        L.check(self.l)
    }

    /// Total mass `mc + m` in kg.
    pub fn total_mass(&self) -> f64 {
        self.m_c + self.m
    }

    /// The regression parameters of these physical parameters (eq. 36).
    pub fn theta(&self) -> Theta {
        let mt = self.total_mass();
        Theta::new(self.m / mt, 1.0 / self.l, 1.0 / (self.l * mt))
    }

    /// Drift term `A(x)` in rad/s^2 (paper eq. 3).
    pub fn a(&self, x: PoleState) -> f64 {
        a_from_theta(&self.theta(), self.g, x)
    }

    /// Input gain `B(x)` in rad/(s^2 N) (paper eq. 3).
    pub fn b(&self, x: PoleState) -> f64 {
        b_from_theta(&self.theta(), x)
    }

    /// Angular acceleration `x2' = A + B u + d` in rad/s^2 for a force `u` in N and a
    /// disturbance `d` in rad/s^2, evaluated as [`Dynamics::derivative`] does it: with `A` and
    /// `B u` over their common denominator, one division.
    pub fn pole_acceleration(&self, x: PoleState, u: f64, d: f64) -> f64 {
        let state = CartPoleState {
            x1: x.x1,
            x2: x.x2,
            ..CartPoleState::default()
        };
        Dynamics::new(self).derivative(&state, u, d).x2
    }

    /// Cart acceleration in m/s^2 for a given pole acceleration `x2_dot` in rad/s^2 and force `u`
    /// in N, from the horizontal momentum balance (see the module documentation).
    pub fn cart_acceleration(&self, x: PoleState, x2_dot: f64, u: f64) -> f64 {
        let (s, c) = crate::math::sin_cos(x.x1);
        (u + self.m * self.l * (x2_dot * c - x.x2 * x.x2 * s)) / self.total_mass()
    }

    /// Time derivative of the full state for a force `u` in N and a disturbance `d` in rad/s^2:
    /// [`ModelParams::pole_acceleration`] and [`ModelParams::cart_acceleration`], to the bit.
    pub fn derivative(&self, x: &CartPoleState, u: f64, d: f64) -> CartPoleState {
        Dynamics::new(self).derivative(x, u, d)
    }

    /// Mechanical energy (kinetic plus potential, zero potential at the pivot height) in J.
    pub fn energy(&self, x: &CartPoleState) -> f64 {
        let c = crate::math::cos(x.x1);
        let mt = self.total_mass();
        let kinetic = 0.5 * mt * x.vc * x.vc - self.m * self.l * c * x.vc * x.x2
            + 0.5 * (4.0 / 3.0) * self.m * self.l * self.l * x.x2 * x.x2;
        kinetic + self.m * self.g * self.l * c
    }

    /// Horizontal momentum of the cart and pole in kg m/s.
    pub fn horizontal_momentum(&self, x: &CartPoleState) -> f64 {
        self.total_mass() * x.vc - self.m * self.l * crate::math::cos(x.x1) * x.x2
    }

    /// The rod's moment of inertia about its centre of mass, `m (2 l)^2 / 12`, in kg m^2.
    pub fn pole_inertia(&self) -> f64 {
        self.m * ((2.0 * self.l) * (2.0 * self.l)) / 12.0
    }
}

/// Drift term `A` from regression parameters (ERRATA B.8):
/// `A = (g th2 sin x1 - th1 x2^2 sin x1 cos x1) / (4/3 - th1 cos^2 x1)`, in rad/s^2. It uses the
/// velocity squared, as eq. 1 does; the paper's eq. 42 writes the acceleration (ERRATA 18).
pub fn a_from_theta(theta: &Theta, g: f64, x: PoleState) -> f64 {
    let (s, c) = crate::math::sin_cos(x.x1);
    (g * theta[1] * s - theta[0] * x.x2 * x.x2 * s * c) / (4.0 / 3.0 - theta[0] * c * c)
}

/// The analytic model's derivative with its constant factors computed once (the regression
/// parameters, `m l`, the total mass) and one `sin_cos` per evaluation, for integrators that
/// evaluate it many times per step. [`ModelParams::pole_acceleration`] is its `x2'`, and
/// [`ModelParams::cart_acceleration`] performs the same floating-point operations in the same
/// order as its `vc'`, so the results are the same to the bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// Gravitational acceleration in m/s^2.
    g: f64,
    /// The regression parameters of the model (eq. 36).
    theta: Theta,
    /// `m l` in kg m.
    ml: f64,
    /// `m_c + m` in kg.
    total_mass: f64,
}

impl Dynamics {
    /// The factors of `params`.
    pub fn new(params: &ModelParams) -> Self {
        Self {
            g: params.g,
            theta: params.theta(),
            ml: params.m * params.l,
            total_mass: params.total_mass(),
        }
    }

    /// Time derivative of the full state for a force `u` in N and a disturbance `d` in rad/s^2.
    ///
    /// `x2' = (g th2 s + th3 c u - th1 s c x2^2) / (4/3 - th1 c^2) + d`: `A + B u` over the common
    /// denominator of `A` and `B` (ERRATA B.8), one division on the integrator's chain of
    /// dependent operations instead of two and a product (measured: 7 % off the smoke sweep).
    #[inline]
    pub fn derivative(&self, x: &CartPoleState, u: f64, d: f64) -> CartPoleState {
        let (s, c) = crate::math::sin_cos(x.x1);
        let th = &self.theta;
        let den = 4.0 / 3.0 - th[0] * c * c;
        let x2_sq = x.x2 * x.x2;
        let x2_dot = ((self.g * th[1] * s + th[2] * c * u) - (th[0] * s * c) * x2_sq) / den + d;
        CartPoleState {
            x1: x.x2,
            x2: x2_dot,
            xc: x.vc,
            vc: (u + self.ml * (x2_dot * c - x2_sq * s)) / self.total_mass,
        }
    }
}

/// `A` and `B` together ([`a_from_theta`], [`b_from_theta`]) from one `sin_cos` and one
/// denominator, in rad/s^2 and rad/(s^2 N): the same bits as the two on their own, for the law,
/// which needs both every period.
pub fn a_b_from_theta(theta: &Theta, g: f64, x: PoleState) -> (f64, f64) {
    let (s, c) = crate::math::sin_cos(x.x1);
    let den = 4.0 / 3.0 - theta[0] * c * c;
    (
        (g * theta[1] * s - theta[0] * x.x2 * x.x2 * s * c) / den,
        theta[2] * c / den,
    )
}

/// Input gain `B` from regression parameters (ERRATA B.8):
/// `B = th3 cos x1 / (4/3 - th1 cos^2 x1)`, in rad/(s^2 N).
pub fn b_from_theta(theta: &Theta, x: PoleState) -> f64 {
    let c = crate::math::cos(x.x1);
    theta[2] * c / (4.0 / 3.0 - theta[0] * c * c)
}
