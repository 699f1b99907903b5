//! Recursive least-squares estimation of `theta = [m/(mc+m), 1/l, 1/(l (mc+m))]`
//! (paper eq. 35-41, ERRATA 13-17 and B.7).
//!
//! The regression (eq. 35-36 with ERRATA 13-14) is `y = Pi^T theta` with
//!
//! ```text
//! y  = x2'
//! Pi = [3/4 (x2' cos^2 x1 - x2^2 cos x1 sin x1),  3/4 g sin x1,  3/4 cos(x1) u]
//! ```
//!
//! and the update (ERRATA 15-16, with a forgetting factor `mu`, `mu = 1` being the paper's)
//!
//! ```text
//! G(k)     = M(k-1) Pi(k) / (mu + Pi(k)^T M(k-1) Pi(k))
//! theta(k) = theta(k-1) + G(k) (y(k) - Pi(k)^T theta(k-1))
//! M(k)     = (I - G(k) Pi(k)^T) M(k-1) / mu
//! ```
//!
//! The robust mode fixes `theta1 = m/(mc+m)` (its row and column of `M` are zero, so it never
//! moves), projects `theta2`, `theta3` onto a box after every update and keeps the trace of `M`
//! at or below its initial value. ERRATA B.7 shows why the paper's form drifts to the
//! non-physical `theta -> (4/3, 0, 0)` under any disturbance.
//!
//! # The disturbance mode (beyond the paper)
//! The robust mode has nothing in its model that can carry a constant disturbance `d`, so it
//! absorbs `d` into `theta2`, `theta3` and the estimates run away. The disturbance mode adds the
//! disturbance as a fourth estimated parameter. Multiplying `x2' = A + B u + d` (eq. 1-3) by
//! `3/4 (4/3 - theta1 cos^2 x1)` as eq. 33-35 do gives the exact regression
//!
//! ```text
//! y = Pi^T theta + pi_d d,   pi_d = 1 - 3/4 theta1 cos^2 x1
//! ```
//!
//! so with `theta1` fixed (as in the robust mode) the extended regressor `[Pi; pi_d]` is known
//! and `d-hat` is an estimate of `d` itself in rad/s^2; the law uses `A-hat + d-hat`. `d` is
//! modelled as a random walk: before every update the variance of `d-hat` grows by `q h`
//! (`q` = [`RlsParams::disturbance_drift`] in 1/s, `h` the length of the step of the sample),
//!
//! ```text
//! M(k-1) <- M(k-1) + q h e4 e4^T
//! ```
//!
//! which is the prediction step of a Kalman filter with unit measurement variance, so `d-hat`
//! keeps a gain of about `sqrt(q h)` per sample and follows a changing `d` with a time constant of
//! about `sqrt(h / q)`, while `theta2`, `theta3` keep converging. Then the update above runs on the
//! extended vectors, with the projection and the trace bound of the robust mode (initial trace
//! `3 p0`).

use crate::error::ParamError;
use crate::model::Theta;
use nalgebra::{Matrix4, Vector3, Vector4};

/// Which estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RlsMode {
    /// No adaptation: the estimates stay at the model parameters.
    Off = 0,
    /// The paper's estimator (corrected eq. 36-40, ERRATA 15): all three parameters adapted, no
    /// projection.
    Paper = 1,
    /// `theta1` fixed, box projection, bounded covariance.
    Robust = 2,
    /// As [`RlsMode::Robust`], plus a random-walk estimate of the lumped disturbance `d` that the
    /// law adds to `A-hat` (beyond the paper; see the module documentation). The default.
    #[default]
    Disturbance = 3,
    /// The disturbance estimate of [`RlsMode::Disturbance`] alone, with the parameters held at
    /// the model: the same random walk, `q` and `p0`, the same regressor `pi_d`; only `d-hat`
    /// adapts (beyond the paper). It is the disturbance observer every controller can use (see
    /// [`crate::observer::DisturbanceObserver`]).
    DisturbanceOnly = 4,
}

impl RlsMode {
    /// The mode for its integer code (0 off, 1 paper, 2 robust, 3 disturbance, 4 disturbance
    /// only).
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Self::Off),
            1 => Some(Self::Paper),
            2 => Some(Self::Robust),
            3 => Some(Self::Disturbance),
            4 => Some(Self::DisturbanceOnly),
            _ => None,
        }
    }

    /// Whether `theta1` is fixed and `theta2`, `theta3` are projected onto their box (the robust
    /// and the disturbance mode).
    pub fn projects(self) -> bool {
        matches!(self, Self::Robust | Self::Disturbance)
    }

    /// Whether `d-hat` is estimated (the disturbance modes).
    pub fn estimates_disturbance(self) -> bool {
        matches!(self, Self::Disturbance | Self::DisturbanceOnly)
    }

    /// Whether the trace of the covariance is held at or below its initial value (every mode
    /// but the paper's and off).
    pub fn bounds_covariance(self) -> bool {
        matches!(
            self,
            Self::Robust | Self::Disturbance | Self::DisturbanceOnly
        )
    }
}

/// Estimator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsParams {
    /// Which estimator runs.
    pub mode: RlsMode,
    /// Forgetting factor `mu` in (0, 1]; 1 keeps all data (the paper).
    pub forgetting: f64,
    /// Initial covariance `M(0) = p0 I` (adapted parameters only); typical 100.
    pub p0: f64,
    /// Lower projection bound of `theta2 = 1/l` in 1/m (robust mode).
    pub theta2_min: f64,
    /// Upper projection bound of `theta2 = 1/l` in 1/m (robust mode).
    pub theta2_max: f64,
    /// Lower projection bound of `theta3 = 1/(l (mc+m))` in 1/(kg m) (robust mode).
    pub theta3_min: f64,
    /// Upper projection bound of `theta3 = 1/(l (mc+m))` in 1/(kg m) (robust mode).
    pub theta3_max: f64,
    /// Growth rate `q` of the variance of `d-hat` in 1/s (disturbance mode): the random walk
    /// that lets `d-hat` follow a changing disturbance with a time constant of about
    /// `sqrt(h / q)`; 0 models a constant `d`.
    pub disturbance_drift: f64,
}

/// The default [`RlsParams::disturbance_drift`] in 1/s.
pub const DEFAULT_DISTURBANCE_DRIFT: f64 = 1.0;

impl Default for RlsParams {
    fn default() -> Self {
        Self {
            mode: RlsMode::Disturbance,
            forgetting: 1.0,
            p0: 100.0,
            // l between 5 cm and 10 m.
            theta2_min: 0.1,
            theta2_max: 20.0,
            // l (mc + m) between 0.01 and 100 kg m.
            theta3_min: 0.01,
            theta3_max: 100.0,
            disturbance_drift: DEFAULT_DISTURBANCE_DRIFT,
        }
    }
}

impl RlsParams {
    /// Checks the settings against [`crate::limits`] (`forgetting` in [0.5, 1], `p0` and the box
    /// bounds in [1e-12, 1e12], `disturbance_drift` in [0, 1e12] 1/s) and that each box has
    /// `min < max`; `was_set(name)` tells which parameter to blame when the two bounds of a box
    /// cross.
    pub fn validate(&self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ParamError> {
        use crate::limits::*;
        RLS_DISTURBANCE_DRIFT.check(self.disturbance_drift)?;
        RLS_FORGETTING.check(self.forgetting)?;
        RLS_P0.check(self.p0)?;
        for (lo_limit, lo, hi_limit, hi) in [
            (THETA2_MIN, self.theta2_min, THETA2_MAX, self.theta2_max),
            (THETA3_MIN, self.theta3_min, THETA3_MAX, self.theta3_max),
        ] {
            lo_limit.check(lo)?;
            hi_limit.check(hi)?;
            if hi <= lo {
                return Err(crate::error::blame_crossed(
                    (lo_limit.name, lo),
                    (hi_limit.name, hi),
                    was_set,
                ));
            }
        }
        Ok(())
    }
}

/// The regressor `Pi` of eq. 36 (ERRATA 13-14) for acceleration `y` (rad/s^2), state
/// `(x1, x2)` (rad, rad/s), force `u` (N) and gravity `g` (m/s^2).
pub fn regressor(y: f64, x1: f64, x2: f64, u: f64, g: f64) -> Vector3<f64> {
    let (s, c) = crate::math::sin_cos(x1);
    regressor_at(y, s, c, x2, u, g)
}

/// [`regressor`] for an angle given by its sine `s` and cosine `c`.
#[inline]
pub fn regressor_at(y: f64, s: f64, c: f64, x2: f64, u: f64, g: f64) -> Vector3<f64> {
    Vector3::new(
        0.75 * (y * c * c - x2 * x2 * c * s),
        0.75 * g * s,
        0.75 * c * u,
    )
}

/// The regressor of the disturbance, `pi_d = 1 - 3/4 theta1 cos^2 x1` (dimensionless), for the
/// estimate `theta1` of `m/(mc+m)` and the angle `x1` (rad) of the regressor `Pi`.
pub fn disturbance_regressor(theta1: f64, x1: f64) -> f64 {
    disturbance_regressor_at(theta1, crate::math::cos(x1))
}

/// [`disturbance_regressor`] for an angle given by its cosine `c`.
#[inline]
pub fn disturbance_regressor_at(theta1: f64, c: f64) -> f64 {
    1.0 - 0.75 * theta1 * c * c
}

/// The estimator's state: estimates and covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls {
    /// Settings.
    pub params: RlsParams,
    /// Current estimates `theta-hat`.
    pub theta: Theta,
    /// Current disturbance estimate `d-hat` in rad/s^2 (0 outside the disturbance mode).
    pub d_hat: f64,
    /// Current covariance `M` (4x4, symmetric) of `[theta-hat; d-hat]`; the rows and columns of
    /// the parameters that are not adapted are zero.
    pub cov: Matrix4<f64>,
}

impl Rls {
    /// A new estimator starting at `theta0` and `d-hat = 0` with covariance `p0` on the adapted
    /// parameters.
    pub fn new(params: RlsParams, theta0: Theta) -> Self {
        let adapted: [f64; 4] = match params.mode {
            RlsMode::Off => [0.0; 4],
            RlsMode::Paper => [1.0, 1.0, 1.0, 0.0],
            RlsMode::Robust => [0.0, 1.0, 1.0, 0.0],
            RlsMode::Disturbance => [0.0, 1.0, 1.0, 1.0],
            RlsMode::DisturbanceOnly => [0.0, 0.0, 0.0, 1.0],
        };
        Self {
            params,
            theta: theta0,
            d_hat: 0.0,
            cov: Matrix4::from_diagonal(&(Vector4::from(adapted) * params.p0)),
        }
    }

    /// The largest trace the covariance may reach in the bounded modes: its initial trace.
    fn max_trace(&self) -> f64 {
        match self.params.mode {
            RlsMode::Disturbance => 3.0 * self.params.p0,
            RlsMode::DisturbanceOnly => self.params.p0,
            _ => 2.0 * self.params.p0,
        }
    }

    /// One update with measured output `y` (rad/s^2), regressor `pi`, the angle `x1` (rad) at
    /// which `pi` was evaluated and the length `h` (s) of the step the sample covers. Returns the
    /// prediction error before the update. Non-finite data leave the estimator unchanged.
    pub fn update(&mut self, y: f64, pi: &Vector3<f64>, x1: f64, h: f64) -> f64 {
        self.update_at(y, pi, crate::math::cos(x1), h)
    }

    /// [`Rls::update`] for an angle given by its cosine `cos_x1` (the regressor's, computed
    /// once for both).
    ///
    /// The update (eq. 37-39 with ERRATA 15, bounded in the robust modes) runs on the adapted
    /// rows and columns only: the others are zero, so every term they contribute to the 4x4
    /// products is an exact zero, and leaving them out gives the same bits in the same order of
    /// operations (the test `the_adapted_block_update_equals_the_full_one_to_the_bit` runs both).
    pub fn update_at(&mut self, y: f64, pi: &Vector3<f64>, cos_x1: f64, h: f64) -> f64 {
        let pi_d = disturbance_regressor_at(self.theta[0], cos_x1);
        let error = y - pi.dot(&self.theta) - pi_d * self.d_hat;
        if !error.is_finite() {
            return error;
        }
        // The indices of [theta-hat; d-hat] each mode adapts: the rows and columns of the
        // covariance that are not structurally zero.
        match self.params.mode {
            RlsMode::Off => {}
            RlsMode::Paper => self.update_block([0, 1, 2], pi, pi_d, error, h),
            RlsMode::Robust => self.update_block([1, 2], pi, pi_d, error, h),
            RlsMode::Disturbance => self.update_block([1, 2, 3], pi, pi_d, error, h),
            RlsMode::DisturbanceOnly => self.update_block([3], pi, pi_d, error, h),
        }
        error
    }

    /// The update of [`Rls::update_at`] on the adapted indices `idx`, for prediction `error`.
    #[inline(always)]
    fn update_block<const N: usize>(
        &mut self,
        idx: [usize; N],
        pi: &Vector3<f64>,
        pi_d: f64,
        error: f64,
        h: f64,
    ) {
        let mode = self.params.mode;
        let mut prior = self.cov;
        if mode.estimates_disturbance() {
            prior[(3, 3)] += self.params.disturbance_drift * h;
        }
        let phi = [pi[0], pi[1], pi[2], pi_d];
        let mu = self.params.forgetting;
        let mut m_pi = [0.0; 4];
        for i in idx {
            let mut acc = 0.0;
            for j in idx {
                acc += prior[(i, j)] * phi[j];
            }
            m_pi[i] = acc;
        }
        // phi . m_pi associated as nalgebra's 4-vector dot, (0 + 2) + (1 + 3); the zeros of the
        // rows that are not adapted keep the bits of the full product.
        let p: [f64; 4] = core::array::from_fn(|k| phi[k] * m_pi[k]);
        let denom = mu + ((p[0] + p[2]) + (p[1] + p[3]));
        if !(denom.is_finite() && denom > 0.0) {
            return;
        }
        let mut z = [self.theta[0], self.theta[1], self.theta[2], self.d_hat];
        let mut gain = [0.0; 4];
        for i in idx {
            gain[i] = m_pi[i] / denom;
            z[i] += gain[i] * error;
        }
        let mut theta = Theta::new(z[0], z[1], z[2]);
        let d_hat = z[3];
        let mut cov = Matrix4::zeros();
        for i in idx {
            for j in idx {
                cov[(i, j)] = (prior[(i, j)] - gain[i] * m_pi[j]) / mu;
            }
        }
        let mut symmetric = Matrix4::zeros();
        for i in idx {
            for j in idx {
                symmetric[(i, j)] = 0.5 * (cov[(i, j)] + cov[(j, i)]);
            }
        }
        let mut cov = symmetric;
        if mode.projects() {
            let p = &self.params;
            theta[1] = theta[1].clamp(p.theta2_min, p.theta2_max);
            theta[2] = theta[2].clamp(p.theta3_min, p.theta3_max);
        }
        if mode.bounds_covariance() {
            let mut trace = 0.0;
            for i in idx {
                trace += cov[(i, i)];
            }
            if trace > self.max_trace() {
                let scale = self.max_trace() / trace;
                for i in idx {
                    for j in idx {
                        cov[(i, j)] *= scale;
                    }
                }
            }
        }
        let finite = idx
            .iter()
            .all(|&i| idx.iter().all(|&j| cov[(i, j)].is_finite()));
        if theta.iter().all(|v| v.is_finite()) && d_hat.is_finite() && finite {
            self.theta = theta;
            self.d_hat = d_hat;
            self.cov = cov;
        }
    }
}

#[cfg(test)]
mod full_update {
    use super::*;

    impl Rls {
        /// The update as full 4x4 products (the form of eq. 37-39), for the bit-for-bit test.
        fn update_full(&mut self, y: f64, pi: &Vector3<f64>, cos_x1: f64, h: f64) -> f64 {
            let mode = self.params.mode;
            let pi_d = disturbance_regressor_at(self.theta[0], cos_x1);
            let error = y - pi.dot(&self.theta) - pi_d * self.d_hat;
            if mode == RlsMode::Off || !error.is_finite() {
                return error;
            }
            let mut prior = self.cov;
            if mode.estimates_disturbance() {
                prior[(3, 3)] += self.params.disturbance_drift * h;
            }
            let phi = Vector4::new(pi[0], pi[1], pi[2], pi_d);
            let mu = self.params.forgetting;
            let m_pi = prior * phi;
            let denom = mu + phi.dot(&m_pi);
            if !(denom.is_finite() && denom > 0.0) {
                return error;
            }
            let gain = m_pi / denom;
            let z = Vector4::new(self.theta[0], self.theta[1], self.theta[2], self.d_hat);
            let z = z + gain * error;
            let mut theta = Theta::new(z[0], z[1], z[2]);
            let d_hat = z[3];
            let mut cov = (prior - gain * m_pi.transpose()) / mu;
            cov = 0.5 * (cov + cov.transpose());
            if mode.projects() {
                let p = &self.params;
                theta[1] = theta[1].clamp(p.theta2_min, p.theta2_max);
                theta[2] = theta[2].clamp(p.theta3_min, p.theta3_max);
            }
            if mode.bounds_covariance() {
                let trace = cov.trace();
                if trace > self.max_trace() {
                    cov *= self.max_trace() / trace;
                }
            }
            if theta.iter().all(|v| v.is_finite())
                && d_hat.is_finite()
                && cov.iter().all(|v| v.is_finite())
            {
                self.theta = theta;
                self.d_hat = d_hat;
                self.cov = cov;
            }
            error
        }
    }

    #[test]
    fn the_adapted_block_update_equals_the_full_one_to_the_bit() {
        for mode in [
            RlsMode::Paper,
            RlsMode::Robust,
            RlsMode::Disturbance,
            RlsMode::DisturbanceOnly,
        ] {
            let params = RlsParams {
                mode,
                ..RlsParams::default()
            };
            let theta0 = Theta::new(0.1 / 1.1, 2.0, 1.0 / (0.5 * 1.1));
            let (mut fast, mut full) = (Rls::new(params, theta0), Rls::new(params, theta0));
            for k in 0..20_000 {
                let t = f64::from(k) * 1e-3;
                let x1 = 0.4 * (3.0 * t).sin();
                let (s, c) = x1.sin_cos();
                let y = 2.0 * (5.0 * t).cos() + 0.3 * (17.0 * t).sin();
                let u = 8.0 * (2.0 * t).sin();
                let pi = regressor_at(y, s, c, 0.7 * (3.0 * t).cos(), u, 9.81);
                let a = fast.update_at(y, &pi, c, 1e-3);
                let b = full.update_full(y, &pi, c, 1e-3);
                assert_eq!(a.to_bits(), b.to_bits(), "{mode:?} error at {k}");
                for i in 0..3 {
                    assert_eq!(
                        fast.theta[i].to_bits(),
                        full.theta[i].to_bits(),
                        "{mode:?} {k}"
                    );
                }
                assert_eq!(fast.d_hat, full.d_hat, "{mode:?} {k}");
                for (x, y) in fast.cov.iter().zip(full.cov.iter()) {
                    // Equal values; a structural zero may differ in its sign.
                    assert!(
                        x.to_bits() == y.to_bits() || (*x == 0.0 && *y == 0.0),
                        "{mode:?} {k}: {x:e} vs {y:e}\n{}\n{}",
                        fast.cov,
                        full.cov
                    );
                }
            }
        }
    }
}
