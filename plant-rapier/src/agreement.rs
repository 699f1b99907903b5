//! How closely the rapier plant follows the analytic model: the same held force sequence applied
//! to both, the rapier plant against a fine RK4 of the equations.

use crate::{RapierCartPole, RapierSettings};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams};
use std::time::Instant;

/// The largest differences over a run between the rapier plant and the analytic reference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agreement {
    /// Largest `|x1 rapier - x1 analytic|` in rad.
    pub max_angle_error: f64,
    /// Largest `|xc rapier - xc analytic|` in m.
    pub max_cart_error: f64,
    /// Mean wall-clock time of one rapier plant step, in s.
    pub time_per_step: f64,
}

/// The force applied in an open-loop comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OpenLoopForce {
    /// `u = 0`.
    FreeFall,
    /// `u = amplitude sin(omega t)`, amplitude in N, omega in rad/s, held over each step.
    Sine {
        /// Amplitude in N.
        amplitude: f64,
        /// Angular frequency in rad/s.
        omega: f64,
    },
}

/// Substeps of the RK4 reference per plant step (1e-3 s / 50 = 20 microseconds).
const REFERENCE_SUBSTEPS: u32 = 50;

/// Open loop from `x1(0) = x1_0` for `t_end` seconds with plant step `h` (both plants, same
/// held force): the rapier plant with `settings` against the fine analytic reference.
pub fn open_loop(
    params: ModelParams,
    settings: RapierSettings,
    x1_0: f64,
    force: OpenLoopForce,
    h: f64,
    t_end: f64,
) -> Agreement {
    let x0 = CartPoleState {
        x1: x1_0,
        ..CartPoleState::default()
    };
    let mut rapier = RapierCartPole::new(params, x0, settings);
    let mut analytic = AnalyticPlant::new(params, x0, REFERENCE_SUBSTEPS);
    let steps = (t_end / h).round() as u64;
    let mut out = Agreement::default();
    let mut rapier_time = 0.0;
    for k in 0..steps {
        let t = k as f64 * h;
        let u = match force {
            OpenLoopForce::FreeFall => 0.0,
            OpenLoopForce::Sine { amplitude, omega } => amplitude * (omega * t).sin(),
        };
        rapier.set_force(u);
        analytic.set_force(u);
        let start = Instant::now();
        rapier.step(h);
        rapier_time += start.elapsed().as_secs_f64();
        analytic.step(h);
        out.max_angle_error = out.max_angle_error.max((rapier.x1() - analytic.x1()).abs());
        out.max_cart_error = out
            .max_cart_error
            .max((rapier.cart_position() - analytic.cart_position()).abs());
    }
    out.time_per_step = rapier_time / steps as f64;
    out
}

/// Closed loop under the controller core (RLS off) from `x1(0) = x1_0` for `t_end` seconds
/// with step `h`: each plant under its own controller; differences of the two trajectories.
pub fn closed_loop(
    params: ModelParams,
    settings: RapierSettings,
    x1_0: f64,
    h: f64,
    t_end: f64,
) -> Agreement {
    let mut controller_params = ControllerParams::default();
    controller_params.rls.mode = RlsMode::Off;
    let x0 = CartPoleState {
        x1: x1_0,
        ..CartPoleState::default()
    };
    let steps = (t_end / h).round() as u64;
    let mut trajectories: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut rapier = RapierCartPole::new(params, x0, settings);
    let mut analytic = AnalyticPlant::new(params, x0, REFERENCE_SUBSTEPS);
    let plants: [&mut dyn Plant; 2] = [&mut rapier, &mut analytic];
    let mut elapsed = 0.0;
    for (i, plant) in plants.into_iter().enumerate() {
        let mut controller = Controller::new(controller_params).expect("valid defaults");
        let start = Instant::now();
        run_closed_loop(
            &mut controller,
            plant,
            h,
            steps,
            |t| ReferenceSignal::Constant(0.0).at(t),
            |_| 0.0,
            |r| trajectories[i].push((r.state.x1, r.state.xc)),
        );
        if i == 0 {
            elapsed = start.elapsed().as_secs_f64();
        }
    }
    let mut out = Agreement {
        time_per_step: elapsed / steps as f64,
        ..Agreement::default()
    };
    for (a, b) in trajectories[0].iter().zip(&trajectories[1]) {
        out.max_angle_error = out.max_angle_error.max((a.0 - b.0).abs());
        out.max_cart_error = out.max_cart_error.max((a.1 - b.1).abs());
    }
    out
}
