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
//!
//! # The informed mode (beyond the paper)
//! The disturbance mode moves `theta2`, `theta3` wherever its covariance lets an innovation go.
//! Its covariance starts at `p0 = 100` for every estimate, so an innovation that a change of `d`
//! explains as well as a change of the parameters (a step in `d`, a constant `d` without
//! excitation, sensor noise) is blamed mostly on the parameters, which then stay wrong: the
//! data never held information about them. The informed mode separates what the data inform
//! from what they cannot, with two filters.
//!
//! *The identification filter* is a Kalman filter for `w = [theta2, theta3, d_i]` (`theta1`
//! fixed as in the robust mode) with the regression above, `y = Pi^T theta + pi_d d_i + v`:
//!
//! - a prior: `theta ~ N(theta0, diag((rho theta0_2)^2, (rho theta0_3)^2))`, the model with a
//!   relative spread `rho` ([`RlsParams::prior_spread`]), and `d_i ~ N(0, p0)`. The parameters are
//!   constants, so their covariance never grows: an estimate moves only as far as the data
//!   inform it, and in a direction the regressor never excites it stays at the prior (the
//!   regularised, Bayesian form of RLS; Ljung, *System Identification*, 2nd ed., 1999, ch.
//!   11; it is what stabilised forgetting converges to without forgetting, Kulhavy and Zarrop,
//!   *Int. J. Control* 58, 1993);
//! - the measurement noise `v ~ N(0, sigma^2)`, which weighs every sample against the prior:
//!   `sigma^2` is the larger of [`RlsParams::noise`] squared (rad/s^2, the sensor's as the user
//!   knows it) and an estimate from the samples themselves, the mean square of the second
//!   difference of `y` over 6 ([`Identification::noise_variance`]), so that an unknown noise
//!   level does not make the filter trust every sample;
//! - `d_i` a random walk, its variance growing by `q_i h` per sample (`q_i` =
//!   [`RlsParams::identification_drift`], (rad/s^2)^2/s), so the parameters are identified from
//!   the regressor's variation over about `sqrt(h sigma^2 / q_i)` (10 ms at the defaults and
//!   1 ms, 0.16 s with 0.5 rad/s^2 of noise);
//! - a jump test on the innovation (Willsky and Jones, *IEEE TAC* 21, 1976; the covariance
//!   resetting of Goodwin and Sin, *Adaptive Filtering, Prediction and Control*, 1984, ch. 3):
//!   when `e^2 > kappa^2 S`, `S = sigma^2 + phi^T M phi` the innovation's predicted
//!   variance and `kappa` = [`RlsParams::jump_threshold`], the filter is surprised, and a
//!   surprise while the parameters are known is a change of `d`: the variance of `d_i` is raised
//!   by the excess `(e^2 - kappa^2 S) / pi_d^2` (at most to `p0`), which gives a large step to
//!   `d_i`, not to the parameters; the raise grows from zero at the threshold, so an innovation
//!   near it does not flip the filter between two courses.
//!
//! ```text
//! M     <- M + q_i h e3 e3^T          (+ the jump's raise of M_33)
//! S      = sigma^2 + phi^T M phi,     phi = [pi_2, pi_3, pi_d]
//! w      = w + M phi e / S
//! M      = M - M phi phi^T M / S
//! ```
//!
//! followed by the box projection of the robust mode. *The law's disturbance estimate* `d-hat`
//! is the disturbance-only update ([`RlsMode::DisturbanceOnly`]: random walk `q`, `p0`, trace
//! bound `p0`) run after it, at the identified `theta`, so the law keeps the fast disturbance
//! estimate of the disturbance mode while the parameters come from the informed filter.
//!
//! Across the identification update `d-hat` keeps its offset from `d_i`: the offset
//! `d-hat - d_i` is taken before the update and added to the updated `d_i` after it, and only
//! then does the disturbance-only update run, at the new parameters:
//!
//! ```text
//! o      = d-hat - d_i                 (before the identification update)
//! d-hat  = d_i (updated) + o           (after it)
//! d-hat  = d-hat + K_d (y - Pi^T theta - pi_d d-hat)
//! ```
//!
//! Without the offset the law's `d-hat` and the filter's `d_i` drift apart, and the gap enters
//! the next identification innovation through the force: the law sets `u` so that its own
//! prediction `Pi^T theta + pi_d d-hat` meets the target, while the filter predicts with `d_i`.
//! In every other mode a change of the force changes the next innovation by exactly what the
//! estimate predicts, and the estimator's first-order response to it vanishes; with the gap it
//! does not, and early in a run, where the covariance of `[theta2, theta3, d_i]` is nearly
//! singular, the gap grows from sample to sample. Replayed open loop (recorded inputs, so that
//! the FMU's own force never reaches the plant) a difference of one ulp in one input then grew
//! to 1.7 N of force within 1 s. Moving `d-hat` with `d_i` restores the cancellation: the same
//! replay moves the force by about 3e-14 N (`tools/identification/examples/replay_probe.rs`
//! prints both; `tools/identification/tests/replay_stability.rs` bounds it).

use crate::error::ParamError;
use crate::model::Theta;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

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
    /// law adds to `A-hat` (beyond the paper; see the module documentation).
    Disturbance = 3,
    /// The disturbance estimate of [`RlsMode::Disturbance`] alone, with the parameters held at
    /// the model: the same random walk, `q` and `p0`, the same regressor `pi_d`; only `d-hat`
    /// adapts (beyond the paper). It is the disturbance observer every controller can use (see
    /// [`crate::observer::DisturbanceObserver`]).
    DisturbanceOnly = 4,
    /// The parameters from a Kalman filter with a prior at the model, a drifting disturbance and a
    /// jump test, so that they move only as far as the data inform them; the law's `d-hat` from
    /// the disturbance-only update at those parameters (beyond the paper; see the module
    /// documentation). The default.
    #[default]
    Informed = 5,
}

impl RlsMode {
    /// The mode for its integer code (0 off, 1 paper, 2 robust, 3 disturbance, 4 disturbance
    /// only, 5 informed).
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Self::Off),
            1 => Some(Self::Paper),
            2 => Some(Self::Robust),
            3 => Some(Self::Disturbance),
            4 => Some(Self::DisturbanceOnly),
            5 => Some(Self::Informed),
            _ => None,
        }
    }

    /// Whether `theta1` is fixed and `theta2`, `theta3` are projected onto their box (the robust,
    /// the disturbance and the informed mode).
    pub fn projects(self) -> bool {
        matches!(self, Self::Robust | Self::Disturbance | Self::Informed)
    }

    /// Whether `d-hat` is estimated (the disturbance modes and the informed mode).
    pub fn estimates_disturbance(self) -> bool {
        matches!(
            self,
            Self::Disturbance | Self::DisturbanceOnly | Self::Informed
        )
    }

    /// Whether the trace of the covariance is held at or below its initial value (every mode
    /// but the paper's and off; in the informed mode the covariance of the law's `d-hat`).
    pub fn bounds_covariance(self) -> bool {
        matches!(
            self,
            Self::Robust | Self::Disturbance | Self::DisturbanceOnly | Self::Informed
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
    /// Standard deviation `sigma` of the acceleration sample's noise in rad/s^2 (informed mode),
    /// at least: the filter takes the larger of it and its own estimate from the samples. It
    /// weighs every sample against the prior and scales the jump test. Set it to the sensor's;
    /// too high a value hides steps of `d` from the jump test, and the estimate alone starts
    /// from nothing (see the figures of docs/estimator.md).
    pub noise: f64,
    /// Relative standard deviation `rho` of the prior of `theta2`, `theta3` around the model
    /// (informed mode, dimensionless): 0.5 says the model may be about half off.
    pub prior_spread: f64,
    /// Growth rate `q_i` of the variance of the identification filter's disturbance in
    /// (rad/s^2)^2/s (informed mode): the slower `d_i` may drift, the more of the regressor's
    /// slow variation identifies the parameters.
    pub identification_drift: f64,
    /// Jump threshold `kappa` of the informed mode (dimensionless): an innovation beyond
    /// `kappa` predicted standard deviations is taken for a change of `d`.
    pub jump_threshold: f64,
}

/// The default [`RlsParams::disturbance_drift`] in 1/s.
pub const DEFAULT_DISTURBANCE_DRIFT: f64 = 1.0;

impl Default for RlsParams {
    fn default() -> Self {
        Self {
            mode: RlsMode::Informed,
            forgetting: 1.0,
            p0: 100.0,
            // l between 5 cm and 10 m.
            theta2_min: 0.1,
            theta2_max: 20.0,
            // l (mc + m) between 0.01 and 100 kg m.
            theta3_min: 0.01,
            theta3_max: 100.0,
            disturbance_drift: DEFAULT_DISTURBANCE_DRIFT,
            noise: 0.03,
            prior_spread: 0.5,
            identification_drift: 0.01,
            jump_threshold: 4.0,
        }
    }
}

impl RlsParams {
    /// Checks the settings against [`crate::limits`] (`forgetting` in [0.5, 1], `p0` and the box
    /// bounds in [1e-12, 1e12], `disturbance_drift` in [0, 1e12] 1/s, the informed mode's
    /// `noise`, `prior_spread`, `identification_drift` and `jump_threshold` in their ranges) and
    /// that each box has `min < max`; `was_set(name)` tells which parameter to blame when the two
    /// bounds of a box cross.
    pub fn validate(&self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ParamError> {
        use crate::limits::*;
        RLS_DISTURBANCE_DRIFT.check(self.disturbance_drift)?;
        RLS_NOISE.check(self.noise)?;
        RLS_PRIOR_SPREAD.check(self.prior_spread)?;
        RLS_IDENTIFICATION_DRIFT.check(self.identification_drift)?;
        RLS_JUMP_THRESHOLD.check(self.jump_threshold)?;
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

/// The state of the informed mode's identification filter beyond `theta`: its own disturbance
/// estimate and the covariance of `[theta2, theta3, d_i]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identification {
    /// The filter's disturbance estimate `d_i` in rad/s^2 (not the law's `d-hat`).
    pub d: f64,
    /// Covariance (3x3, symmetric) of `[theta2, theta3, d_i]`; zero outside the informed mode.
    pub cov: Matrix3<f64>,
    /// The last two acceleration samples `y(k-1)`, `y(k-2)` in rad/s^2.
    pub last_y: [f64; 2],
    /// Samples seen (counts up to the noise estimate's window and stays there).
    pub samples: u32,
    /// Mean square of the second difference of `y` in (rad/s^2)^2.
    pub second_difference_ms: f64,
}

/// The window in s of the informed mode's estimate of the acceleration sample's noise.
pub const NOISE_WINDOW: f64 = 0.5;

impl Identification {
    /// Takes the acceleration sample `y` (rad/s^2) of a step of `h` s and returns the noise
    /// variance the filter uses, in (rad/s^2)^2: the larger of `floor^2` (`floor` =
    /// [`RlsParams::noise`]) and the difference-based estimate `mean((y(k) - 2 y(k-1) +
    /// y(k-2))^2) / 6`, which is the variance of white noise on `y` and nearly blind to the
    /// smooth signal (J. von Neumann, *Ann. Math. Stat.* 12, 1941; T. Gasser, L. Sroka and
    /// C. Jennen-Steinmetz, *Biometrika* 73, 1986). The mean is a running mean over the first
    /// samples and an exponential one over [`NOISE_WINDOW`] after that.
    pub fn noise_variance(&mut self, y: f64, h: f64, floor: f64) -> f64 {
        let mut r = floor * floor;
        if self.samples >= 2 {
            let dd = y - 2.0 * self.last_y[0] + self.last_y[1];
            let a = (h / NOISE_WINDOW).max(1.0 / f64::from(self.samples - 1));
            self.second_difference_ms += a * (dd * dd - self.second_difference_ms);
            r = r.max(self.second_difference_ms / 6.0);
        }
        self.last_y = [y, self.last_y[0]];
        self.samples = self.samples.saturating_add(1);
        r
    }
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
    /// the parameters that are not adapted are zero. In the informed mode only `d-hat` is
    /// adapted here; the parameters' covariance is [`Identification::cov`].
    pub cov: Matrix4<f64>,
    /// The identification filter of the informed mode.
    pub ident: Identification,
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
            RlsMode::DisturbanceOnly | RlsMode::Informed => [0.0, 0.0, 0.0, 1.0],
        };
        let ident_cov = if params.mode == RlsMode::Informed {
            let spread = |v: f64| (params.prior_spread * v) * (params.prior_spread * v);
            Matrix3::from_diagonal(&Vector3::new(
                spread(theta0[1]),
                spread(theta0[2]),
                params.p0,
            ))
        } else {
            Matrix3::zeros()
        };
        Self {
            params,
            theta: theta0,
            d_hat: 0.0,
            cov: Matrix4::from_diagonal(&(Vector4::from(adapted) * params.p0)),
            ident: Identification {
                d: 0.0,
                cov: ident_cov,
                last_y: [0.0; 2],
                samples: 0,
                second_difference_ms: 0.0,
            },
        }
    }

    /// The largest trace the covariance may reach in the bounded modes: its initial trace.
    fn max_trace(&self) -> f64 {
        match self.params.mode {
            RlsMode::Disturbance => 3.0 * self.params.p0,
            RlsMode::DisturbanceOnly | RlsMode::Informed => self.params.p0,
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
            RlsMode::Informed => {
                // The law's d-hat keeps its offset from the identification filter's d_i across
                // the identification update, so that both move together with the parameters.
                let offset = self.d_hat - self.ident.d;
                self.identify(y, pi, pi_d, h);
                self.d_hat = self.ident.d + offset;
                // The law's d-hat at the parameters just identified.
                let at_theta = y - pi.dot(&self.theta) - pi_d * self.d_hat;
                if at_theta.is_finite() {
                    self.update_block([3], pi, pi_d, at_theta, h);
                }
            }
        }
        error
    }

    /// The identification filter of the informed mode (see the module documentation): one
    /// Kalman update of `[theta2, theta3, d_i]` with the jump test, then the box projection.
    /// Non-finite results leave it unchanged.
    fn identify(&mut self, y: f64, pi: &Vector3<f64>, pi_d: f64, h: f64) {
        let p = &self.params;
        let error = y - pi.dot(&self.theta) - pi_d * self.ident.d;
        let phi = Vector3::new(pi[1], pi[2], pi_d);
        let r = self.ident.noise_variance(y, h, p.noise);
        let mut prior = self.ident.cov;
        prior[(2, 2)] += p.identification_drift * h;
        let mut m_phi = prior * phi;
        let mut s = r + phi.dot(&m_phi);
        let surprise = error * error;
        let expected = p.jump_threshold * p.jump_threshold * s;
        if surprise > expected && pi_d != 0.0 {
            let raised = (prior[(2, 2)] + (surprise - expected) / (pi_d * pi_d)).min(p.p0);
            if raised > prior[(2, 2)] {
                prior[(2, 2)] = raised;
                m_phi = prior * phi;
                s = r + phi.dot(&m_phi);
            }
        }
        if !(s.is_finite() && s > 0.0) {
            return;
        }
        let gain = m_phi / s;
        let mut theta = self.theta;
        theta[1] = (theta[1] + gain[0] * error).clamp(p.theta2_min, p.theta2_max);
        theta[2] = (theta[2] + gain[1] * error).clamp(p.theta3_min, p.theta3_max);
        let d = self.ident.d + gain[2] * error;
        let cov = prior - gain * m_phi.transpose();
        let cov = 0.5 * (cov + cov.transpose());
        if theta.iter().all(|v| v.is_finite()) && d.is_finite() && cov.iter().all(|v| v.is_finite())
        {
            self.theta = theta;
            self.ident.d = d;
            self.ident.cov = cov;
        }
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
        // The adapted block of the covariance, `block[a][b] = M[(idx[a], idx[b])]`: the rest of
        // `M` is zero and stays so, and only the block enters the update.
        let mut prior = [[0.0; N]; N];
        for (a, &i) in idx.iter().enumerate() {
            for (b, &j) in idx.iter().enumerate() {
                prior[a][b] = self.cov[(i, j)];
            }
            if i == 3 && mode.estimates_disturbance() {
                prior[a][a] += self.params.disturbance_drift * h;
            }
        }
        let phi = [pi[0], pi[1], pi[2], pi_d];
        let mu = self.params.forgetting;
        let mut m_pi = [0.0; 4];
        let mut m_pi_block = [0.0; N];
        for (a, &i) in idx.iter().enumerate() {
            let mut acc = 0.0;
            for (b, &j) in idx.iter().enumerate() {
                acc += prior[a][b] * phi[j];
            }
            m_pi[i] = acc;
            m_pi_block[a] = acc;
        }
        // phi . m_pi associated as nalgebra's 4-vector dot, (0 + 2) + (1 + 3); the zeros of the
        // rows that are not adapted keep the bits of the full product.
        let p: [f64; 4] = core::array::from_fn(|k| phi[k] * m_pi[k]);
        let denom = mu + ((p[0] + p[2]) + (p[1] + p[3]));
        if !(denom.is_finite() && denom > 0.0) {
            return;
        }
        let mut z = [self.theta[0], self.theta[1], self.theta[2], self.d_hat];
        let mut gain = [0.0; N];
        for (a, &i) in idx.iter().enumerate() {
            gain[a] = m_pi_block[a] / denom;
            z[i] += gain[a] * error;
        }
        let mut theta = Theta::new(z[0], z[1], z[2]);
        let d_hat = z[3];
        let mut updated = [[0.0; N]; N];
        for a in 0..N {
            for b in 0..N {
                updated[a][b] = prior[a][b] - gain[a] * m_pi_block[b];
            }
        }
        // Without forgetting (mu = 1, the default) the division is the identity, to the bit: it
        // is skipped, since divisions are the slowest operations on the chain from one update to
        // the next (measured: 4 % of a period through the FMI).
        if mu != 1.0 {
            for v in updated.iter_mut().flatten() {
                *v /= mu;
            }
        }
        let mut cov = [[0.0; N]; N];
        for a in 0..N {
            for b in 0..N {
                cov[a][b] = 0.5 * (updated[a][b] + updated[b][a]);
            }
        }
        if mode.projects() {
            let p = &self.params;
            theta[1] = theta[1].clamp(p.theta2_min, p.theta2_max);
            theta[2] = theta[2].clamp(p.theta3_min, p.theta3_max);
        }
        if mode.bounds_covariance() {
            let mut trace = 0.0;
            for (a, row) in cov.iter().enumerate() {
                trace += row[a];
            }
            if trace > self.max_trace() {
                let scale = self.max_trace() / trace;
                for v in cov.iter_mut().flatten() {
                    *v *= scale;
                }
            }
        }
        let finite = cov.iter().flatten().all(|v| v.is_finite());
        if theta.iter().all(|v| v.is_finite()) && d_hat.is_finite() && finite {
            self.theta = theta;
            self.d_hat = d_hat;
            // The whole matrix as before: zero outside the block.
            self.cov = Matrix4::zeros();
            for (a, &i) in idx.iter().enumerate() {
                for (b, &j) in idx.iter().enumerate() {
                    self.cov[(i, j)] = cov[a][b];
                }
            }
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

    /// `n` samples of 1 ms at the constant state `x1 = 0.05` rad, `x2 = 0`, `u = 1` N of a
    /// plant with parameters `theta` and a constant disturbance `d` (rad/s^2): the regressor
    /// never changes, so the data inform one direction only.
    fn constant_samples(rls: &mut Rls, theta: &Theta, d: f64, n: usize) {
        let (s, c) = (0.05f64.sin(), 0.05f64.cos());
        let pi_d = disturbance_regressor_at(theta[0], c);
        for _ in 0..n {
            let pi = regressor_at(0.0, s, c, 0.0, 1.0, 9.8);
            // y (1 - 3/4 theta1 c^2) = pi2 theta2 + pi3 theta3 + pi_d d, pi_d = that factor.
            let y = (pi[1] * theta[1] + pi[2] * theta[2]) / pi_d + d;
            let pi = regressor_at(y, s, c, 0.0, 1.0, 9.8);
            rls.update_at(y, &pi, c, 1e-3);
        }
    }

    #[test]
    fn without_excitation_the_informed_mode_keeps_the_prior_and_gives_the_rest_to_d() {
        let theta0 = Theta::new(0.1 / 1.1, 2.0, 1.0 / (0.5 * 1.1));
        let relative = |rls: &Rls| [1, 2].map(|i| ((rls.theta[i] - theta0[i]) / theta0[i]).abs());
        let mut informed = Rls::new(
            RlsParams {
                mode: RlsMode::Informed,
                ..RlsParams::default()
            },
            theta0,
        );
        let mut mode3 = Rls::new(
            RlsParams {
                mode: RlsMode::Disturbance,
                ..RlsParams::default()
            },
            theta0,
        );
        // 10 s of a plant that the model matches but for a constant d = 0.7 rad/s^2.
        for rls in [&mut informed, &mut mode3] {
            constant_samples(rls, &theta0, 0.7, 10_000);
        }
        let moved = relative(&informed);
        assert!(
            moved[0] < 0.01 && moved[1] < 0.01,
            "informed moved {moved:?}"
        );
        assert!(
            (informed.d_hat - 0.7).abs() < 0.01,
            "d-hat {}",
            informed.d_hat
        );
        assert!(
            (informed.ident.d - 0.7).abs() < 0.01,
            "d_i {}",
            informed.ident.d
        );
        // The disturbance mode explains most of d by the parameters.
        let moved3 = relative(&mode3);
        let (worst, worst3) = (moved[0].max(moved[1]), moved3[0].max(moved3[1]));
        assert!(
            worst3 > 0.1 && worst3 > 20.0 * worst,
            "mode 3 moved {moved3:?}, informed {moved:?}"
        );
    }

    #[test]
    fn the_jump_test_gives_a_step_of_d_to_d_i_once_the_parameters_are_known() {
        let theta0 = Theta::new(0.1 / 1.1, 2.0, 1.0 / (0.5 * 1.1));
        let run = |jump_threshold: f64| {
            let params = RlsParams {
                mode: RlsMode::Informed,
                jump_threshold,
                ..RlsParams::default()
            };
            let mut rls = Rls::new(params, theta0);
            // Excitation first: the parameters become known.
            for k in 0..5_000 {
                let t = f64::from(k) * 1e-3;
                let x1 = 0.2 * (2.0 * t).sin() + 0.05 * (13.0 * t).sin();
                let (s, c) = x1.sin_cos();
                let u = 3.0 * (5.0 * t).cos();
                let pi_d = disturbance_regressor_at(theta0[0], c);
                let pi0 = regressor_at(0.0, s, c, 0.0, u, 9.8);
                let y = (pi0[1] * theta0[1] + pi0[2] * theta0[2]) / pi_d;
                rls.update_at(y, &regressor_at(y, s, c, 0.0, u, 9.8), c, 1e-3);
            }
            // Then a step of d = 2 rad/s^2 at a constant state.
            constant_samples(&mut rls, &theta0, 2.0, 2_000);
            [1, 2]
                .map(|i| ((rls.theta[i] - theta0[i]) / theta0[i]).abs())
                .into_iter()
                .fold(0.0, f64::max)
        };
        let with = run(RlsParams::default().jump_threshold);
        let without = run(1e6);
        assert!(
            with < 0.01,
            "with the jump test the parameters moved {with}"
        );
        assert!(without > 5.0 * with, "without it {without}, with it {with}");
    }

    #[test]
    fn the_adapted_block_update_equals_the_full_one_to_the_bit() {
        let modes = [
            RlsMode::Paper,
            RlsMode::Robust,
            RlsMode::Disturbance,
            RlsMode::DisturbanceOnly,
        ];
        // Without forgetting (the update skips its division by 1) and with it.
        for (mode, forgetting) in modes.into_iter().flat_map(|m| [(m, 1.0), (m, 0.999)]) {
            let params = RlsParams {
                mode,
                forgetting,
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
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{mode:?} {forgetting} error at {k}"
                );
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
