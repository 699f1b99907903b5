//! The CartPole co-simulation model: the analytic cart-pole (eq. 1 of the paper, a frictionless
//! cart with a uniform rod of length `2 l`, with the conventions of docs/conventions.md) integrated by classic
//! RK4 with `substeps` equal substeps per communication step
//! ([`prnn_abc::plant::AnalyticPlant`]).
//!
//! `x2_dot` at a communication point t is the model's `x2'` at the state at t under the force
//! and disturbance held over the step that ended at t (0 N and 0 rad/s^2 before the first step):
//! exactly the pairing the controller's `acceleration_source = measured` regresses (the
//! regressor at the current state with the force of the last step), so with the true parameters
//! and no disturbance the regression holds exactly. It does not depend on the inputs set at t.
//!
//! `u_applied` at t is the `u` held over the step that ended at t (0 N before the first step),
//! the force that regression pairs with; setting `u` at t does not change it.

use crate::limits;
use fmi_export::codec::{Reader, Writer};
use fmi_export::{CoSimModel, ModelError, ModelInfo, StaticsCell, UnitDef, Variable};
use plant_fmu::{self as plant, check, Access, PlantInputs, PlantParams, Readings};
use prnn_abc::model::CartPoleState;
use prnn_abc::plant::{AnalyticPlant, Plant};

/// The settings of the analytic plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticSettings {
    /// RK4 substeps per communication step (`substeps`), in [`limits::SUBSTEPS`]. Default 4.
    pub substeps: i32,
}

impl Default for AnalyticSettings {
    fn default() -> Self {
        Self { substeps: 4 }
    }
}

/// The parameters of CartPole.
pub type CartPoleParams = PlantParams<AnalyticSettings>;

/// The variable table of CartPole.
pub static VARIABLES: [Variable<Access<AnalyticSettings>>; 18] = plant_fmu::plant_variables!(
    "Pole angular acceleration: the model's x2' at the current state under the u and d held over the last step (0 N, 0 rad/s2 before the first step); no direct feedthrough";
    plant::row("substeps", 30, VarType::Integer, fmi_export::Causality::Parameter,
        fmi_export::Variability::Fixed, None, plant::lo(limits::SUBSTEPS), plant::hi(limits::SUBSTEPS),
        Access::IntParam(|p| &mut p.settings.substeps),
        "RK4 substeps per communication step (equal lengths h/substeps)"),
);

/// The units used by [`VARIABLES`].
pub static UNITS: [UnitDef; 9] = plant::COMMON_UNITS;

/// The CartPole model: parameters, held inputs and, after initialization, the plant.
#[derive(Debug, Clone)]
pub struct CartPoleModel {
    /// Current parameter values.
    pub params: CartPoleParams,
    /// Inputs set since the last communication point; they act in the next step.
    pub inputs: PlantInputs,
    /// The force in N that acted on the cart over the last completed step (the `u` held over
    /// it): the output `u_applied`, 0 before the first step.
    pub u_applied: f64,
    /// The plant, present from the end of initialization on.
    pub plant: Option<AnalyticPlant>,
}

impl CartPoleModel {
    /// The plant that initialization builds from the current parameters.
    pub fn initial_plant(params: &CartPoleParams) -> AnalyticPlant {
        AnalyticPlant::new(
            params.model,
            params.initial,
            params.settings.substeps.max(1) as u32,
        )
    }

    /// The outputs now: the plant's state (before initialization, the initial state) and the
    /// force of the last step.
    pub fn readings(&self) -> Readings {
        match &self.plant {
            Some(p) => Readings::of(p, self.u_applied),
            None => Readings::of(&Self::initial_plant(&self.params), self.u_applied),
        }
    }

    fn validate(&self) -> Result<(), ModelError> {
        self.params.validate_common()?;
        check(limits::SUBSTEPS, f64::from(self.params.settings.substeps))
    }
}

/// The state format written by [`CoSimModel::serialize`]; bump on any change of layout.
const STATE_LAYOUT_VERSION: u32 = 2;

static STATICS: StaticsCell = StaticsCell::new();

impl CoSimModel for CartPoleModel {
    type Access = Access<AnalyticSettings>;

    const INFO: ModelInfo = ModelInfo {
        model_identifier: "CartPole",
        description: "Inverted pendulum on a cart: the analytic model (eq. 1 of the paper, a frictionless cart with a uniform rod) integrated by RK4 with internal substeps",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 0.001,
    };

    plant_fmu::plant_model_common!(CartPoleParams);

    fn documentation_html() -> &'static str {
        include_str!("documentation.html")
    }

    fn exit_initialization(&mut self, _was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError> {
        self.validate()?;
        self.plant = Some(Self::initial_plant(&self.params));
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or_else(|| ModelError("the model is not initialized".into()))?;
        let mut next = plant.clone();
        next.set_force(self.inputs.u);
        next.set_disturbance(self.inputs.d);
        next.step(h);
        if !Readings::of(&next, self.inputs.u).is_finite() {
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
            let s = p.state;
            for v in [s.x1, s.x2, s.xc, s.vc, p.force(), p.disturbance()] {
                w.f64(v);
            }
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
        let mut params = CartPoleParams::default();
        let inputs = plant::read_params_and_inputs(&mut r, &VARIABLES, &mut params)?;
        let u_applied = plant::finite(r.f64()?, "u_applied")?;
        let plant = if r.bool()? {
            let mut v = [0.0; 6];
            for x in &mut v {
                *x = plant::finite(r.f64()?, "plant state")?;
            }
            let state = CartPoleState {
                x1: v[0],
                x2: v[1],
                xc: v[2],
                vc: v[3],
            };
            // After initialization the parameters are the plant's (all are fixed).
            let mut p = AnalyticPlant::new(params.model, state, params.settings.substeps as u32);
            p.set_force(v[4]);
            p.set_disturbance(v[5]);
            Some(p)
        } else {
            None
        };
        r.finish()?;
        Ok(Self {
            params,
            inputs,
            u_applied,
            plant,
        })
    }
}
