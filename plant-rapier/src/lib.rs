//! A cart-pole with joint-level rigid-body physics in rapier2d (f64), behind the same
//! [`Plant`] trait as the analytic model of `prnn_abc::model`.
//!
//! # Model
//! - Ground: a fixed body. Cart: a dynamic body of mass `m_c` with rotation locked, on a
//!   prismatic joint along +x to the ground.
//! - Pole: a dynamic body of mass `m` and inertia `m (2 l)^2 / 12` about its centre (set
//!   explicitly; the bodies have no colliders, so nothing collides), on a revolute joint at the
//!   pivot, which is the cart's origin and the point `(0, -l)` of the pole's frame.
//! - Gravity `(0, -g)`.
//!
//! # Sign convention
//! As in the analytic model: the pole's rotation is `x1`, counter-clockwise positive, so a
//! positive `x1` leans the top towards -x; the force `u` acts on the cart along +x.
//!
//! # Disturbance
//! `d` (rad/s^2) is applied as a torque on the pole, `tau = d m l^2 (4/3 - m cos^2 x1 / (m_c+m))`,
//! the torque that adds exactly `d` to `x2'` on a free cart (the effective inertia of the pole).
//! A torque changes no horizontal momentum, as in the analytic model. It is evaluated at the
//! angle at the start of each rapier step and held over that step.
//!
//! # Settings that matter (rapier 0.36)
//! - `num_internal_stabilization_iterations = 0`: the default 1 makes impulse joints about 30
//!   times less accurate.
//! - Sleeping off, no colliders (so no contacts between the joined bodies).
//! - Forces added with `add_force` persist, so they are reset before every step.
//! - `rotation().angle()` wraps to (-pi, pi], so the angle is unwrapped.
//! - f64 throughout: f32 has a rounding floor near 1e-4 rad.
#![warn(missing_docs)]

pub mod agreement;

use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::Plant;
use rapier2d_f64::prelude::*;

/// Settings of the rapier plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierSettings {
    /// Rapier time step in s; a plant step of `h` runs `round(h/dt)` (at least 1) rapier steps of
    /// equal length. Default 1e-3.
    pub dt: f64,
    /// Solver substeps per rapier step (`num_solver_iterations`). Default 4.
    pub substeps: usize,
    /// Cart travel limits `[min, max]` in m (absolute positions) on the prismatic joint, if any.
    /// Default none.
    pub rail_limits: Option<[f64; 2]>,
    /// Viscous cart friction in N s/m, a velocity motor on the prismatic joint. Default 0.
    pub cart_friction: f64,
    /// Viscous pivot damping in N m s/rad, a velocity motor on the revolute joint. Default 0.
    pub joint_damping: f64,
}

impl Default for RapierSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            substeps: 4,
            rail_limits: None,
            cart_friction: 0.0,
            joint_damping: 0.0,
        }
    }
}

/// The rapier cart-pole.
pub struct RapierCartPole {
    world: PhysicsWorld,
    cart: RigidBodyHandle,
    pole: RigidBodyHandle,
    params: ModelParams,
    settings: RapierSettings,
    u: f64,
    d: f64,
    angle: f64,
    raw_angle: f64,
    x2_dot: f64,
}

impl RapierCartPole {
    /// A plant with physical parameters `params` starting at `state`.
    pub fn new(params: ModelParams, state: CartPoleState, settings: RapierSettings) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -params.g);
        let ip = &mut world.integration_parameters;
        ip.dt = settings.dt;
        ip.num_solver_iterations = settings.substeps.max(1);
        ip.num_internal_stabilization_iterations = 0;

        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let cart = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(state.xc, 0.0))
                .linvel(Vector::new(state.vc, 0.0))
                .lock_rotations()
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(Vector::ZERO, params.m_c, 1.0)),
        );
        let (s, c) = state.x1.sin_cos();
        let l = params.l;
        let pole = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(state.xc - l * s, l * c))
                .rotation(state.x1)
                .linvel(Vector::new(state.vc - state.x2 * l * c, -state.x2 * l * s))
                .angvel(state.x2)
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    params.m,
                    params.pole_inertia(),
                )),
        );
        let mut rail = PrismaticJointBuilder::new(Vector::X)
            .local_anchor1(Vector::ZERO)
            .local_anchor2(Vector::ZERO)
            .contacts_enabled(false);
        if let Some(limits) = settings.rail_limits {
            rail = rail.limits(limits);
        }
        if settings.cart_friction > 0.0 {
            rail = rail
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, settings.cart_friction);
        }
        world.insert_impulse_joint(ground, cart, rail);
        let mut pivot = RevoluteJointBuilder::new()
            .local_anchor1(Vector::ZERO)
            .local_anchor2(Vector::new(0.0, -l))
            .contacts_enabled(false);
        if settings.joint_damping > 0.0 {
            pivot = pivot
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, settings.joint_damping);
        }
        world.insert_impulse_joint(cart, pole, pivot);
        Self {
            world,
            cart,
            pole,
            params,
            settings,
            u: 0.0,
            d: 0.0,
            angle: state.x1,
            raw_angle: state.x1,
            x2_dot: 0.0,
        }
    }

    /// The settings the plant was built with.
    pub fn settings(&self) -> &RapierSettings {
        &self.settings
    }

    fn pole_body(&self) -> &RigidBody {
        &self.world.bodies[self.pole]
    }

    fn cart_body(&self) -> &RigidBody {
        &self.world.bodies[self.cart]
    }

    /// One rapier step of `dt` seconds with the held force and disturbance.
    fn rapier_step(&mut self, dt: f64) {
        let p = self.params;
        let c = self.angle.cos();
        let tau = self.d * p.m * p.l * p.l * (4.0 / 3.0 - p.m * c * c / p.total_mass());
        let w0 = self.pole_body().angvel();
        {
            let cart = &mut self.world.bodies[self.cart];
            cart.reset_forces(false);
            cart.add_force(Vector::new(self.u, 0.0), false);
        }
        {
            let pole = &mut self.world.bodies[self.pole];
            pole.reset_torques(false);
            pole.add_torque(tau, false);
        }
        self.world.integration_parameters.dt = dt;
        self.world.step();
        let raw = self.pole_body().rotation().angle();
        let mut delta = raw - self.raw_angle;
        delta -= (delta / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        self.angle += delta;
        self.raw_angle = raw;
        self.x2_dot = (self.pole_body().angvel() - w0) / dt;
    }
}

impl Plant for RapierCartPole {
    fn set_force(&mut self, u: f64) {
        self.u = u;
    }

    fn set_disturbance(&mut self, d: f64) {
        self.d = d;
    }

    fn step(&mut self, h: f64) {
        let n = (h / self.settings.dt).round().max(1.0) as usize;
        let dt = h / n as f64;
        for _ in 0..n {
            self.rapier_step(dt);
        }
    }

    fn x1(&self) -> f64 {
        self.angle
    }

    fn x2(&self) -> f64 {
        self.pole_body().angvel()
    }

    /// The mean angular acceleration over the last rapier step, in rad/s^2.
    fn x2_dot(&self) -> f64 {
        self.x2_dot
    }

    fn cart_position(&self) -> f64 {
        self.cart_body().translation().x
    }

    fn cart_velocity(&self) -> f64 {
        self.cart_body().linvel().x
    }
}
