//! A fixed-step closed loop of the controller with any [`Plant`], and the metrics the project
//! reports for a run.

use crate::backstepping::Reference;
use crate::controller::{Controller, Inputs, Outputs};
use crate::model::CartPoleState;
use crate::plant::Plant;

/// A reference signal `x1d(t)` with its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReferenceSignal {
    /// A constant angle in rad.
    Constant(f64),
    /// `amplitude sin(omega t)`: amplitude in rad, angular frequency in rad/s.
    Sine {
        /// Amplitude in rad.
        amplitude: f64,
        /// Angular frequency in rad/s.
        omega: f64,
    },
}

impl ReferenceSignal {
    /// The reference and its first two derivatives at time `t` in s.
    pub fn at(&self, t: f64) -> Reference {
        match *self {
            Self::Constant(x1d) => Reference {
                x1d,
                ..Reference::default()
            },
            Self::Sine { amplitude, omega } => {
                let w = omega;
                let (s, c) = crate::math::sin_cos(w * t);
                Reference {
                    x1d: amplitude * s,
                    x1d_dot: amplitude * w * c,
                    x1d_ddot: -amplitude * w * w * s,
                }
            }
        }
    }
}

/// One communication point of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Time in s.
    pub t: f64,
    /// The controller's inputs.
    pub inputs: Inputs,
    /// The controller's outputs.
    pub outputs: Outputs,
    /// The plant's state.
    pub state: CartPoleState,
    /// The disturbance applied over the following step, in rad/s^2.
    pub d: f64,
}

/// Runs `steps` steps of `h` seconds: at each point read the plant, evaluate the controller, hold
/// its `u` on the plant and step both. `observe` sees every point, including the last one.
/// Time is `k h` with an integer step count `k`.
pub fn run_closed_loop(
    controller: &mut Controller,
    plant: &mut dyn Plant,
    h: f64,
    steps: u64,
    reference: impl Fn(f64) -> Reference,
    disturbance: impl Fn(f64) -> f64,
    mut observe: impl FnMut(&Record),
) {
    for k in 0..=steps {
        let t = k as f64 * h;
        let inputs = Inputs {
            x1: plant.x1(),
            x2: plant.x2(),
            x2_dot: plant.x2_dot(),
            reference: reference(t),
        };
        if k == 0 {
            controller.initialize(&inputs);
        }
        let outputs = controller.outputs(&inputs);
        let d = disturbance(t);
        observe(&Record {
            t,
            inputs,
            outputs,
            state: plant.state(),
            d,
        });
        if k == steps {
            break;
        }
        plant.set_force(outputs.u);
        plant.set_disturbance(d);
        plant.step(h);
        controller.step(&inputs, h);
    }
}

/// Summary figures of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// First time in s after which `|x1 - x1d|` stays within 2 % of `|x1(0) - x1d(0)|`
    /// (`f64::INFINITY` if it never settles, NaN if the initial error is zero).
    pub settling_time: f64,
    /// Largest excursion past the reference, opposite to the initial error, in % of the initial
    /// error.
    pub overshoot_percent: f64,
    /// Largest `|u|` in N.
    pub max_abs_u: f64,
    /// Total time in s during which `u` lay outside `[u_min, u_max]`.
    pub time_outside_bound: f64,
    /// Total time in s during which the raw network output `u_prnn` (eq. 32, before the
    /// projection) lay outside `[u_min, u_max]` by more than rounding; counted from the samples
    /// given to [`MetricsAccumulator::add_network_output`].
    pub time_prnn_outside_bound: f64,
    /// RMS of `x1 - x1d` after `rms_from` seconds, in rad.
    pub rms_error: f64,
    /// Integral of `u^2` in N^2 s.
    pub integral_u2: f64,
    /// Largest `|x1|` in rad.
    pub max_abs_x1: f64,
}

/// Accumulates [`Metrics`] from a stream of samples of equal spacing `h` (s).
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    h: f64,
    rms_from: f64,
    u_bounds: (f64, f64),
    initial_error: Option<f64>,
    last_outside_band: Option<f64>,
    sum_sq: f64,
    n_rms: u64,
    metrics: Metrics,
}

impl MetricsAccumulator {
    /// A new accumulator for step `h` (s), RMS window starting at `rms_from` (s), and the force
    /// bounds `(u_min, u_max)` in N.
    pub fn new(h: f64, rms_from: f64, u_bounds: (f64, f64)) -> Self {
        Self {
            h,
            rms_from,
            u_bounds,
            initial_error: None,
            last_outside_band: None,
            sum_sq: 0.0,
            n_rms: 0,
            metrics: Metrics::default(),
        }
    }

    /// Adds one sample: time `t` (s), error `x1 - x1d` (rad), angle `x1` (rad) and force `u` (N)
    /// held over the following step.
    pub fn add(&mut self, t: f64, error: f64, x1: f64, u: f64) {
        let e0 = *self.initial_error.get_or_insert(error);
        let m = &mut self.metrics;
        if e0 != 0.0 {
            if error.abs() > 0.02 * e0.abs() {
                self.last_outside_band = Some(t);
            }
            m.overshoot_percent = m
                .overshoot_percent
                .max(-error * e0.signum() / e0.abs() * 100.0);
        }
        m.max_abs_u = m.max_abs_u.max(u.abs());
        m.max_abs_x1 = m.max_abs_x1.max(x1.abs());
        if u < self.u_bounds.0 || u > self.u_bounds.1 {
            m.time_outside_bound += self.h;
        }
        m.integral_u2 += u * u * self.h;
        if t >= self.rms_from {
            self.sum_sq += error * error;
            self.n_rms += 1;
        }
    }

    /// Adds the raw network output `u_prnn` (N) of a sample, held over the following step. It
    /// counts as outside the bounds when it passes one by more than rounding,
    /// `1e-9 max(|u_min|, |u_max|, 1 N)` (the warm start reproduces a bound only to an ulp).
    pub fn add_network_output(&mut self, u_prnn: f64) {
        let (lo, hi) = self.u_bounds;
        let tol = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
        if u_prnn < lo - tol || u_prnn > hi + tol {
            self.metrics.time_prnn_outside_bound += self.h;
        }
    }

    /// The metrics of the samples added so far.
    pub fn finish(&self, t_end: f64) -> Metrics {
        let mut m = self.metrics;
        m.settling_time = match self.last_outside_band {
            _ if self.initial_error == Some(0.0) => f64::NAN,
            None => 0.0,
            Some(t) if t + self.h > t_end => f64::INFINITY,
            Some(t) => t + self.h,
        };
        m.rms_error = if self.n_rms > 0 {
            crate::math::sqrt(self.sum_sq / self.n_rms as f64)
        } else {
            f64::NAN
        };
        m
    }
}
