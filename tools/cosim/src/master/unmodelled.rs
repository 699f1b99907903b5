//! The analytic plant with dynamics that no controller models: a first-order actuator lag and
//! Coulomb friction at the cart (the scenario's `plant.actuator_lag` and `plant.cart_friction`,
//! the sweeps' parameters of the same names).
//!
//! # The equations
//! The controller's command `u` (N) is held over each step, as on every plant. The force on the
//! cart is
//!
//! ```text
//! F = u_a - F_c tanh(vc / v_s)        du_a/dt = (u - u_a) / tau,  u_a(0) = 0
//! ```
//!
//! with `tau` = `actuator_lag` (s; 0: no lag, `u_a = u`), `F_c` = `cart_friction` (N; 0: no
//! friction) and `v_s` = [`FRICTION_VELOCITY`]. `F` enters the analytic model of
//! [`prnn_abc::model`] where the force does: it is a horizontal force on the cart like `u`, so
//! `x2'` and `vc'` are [`prnn_abc::model::Dynamics::derivative`] with `F` for `u`. The horizontal
//! momentum `(mc + m) vc - m l cos(x1) x2` then changes at exactly `F`. The disturbance `d` is
//! unchanged. The five states `(x1, x2, xc, vc, u_a)` are integrated together by the classic RK4
//! of [`prnn_abc::plant::rk4_steps`] (the same operations in the same order for the first four),
//! with [`UnmodelledPlant::substeps`] substeps per step.
//!
//! # The friction: a smooth Coulomb law
//! Coulomb friction `F_c sgn(vc)` has a jump at `vc = 0`. Inside a fixed-step RK4 a jump of the
//! right-hand side costs the method its order (the stages straddle the jump), and near rest the
//! cart chatters: every substep overshoots zero speed by up to `F_c dt / m_c` and the sign flips.
//! A stick-slip model (Karnopp: the cart sticks while the other forces on it stay below the
//! breakaway force) needs a switching state and an event test outside the integrator, and its
//! switch is a jump again. The standard regularisation used here replaces `sgn` by
//! `tanh(vc / v_s)` with `v_s = 1e-3 m/s`: the right-hand side is smooth, RK4 keeps its order, and
//! for `|vc| >> v_s` the friction is `F_c` to the bit (`tanh(x)` rounds to 1 for `x > 19.1`, i.e.
//! `|vc| > 0.0191 m/s`). Its price is what it gives instead of sticking: under a constant force
//! `|F_ext| < F_c` on a lone cart at rest, the cart does not stay at rest but creeps at the speed
//! where the friction balances the force, `vc = v_s atanh(F_ext / F_c)` (0.55 mm/s at half the
//! breakaway force); above `F_c` it accelerates at `(|F_ext| - F_c) / mass` once `|vc| >> v_s`. The
//! friction never exceeds `F_c` and always opposes the cart's velocity.
//!
//! # Step-size limits
//! The lag (eigenvalue `-1/tau`) and the friction near rest (slope `F_c / v_s` in N s/m, on an
//! inertia of at least `m_c`) are stiff for RK4 with a substep `dt = step_size /
//! analytic_substeps`: [`crate::scenario::Scenario::validate`] refuses `dt / tau >` [`STIFFNESS`]
//! and `F_c dt / (v_s m_c) >` [`STIFFNESS`] (RK4 on `y' = -y/tau` is stable up to `dt/tau =
//! 2.785`; at 2 its factor per substep is 1/3 for the exact `e^-2 = 0.135`, still a monotone decay).
//! With the defaults (1 ms, 4 substeps, `m_c` = 1 kg) that is `tau >= 0.125 ms` (or 0) and
//! `F_c <= 8 N`.
//!
//! # Why a plant of the master, not an option of the controller crate
//! The unmodelled dynamics belong to the test bench, not to the model the controller, the
//! firmware or the CartPole FMU implement: [`prnn_abc::plant::AnalyticPlant`] stays what it is
//! (`no_std`, the FMU's plant, bit-identical for every existing caller) and the controller crate
//! does not change at all. A scenario with both values 0 runs on [`prnn_abc::plant::AnalyticPlant`] itself
//! ([`crate::master::run::make_plant`]), so the default path is today's to the bit by construction; this
//! plant with both values 0 also gives its bits (its first four states go through
//! the same operations), which a test checks. The price: the sweeps' paired stepping of two
//! analytic plants ([`prnn_abc::plant::AnalyticPlant::step_pair`]) does not apply to it, its runs step one plant
//! at a time.
//!
//! What the controller is told of the force is the command `u` (`u_applied` with `force_source =
//! input` is the force the master held, not `u_a`): the lag and the friction are unmodelled.

use prnn_abc::model::{CartPoleState, Dynamics, ModelParams, PoleState};
use prnn_abc::plant::Plant;

use crate::scenario::{PlantKind, Scenario};
pub use crate::scenario::{FRICTION_VELOCITY, STIFFNESS};
use anyhow::Result;
use plant_rapier::RapierCartPole;
use prnn_abc::plant::AnalyticPlant;

/// The analytic cart-pole with a first-order actuator lag and smooth Coulomb friction at the
/// cart, integrated by RK4 with the lag's state as a fifth state (see the module documentation).
#[derive(Debug, Clone)]
pub struct UnmodelledPlant {
    /// The physical parameters of the plant.
    pub params: ModelParams,
    /// The current mechanical state.
    pub state: CartPoleState,
    /// The force the actuator applies to the cart, `u_a`, in N (0 at the start; equal to the
    /// held command after each step when there is no lag).
    pub actuator_force: f64,
    /// RK4 substeps per step; 1 or more.
    pub substeps: u32,
    /// The actuator's time constant `tau` in s; 0: no lag.
    pub actuator_lag: f64,
    /// The Coulomb friction force `F_c` in N; 0: none.
    pub cart_friction: f64,
    u: f64,
    d: f64,
}

impl UnmodelledPlant {
    /// A plant with parameters `params` starting at `state` with `u_a = 0`, `substeps` RK4
    /// substeps per step (at least 1 is used), an actuator time constant `actuator_lag` (s) and a
    /// Coulomb friction force `cart_friction` (N). Both must be finite and >= 0 (the scenario
    /// checks them).
    pub fn new(
        params: ModelParams,
        state: CartPoleState,
        substeps: u32,
        actuator_lag: f64,
        cart_friction: f64,
    ) -> Self {
        Self {
            params,
            state,
            actuator_force: 0.0,
            substeps: substeps.max(1),
            actuator_lag,
            cart_friction,
            u: 0.0,
            d: 0.0,
        }
    }

    /// The command currently held, in N.
    pub fn force(&self) -> f64 {
        self.u
    }

    /// The friction force on the cart along +x at cart velocity `vc` (m/s), in N:
    /// `-F_c tanh(vc / v_s)` (exactly 0 without friction).
    pub fn friction(&self, vc: f64) -> f64 {
        if self.cart_friction == 0.0 {
            0.0
        } else {
            -self.cart_friction * libm::tanh(vc / FRICTION_VELOCITY)
        }
    }

    /// The total horizontal force on the cart along +x, in N, at cart velocity `vc` (m/s) with
    /// actuator force `u_a` (N) and held command `u` (N): the actuator's force (the command itself
    /// without a lag) plus the friction.
    fn cart_force(&self, vc: f64, u_a: f64, u: f64) -> f64 {
        let applied = if self.actuator_lag > 0.0 { u_a } else { u };
        if self.cart_friction == 0.0 {
            applied
        } else {
            applied + self.friction(vc)
        }
    }

    /// The derivative of the five states (the mechanical state and `u_a`) under the command `u`
    /// (N) and the disturbance `d` (rad/s^2).
    fn derivative(
        &self,
        dynamics: &Dynamics,
        x: &CartPoleState,
        u_a: f64,
        u: f64,
        d: f64,
    ) -> (CartPoleState, f64) {
        let dx = dynamics.derivative(x, self.cart_force(x.vc, u_a, u), d);
        let du_a = if self.actuator_lag > 0.0 {
            (u - u_a) / self.actuator_lag
        } else {
            0.0
        };
        (dx, du_a)
    }

    /// One RK4 substep of length `h` (s): the operations of [`prnn_abc::plant::rk4_step`] on the
    /// mechanical state, the same stages for `u_a`.
    fn substep(&mut self, dynamics: &Dynamics, h: f64) {
        let add = |a: &CartPoleState, k: &CartPoleState, s: f64| CartPoleState {
            x1: a.x1 + s * k.x1,
            x2: a.x2 + s * k.x2,
            xc: a.xc + s * k.xc,
            vc: a.vc + s * k.vc,
        };
        let (x, ua, u, d) = (self.state, self.actuator_force, self.u, self.d);
        let (k1, l1) = self.derivative(dynamics, &x, ua, u, d);
        let (k2, l2) = self.derivative(dynamics, &add(&x, &k1, h / 2.0), ua + h / 2.0 * l1, u, d);
        let (k3, l3) = self.derivative(dynamics, &add(&x, &k2, h / 2.0), ua + h / 2.0 * l2, u, d);
        let (k4, l4) = self.derivative(dynamics, &add(&x, &k3, h), ua + h * l3, u, d);
        self.state = CartPoleState {
            x1: x.x1 + h / 6.0 * (k1.x1 + 2.0 * k2.x1 + 2.0 * k3.x1 + k4.x1),
            x2: x.x2 + h / 6.0 * (k1.x2 + 2.0 * k2.x2 + 2.0 * k3.x2 + k4.x2),
            xc: x.xc + h / 6.0 * (k1.xc + 2.0 * k2.xc + 2.0 * k3.xc + k4.xc),
            vc: x.vc + h / 6.0 * (k1.vc + 2.0 * k2.vc + 2.0 * k3.vc + k4.vc),
        };
        self.actuator_force = if self.actuator_lag > 0.0 {
            ua + h / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4)
        } else {
            u
        };
    }
}

impl Plant for UnmodelledPlant {
    fn set_force(&mut self, u: f64) {
        self.u = u;
    }

    fn set_disturbance(&mut self, d: f64) {
        self.d = d;
    }

    fn step(&mut self, h: f64) {
        let dt = h / f64::from(self.substeps);
        let dynamics = Dynamics::new(&self.params);
        for _ in 0..self.substeps {
            self.substep(&dynamics, dt);
        }
    }

    fn x1(&self) -> f64 {
        self.state.x1
    }

    fn x2(&self) -> f64 {
        self.state.x2
    }

    /// The pole's angular acceleration in rad/s^2 under the force on the cart now: the actuator's
    /// force (the held command without a lag) and the friction at the current velocity.
    fn x2_dot(&self) -> f64 {
        let pole = PoleState {
            x1: self.state.x1,
            x2: self.state.x2,
        };
        let force = self.cart_force(self.state.vc, self.actuator_force, self.u);
        self.params.pole_acceleration(pole, force, self.d)
    }

    fn cart_position(&self) -> f64 {
        self.state.xc
    }

    fn cart_velocity(&self) -> f64 {
        self.state.vc
    }
}

/// The plant of `kind` for `scenario`: for the analytic plant [`AnalyticPlant`] itself
/// ([`analytic_plant`]) unless the scenario has an actuator lag or a Coulomb friction, then
/// [`UnmodelledPlant`]. Fails for the rapier plant with unmodelled dynamics, which it does not
/// have.
pub fn make_plant(scenario: &Scenario, kind: PlantKind) -> Result<Box<dyn Plant>> {
    let spec = &scenario.plant;
    spec.check_unmodelled_supported(kind, "the rapier plant")?;
    Ok(match kind {
        PlantKind::Analytic if spec.has_unmodelled_dynamics() => {
            Box::new(unmodelled_plant(scenario))
        }
        PlantKind::Analytic => Box::new(analytic_plant(scenario)),
        PlantKind::Rapier => Box::new(RapierCartPole::new(
            spec.params.model(),
            initial_state(scenario),
            spec.rapier.settings(),
        )),
    })
}

/// The analytic plant of `scenario` (its model, initial state and RK4 substeps) without its
/// unmodelled dynamics (`plant.actuator_lag`, `plant.cart_friction`): [`make_plant`] adds them,
/// and callers check [`crate::scenario::PlantSpec::has_unmodelled_dynamics`] before using this.
pub fn analytic_plant(scenario: &Scenario) -> AnalyticPlant {
    AnalyticPlant::new(
        scenario.plant.params.model(),
        initial_state(scenario),
        scenario.plant.analytic_substeps,
    )
}

/// The analytic plant of `scenario` with its actuator lag and Coulomb friction (both may be 0).
pub fn unmodelled_plant(scenario: &Scenario) -> UnmodelledPlant {
    let spec = &scenario.plant;
    UnmodelledPlant::new(
        spec.params.model(),
        initial_state(scenario),
        spec.analytic_substeps,
        spec.actuator_lag,
        spec.cart_friction,
    )
}

/// The initial state of `scenario`'s plant.
fn initial_state(scenario: &Scenario) -> CartPoleState {
    let i = scenario.initial;
    CartPoleState {
        x1: i.x1,
        x2: i.x2,
        xc: i.xc,
        vc: i.vc,
    }
}
