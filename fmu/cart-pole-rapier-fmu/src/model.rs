//! The CartPoleRapier co-simulation model: the rapier2d cart-pole
//! ([`plant_rapier::RapierCartPole`]) behind the plant variable table of `plant_fmu`
//! plus rapier's settings.
//!
//! A communication step of `h` runs `round(h / dt)` (at least 1) rapier steps of equal length
//! `h / n`. `x2_dot` is the mean angular acceleration over the last rapier step,
//! `(x2 after it - x2 before it) / (h / n)`, under the `u` and `d` held over that step (0 before
//! the first step): rapier has no closed-form `x2'`, and this is what its integrator applied.
//! With `dt = h` it is the mean over the communication step.
//!
//! `u_applied` at a communication point is the `u` held over the communication step that ended
//! there (every rapier step of it ran under that force; 0 N before the first step); setting `u`
//! does not change it.
//!
//! The FMU state holds the whole rapier world (rapier's serde snapshot, see
//! `plant_rapier::RapierCartPole::to_bytes`), so a restored instance continues bit-identically.

use crate::limits;
use fmi_export::codec::{Reader, Writer};
use fmi_export::{
    Causality, CoSimModel, EnumItem, EnumType, ModelError, ModelInfo, StaticsCell, UnitDef,
    VarType, Variability, Variable,
};
use plant_fmu::{self as plant, check, Access, PlantInputs, PlantParams, Readings};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::plant::Plant;

/// The settings of the rapier plant as the FMU holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierFmuSettings {
    /// Rapier time step in s. Default 1e-3.
    pub dt: f64,
    /// Solver substeps per rapier step. Default 4.
    pub substeps: i32,
    /// Rail limits: 0 off (the cart runs free), 1 on (`[rail_min, rail_max]`). Default 0.
    pub rail_limits: i32,
    /// Lower rail limit in m (used with `rail_limits = 1`). Default -5.
    pub rail_min: f64,
    /// Upper rail limit in m (used with `rail_limits = 1`). Default 5.
    pub rail_max: f64,
    /// Viscous cart friction in N s/m. Default 0.
    pub cart_friction: f64,
    /// Viscous pivot damping in N m s/rad. Default 0.
    pub joint_damping: f64,
}

impl Default for RapierFmuSettings {
    fn default() -> Self {
        let s = RapierSettings::default();
        Self {
            dt: s.dt,
            substeps: s.substeps as i32,
            rail_limits: 0,
            rail_min: -5.0,
            rail_max: 5.0,
            cart_friction: s.cart_friction,
            joint_damping: s.joint_damping,
        }
    }
}

impl RapierFmuSettings {
    /// The plant's settings.
    pub fn plant_settings(&self) -> RapierSettings {
        RapierSettings {
            dt: self.dt,
            substeps: self.substeps.max(1) as usize,
            rail_limits: (self.rail_limits == 1).then_some([self.rail_min, self.rail_max]),
            cart_friction: self.cart_friction,
            joint_damping: self.joint_damping,
        }
    }
}

/// The parameters of CartPoleRapier.
pub type CartPoleRapierParams = PlantParams<RapierFmuSettings>;

/// Whether the rails limit the cart (`rail_limits`).
pub static RAIL_LIMITS: EnumType = EnumType {
    name: "RailLimits",
    items: &[
        EnumItem {
            name: "off",
            value: 0,
            description: "No rail limits: the cart runs free",
        },
        EnumItem {
            name: "on",
            value: 1,
            description:
                "The cart stays within [rail_min, rail_max] (joint limits of the prismatic joint)",
        },
    ],
};

const fn setting(
    name: &'static str,
    vr: u32,
    unit: Option<&'static str>,
    limit: limits::Limit,
    access: Access<RapierFmuSettings>,
    description: &'static str,
) -> Variable<Access<RapierFmuSettings>> {
    plant::row(
        name,
        vr,
        VarType::Real,
        Causality::Parameter,
        Variability::Fixed,
        unit,
        plant::lo(limit),
        plant::hi(limit),
        access,
        description,
    )
}

/// The variable table of CartPoleRapier.
pub static VARIABLES: [Variable<Access<RapierFmuSettings>>; 24] = plant_fmu::plant_variables!(
    "Pole angular acceleration: the mean over the last rapier step, (x2 after - x2 before)/(h/n) under the u and d held over it (0 before the first step); no direct feedthrough";
    setting("dt", 30, Some("s"), limits::DT, Access::Param(|p| &mut p.settings.dt),
        "Rapier time step; a step of h runs n = round(h/dt) (at least 1) rapier steps of h/n"),
    plant::row("substeps", 31, VarType::Integer, Causality::Parameter, Variability::Fixed, None,
        plant::lo(limits::SUBSTEPS), plant::hi(limits::SUBSTEPS),
        Access::IntParam(|p| &mut p.settings.substeps),
        "Solver substeps per rapier step (num_solver_iterations)"),
    plant::row("rail_limits", 32, VarType::Enumeration(&RAIL_LIMITS), Causality::Parameter,
        Variability::Fixed, None, None, None, Access::IntParam(|p| &mut p.settings.rail_limits),
        "Rail limits off (the cart runs free) or on ([rail_min, rail_max])"),
    setting("rail_min", 33, Some("m"), limits::RAIL_MIN, Access::Param(|p| &mut p.settings.rail_min),
        "Lower rail limit, an absolute cart position (rail_limits = on; < rail_max, <= x_0)"),
    setting("rail_max", 34, Some("m"), limits::RAIL_MAX, Access::Param(|p| &mut p.settings.rail_max),
        "Upper rail limit, an absolute cart position (rail_limits = on; > rail_min, >= x_0)"),
    setting("cart_friction", 35, Some("N.s/m"), limits::CART_FRICTION,
        Access::Param(|p| &mut p.settings.cart_friction),
        "Viscous cart friction, a velocity motor on the prismatic joint; 0 is frictionless"),
    setting("joint_damping", 36, Some("N.m.s/rad"), limits::JOINT_DAMPING,
        Access::Param(|p| &mut p.settings.joint_damping),
        "Viscous pivot damping, a velocity motor on the revolute joint; 0 is undamped"),
);

/// The units used by [`VARIABLES`].
pub static UNITS: [UnitDef; 11] = {
    let c = plant::COMMON_UNITS;
    [
        c[0],
        c[1],
        c[2],
        c[3],
        c[4],
        c[5],
        c[6],
        c[7],
        c[8],
        plant::unit("N.s/m", 1, 0, -1, 0),
        plant::unit("N.m.s/rad", 1, 2, -1, -1),
    ]
};

/// The CartPoleRapier model: parameters, held inputs and, after initialization, the plant.
#[derive(Debug, Clone)]
pub struct CartPoleRapierModel {
    /// Current parameter values.
    pub params: CartPoleRapierParams,
    /// Inputs set since the last communication point; they act in the next step.
    pub inputs: PlantInputs,
    /// The force in N that acted on the cart over the last completed step (the `u` held over
    /// it): the output `u_applied`, 0 before the first step.
    pub u_applied: f64,
    /// The plant, present from the end of initialization on.
    pub plant: Option<RapierCartPole>,
}

impl CartPoleRapierModel {
    /// The plant that initialization builds from the current parameters.
    pub fn initial_plant(params: &CartPoleRapierParams) -> RapierCartPole {
        RapierCartPole::new(
            params.model,
            params.initial,
            params.settings.plant_settings(),
        )
    }

    /// The outputs now: the plant's state (before initialization, the initial state, which is
    /// exactly what a freshly built plant reads, and `x2_dot = 0`) and the force of the last
    /// step (`u_applied`, 0 before the first).
    pub fn readings(&self) -> Readings {
        match &self.plant {
            Some(p) => Readings::of(p, self.u_applied),
            None => {
                let x = self.params.initial;
                Readings {
                    x1: x.x1,
                    x2: x.x2,
                    x2_dot: 0.0,
                    x: x.xc,
                    v: x.vc,
                    u_applied: self.u_applied,
                }
            }
        }
    }

    /// Checks every parameter and the rules between them, naming (for a rule) the parameter
    /// that was set.
    fn validate(&self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError> {
        let p = &self.params;
        p.validate_common()?;
        let s = &p.settings;
        for (limit, value) in [
            (limits::DT, s.dt),
            (limits::SUBSTEPS, f64::from(s.substeps)),
            (limits::RAIL_MIN, s.rail_min),
            (limits::RAIL_MAX, s.rail_max),
            (limits::CART_FRICTION, s.cart_friction),
            (limits::JOINT_DAMPING, s.joint_damping),
        ] {
            check(limit, value)?;
        }
        if s.rail_limits == 1 {
            if s.rail_min >= s.rail_max {
                return Err(ModelError(if was_set("rail_max") && !was_set("rail_min") {
                    format!(
                        "invalid parameter rail_max = {}: must be > rail_min = {}",
                        s.rail_max, s.rail_min
                    )
                } else {
                    format!(
                        "invalid parameter rail_min = {}: must be < rail_max = {}",
                        s.rail_min, s.rail_max
                    )
                }));
            }
            let x0 = p.initial.xc;
            if !(s.rail_min..=s.rail_max).contains(&x0) {
                return Err(ModelError(format!(
                    "invalid parameter x_0 = {x0}: must be within the rails [{}, {}] (rail_limits = on)",
                    s.rail_min, s.rail_max
                )));
            }
        }
        Ok(())
    }
}

/// The state format written by [`CoSimModel::serialize`]; bump on any change of layout.
const STATE_LAYOUT_VERSION: u32 = 2;

static STATICS: StaticsCell = StaticsCell::new();

impl CoSimModel for CartPoleRapierModel {
    type Access = Access<RapierFmuSettings>;

    const INFO: ModelInfo = ModelInfo {
        model_identifier: "CartPoleRapier",
        description: "Inverted pendulum on a cart with joint-level rigid-body physics in rapier2d (f64): a cart on a prismatic joint, a uniform rod on a revolute joint",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 0.001,
    };

    plant_fmu::plant_model_common!(CartPoleRapierParams);

    fn documentation_html() -> &'static str {
        include_str!("documentation.html")
    }

    fn exit_initialization(&mut self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError> {
        self.validate(was_set)?;
        self.plant = Some(Self::initial_plant(&self.params));
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or_else(|| ModelError("the model is not initialized".into()))?;
        let dt = self.params.settings.dt;
        let n = (h / dt).round();
        if n > limits::MAX_RAPIER_STEPS_PER_STEP {
            return Err(ModelError(format!(
                "a step of h = {h} needs {n:e} rapier steps of dt = {dt}; at most {:e} per step",
                limits::MAX_RAPIER_STEPS_PER_STEP
            )));
        }
        // Stepped on a copy (bit-identical, see plant_rapier's Clone) so that a failed step
        // changes nothing.
        let mut next = plant.clone();
        next.set_force(self.inputs.u);
        next.set_disturbance(self.inputs.d);
        next.step(h);
        // Rapier neutralizes non-finite states itself (its quarantine freezes the bodies), so
        // that is a failed step too.
        if next.quarantined() || !Readings::of(&next, self.inputs.u).is_finite() {
            return Err(plant::non_finite_step(t, h, &self.inputs));
        }
        self.plant = Some(next);
        self.u_applied = self.inputs.u;
        Ok(())
    }

    fn serialize(&self, out: &mut Vec<u8>) {
        let mut w = Writer(out);
        w.u32(STATE_LAYOUT_VERSION);
        plant::write_params_and_inputs(&mut w, &VARIABLES, &self.params, &self.inputs);
        w.f64(self.u_applied);
        w.bool(self.plant.is_some());
        if let Some(p) = &self.plant {
            let bytes = p.to_bytes();
            w.u32(bytes.len() as u32);
            out.extend_from_slice(&bytes);
        }
    }

    fn deserialize(bytes: &[u8]) -> Result<Self, ModelError> {
        let mut r = Reader::new(bytes);
        let layout = r.u32()?;
        if layout != STATE_LAYOUT_VERSION {
            return Err(ModelError(format!(
                "serialized state has layout version {layout}, this FMU reads {STATE_LAYOUT_VERSION}"
            )));
        }
        let mut params = CartPoleRapierParams::default();
        let inputs = plant::read_params_and_inputs(&mut r, &VARIABLES, &mut params)?;
        let u_applied = plant::finite(r.f64()?, "u_applied")?;
        let plant = if r.bool()? {
            let len = r.u32()? as usize;
            let rest = r.rest();
            if len != rest.len() {
                return Err(ModelError(format!(
                    "serialized state is corrupt: the rapier world has {len} bytes, {} remain",
                    rest.len()
                )));
            }
            let p = RapierCartPole::from_bytes(rest)
                .map_err(|e| ModelError(format!("serialized state is corrupt: {e}")))?;
            if *p.params() != params.model || *p.settings() != params.settings.plant_settings() {
                return Err(ModelError(
                    "serialized state is corrupt: the rapier plant's parameters differ from the FMU's"
                        .into(),
                ));
            }
            Some(p)
        } else {
            r.finish()?;
            None
        };
        Ok(Self {
            params,
            inputs,
            u_applied,
            plant,
        })
    }
}
