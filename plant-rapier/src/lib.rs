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
//! - No speed caps (`normalized_max_linear_velocity = f64::MAX`, `allow_fast_rotation` on the
//!   pole): by default rapier clamps linear speeds to 400 m/s and the rotation per step to pi/4
//!   without a word.
//!
//! # Snapshots
//! [`Clone`] copies the whole rapier world (bodies, joints with their warm-start impulses,
//! islands, broad and narrow phase) and gives the copy a fresh physics pipeline, which holds only
//! per-step workspace; [`RapierCartPole::to_bytes`] and [`RapierCartPole::from_bytes`] do the same
//! through rapier's own serde snapshot (feature `serde-serialize`, encoded with bincode). Either
//! copy continues bit-identically (tests in `tests/snapshots.rs`).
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
///
/// `x1`, `x2`, `cart_position` and `cart_velocity` read the bodies after the last step;
/// `x2_dot` is the mean angular acceleration over the last rapier step (0 before the first).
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
    quarantined: bool,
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
        // No speed caps: rapier by default clamps linear speed to 400 m/s and the rotation per
        // step to pi/4, silently; a physics plant must not.
        ip.normalized_max_linear_velocity = f64::MAX;

        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let cart = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(state.xc, 0.0))
                .linvel(Vector::new(state.vc, 0.0))
                .lock_rotations()
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(Vector::ZERO, params.m_c, 1.0)),
        );
        let (s, c) = prnn_abc::math::sin_cos(state.x1);
        let l = params.l;
        let pole = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(state.xc - l * s, l * c))
                .rotation(state.x1)
                .linvel(Vector::new(state.vc - state.x2 * l * c, -state.x2 * l * s))
                .angvel(state.x2)
                .allow_fast_rotation(true)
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
            quarantined: false,
        }
    }

    /// The settings the plant was built with.
    pub fn settings(&self) -> &RapierSettings {
        &self.settings
    }

    /// The physical parameters the plant was built with.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// The force currently held, in N.
    pub fn force(&self) -> f64 {
        self.u
    }

    /// The disturbance currently held, in rad/s^2.
    pub fn disturbance(&self) -> f64 {
        self.d
    }

    /// The plant's complete state: the rapier world as rapier's serde snapshot, the body
    /// handles, parameters, settings, the held force and disturbance, and the unwrapped angle.
    /// Little-endian bincode; [`RapierCartPole::from_bytes`] reads it back.
    pub fn to_bytes(&self) -> Vec<u8> {
        bincode::serialize(&self.saved()).expect("a rapier world serializes")
    }

    fn saved(&self) -> Saved<'_> {
        let (p, s) = (&self.params, &self.settings);
        (
            SNAPSHOT_VERSION,
            &self.world,
            self.cart,
            self.pole,
            [p.g, p.m_c, p.m, p.l],
            (
                s.dt,
                s.substeps as u64,
                s.rail_limits,
                s.cart_friction,
                s.joint_damping,
            ),
            [self.u, self.d, self.angle, self.raw_angle, self.x2_dot],
            self.quarantined,
        )
    }

    /// Rebuilds a plant from bytes written by [`RapierCartPole::to_bytes`]. Rejects bytes that
    /// do not decode (reading at most as many bytes as given), of another snapshot version, with
    /// trailing bytes, whose handles do not name the world's cart and pole, or with non-finite
    /// numbers.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        use bincode::Options;
        let options = bincode::options()
            .with_fixint_encoding()
            .with_limit(bytes.len() as u64)
            .reject_trailing_bytes();
        let (version, world, cart, pole, p, s, v, quarantined): Loaded = options
            .deserialize(bytes)
            .map_err(|e| format!("the rapier world does not decode: {e}"))?;
        if version != SNAPSHOT_VERSION {
            return Err(format!(
                "rapier snapshot version {version}, this plant reads {SNAPSHOT_VERSION}"
            ));
        }
        let numbers = p.iter().chain(&v).chain([&s.0, &s.3, &s.4]);
        if numbers.clone().any(|x| !x.is_finite()) {
            return Err("the rapier plant's numbers are not finite".into());
        }
        if !(world.bodies.contains(cart) && world.bodies.contains(pole)) || cart == pole {
            return Err("the rapier world lacks the cart or the pole".into());
        }
        Ok(Self {
            world,
            cart,
            pole,
            params: ModelParams {
                g: p[0],
                m_c: p[1],
                m: p[2],
                l: p[3],
            },
            settings: RapierSettings {
                dt: s.0,
                substeps: s.1 as usize,
                rail_limits: s.2,
                cart_friction: s.3,
                joint_damping: s.4,
            },
            u: v[0],
            d: v[1],
            angle: v[2],
            raw_angle: v[3],
            x2_dot: v[4],
            quarantined,
        })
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
        let c = prnn_abc::math::cos(self.angle);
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
        self.quarantined |= !self.world.quarantine().is_empty();
    }

    /// Whether rapier met a non-finite state in any step so far and neutralized it (its
    /// quarantine: the affected bodies are frozen), so that the readings are no longer the
    /// physics. Happens only with absurd inputs, e.g. a force of 1e308 N.
    pub fn quarantined(&self) -> bool {
        self.quarantined
    }
}

/// The layout version of [`RapierCartPole::to_bytes`]; bump on any change.
const SNAPSHOT_VERSION: u32 = 1;

/// Settings as serialized: dt, substeps, rail limits, cart friction, joint damping.
type SavedSettings = (f64, u64, Option<[f64; 2]>, f64, f64);

/// What [`RapierCartPole::to_bytes`] writes, in order.
type Saved<'a> = (
    u32,
    &'a PhysicsWorld,
    RigidBodyHandle,
    RigidBodyHandle,
    [f64; 4],
    SavedSettings,
    [f64; 5],
    bool,
);

/// What [`RapierCartPole::from_bytes`] reads.
type Loaded = (
    u32,
    PhysicsWorld,
    RigidBodyHandle,
    RigidBodyHandle,
    [f64; 4],
    SavedSettings,
    [f64; 5],
    bool,
);

impl Clone for RapierCartPole {
    /// A copy that continues bit-identically: every set of the world is cloned; the pipelines
    /// and the CCD solver hold only per-step workspace (rapier skips them in its own serde
    /// snapshot) and start fresh.
    fn clone(&self) -> Self {
        let w = &self.world;
        Self {
            world: PhysicsWorld {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: w.islands.clone(),
                broad_phase: w.broad_phase.clone(),
                narrow_phase: w.narrow_phase.clone(),
                bodies: w.bodies.clone(),
                colliders: w.colliders.clone(),
                impulse_joints: w.impulse_joints.clone(),
                multibody_joints: w.multibody_joints.clone(),
                soft_bodies: w.soft_bodies.clone(),
                ccd_solver: CCDSolver::new(),
            },
            cart: self.cart,
            pole: self.pole,
            params: self.params,
            settings: self.settings,
            u: self.u,
            d: self.d,
            angle: self.angle,
            raw_angle: self.raw_angle,
            x2_dot: self.x2_dot,
            quarantined: self.quarantined,
        }
    }
}

impl std::fmt::Debug for RapierCartPole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierCartPole")
            .field("params", &self.params)
            .field("settings", &self.settings)
            .field("state", &self.state())
            .field("u", &self.u)
            .field("d", &self.d)
            .finish_non_exhaustive()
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
