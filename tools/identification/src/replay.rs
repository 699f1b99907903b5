//! Open-loop replay of a recorded closed loop, and how far a replay moves the force when its
//! inputs differ from the recording in their last bits.
//!
//! A replay feeds a fresh controller the inputs a closed loop recorded, sample by sample, as an
//! importer does with an input file (fmpy, fmusim, `prnn-cosim open-loop`, the FMI-LS-REF
//! reference results). The controller's own force then never reaches the plant: the recorded
//! response came from the recorded force. Replayed bit for bit, the controller retraces the
//! closed loop exactly. Replayed with one input sample changed by one ulp, or with every input
//! rounded to 16 significant digits (a CSV file), the force may differ; a replay-stable
//! estimator keeps that difference at the size of the change times the loop's gain, and the
//! gain the same for every size of change ([`Stability`]).

use crate::{run_case_observed, EstimatorCase, STEP};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::sim::{run_closed_loop, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams, Inputs};

/// A recorded closed loop: the controller's parameters, its inputs at every communication point
/// and the force it applied from each point on.
#[derive(Debug, Clone)]
pub struct Recording {
    /// What the recording is of.
    pub name: &'static str,
    /// The controller's parameters.
    pub params: ControllerParams,
    /// Communication step in s.
    pub h: f64,
    /// The controller's inputs at every communication point.
    pub inputs: Vec<Inputs>,
    /// The force in N applied from each point on.
    pub forces: Vec<f64>,
}

/// Initial pole angle of the FMI-LS-REF reference experiment in rad.
pub const REFERENCE_X1_START: f64 = 0.2;
/// Duration of the FMI-LS-REF reference experiment in s (the FMU's default experiment).
pub const REFERENCE_STOP_TIME: f64 = 1.0;

impl Recording {
    /// The closed loop the FMUs' FMI-LS-REF input files are recorded from: the controller at
    /// `params` regulating the analytic cart-pole (default parameters, 4 RK4 substeps, no
    /// disturbance) from [`REFERENCE_X1_START`] for [`REFERENCE_STOP_TIME`] at 1 ms.
    pub fn reference_experiment(params: ControllerParams) -> Self {
        let mut controller = Controller::new(params).expect("valid parameters");
        let x0 = CartPoleState {
            x1: REFERENCE_X1_START,
            ..CartPoleState::default()
        };
        let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
        let mut rec = Self::empty("FMI-LS-REF reference experiment", params, STEP);
        let steps = (REFERENCE_STOP_TIME / STEP).round() as u64;
        run_closed_loop(
            &mut controller,
            &mut plant,
            STEP,
            steps,
            |t| ReferenceSignal::Constant(0.0).at(t),
            |_| 0.0,
            |r| rec.push(r.inputs, r.outputs.u),
        );
        rec
    }

    /// The closed loop of an estimator case on the analytic plant, with the case's settings for
    /// estimator `params.rls.mode` ([`EstimatorCase::params`]).
    pub fn estimator_case(case: EstimatorCase, params: ControllerParams) -> Self {
        let mut plant = AnalyticPlant::new(ModelParams::default(), case.initial_state(), 4);
        let mut rec = Self::empty(case.name(), params, STEP);
        run_case_observed(case, params, &mut plant, &mut |r| {
            rec.push(r.inputs, r.outputs.u)
        });
        rec
    }

    fn empty(name: &'static str, params: ControllerParams, h: f64) -> Self {
        Self {
            name,
            params,
            h,
            inputs: Vec::new(),
            forces: Vec::new(),
        }
    }

    fn push(&mut self, inputs: Inputs, u: f64) {
        self.inputs.push(inputs);
        self.forces.push(u);
    }
}

/// The forces in N of a fresh controller with `params` fed `inputs`, one per communication
/// point: the output at each point, then the step to the next (the order of a closed loop).
pub fn replay(params: ControllerParams, inputs: &[Inputs], h: f64) -> Vec<f64> {
    let mut c = Controller::new(params).expect("valid parameters");
    let mut forces = Vec::with_capacity(inputs.len());
    for (k, i) in inputs.iter().enumerate() {
        if k == 0 {
            c.initialize(i);
        }
        let (out, qp) = c.outputs_and_qp(i);
        forces.push(out.u);
        c.step_with_qp(i, &qp, h);
    }
    forces
}

/// The largest `|u replayed - u recorded|` in N of a replay of `inputs` against `rec`.
pub fn largest_change(rec: &Recording, inputs: &[Inputs]) -> f64 {
    replay(rec.params, inputs, rec.h)
        .iter()
        .zip(&rec.forces)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// A measured input of the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// The pole angle `x1` in rad.
    X1,
    /// The pole angular velocity `x2` in rad/s.
    X2,
    /// The measured acceleration `x2_dot` in rad/s^2.
    X2Dot,
}

impl Signal {
    /// Every measured input.
    pub const ALL: [Self; 3] = [Self::X1, Self::X2, Self::X2Dot];

    /// The input's name in the FMU.
    pub fn name(self) -> &'static str {
        match self {
            Self::X1 => "x1",
            Self::X2 => "x2",
            Self::X2Dot => "x2_dot",
        }
    }

    fn of(self, i: &mut Inputs) -> &mut f64 {
        match self {
            Self::X1 => &mut i.x1,
            Self::X2 => &mut i.x2,
            Self::X2Dot => &mut i.x2_dot,
        }
    }
}

/// The next double above `v` (one ulp up; from +0 the smallest subnormal).
pub fn ulp_up(v: f64) -> f64 {
    if v == 0.0 {
        f64::from_bits(1)
    } else if v > 0.0 {
        f64::from_bits(v.to_bits() + 1)
    } else {
        f64::from_bits(v.to_bits() - 1)
    }
}

/// `v` rounded to `digits` significant decimal digits, as a CSV file with that many digits
/// holds it.
pub fn round_to_digits(v: f64, digits: usize) -> f64 {
    std::format!("{:.*e}", digits.saturating_sub(1), v)
        .parse()
        .expect("a formatted double parses")
}

/// The sample indices a stability probe changes: 1 to 50 (early in a run, where an estimator's
/// covariance is far from converged) and a spread of later ones, all below `len`.
pub fn probed_samples(len: usize) -> Vec<usize> {
    let later = [
        60, 80, 100, 150, 200, 300, 500, 700, 1000, 2000, 5000, 10000, 15000,
    ];
    (1..=50).chain(later).filter(|&k| k < len).collect()
}

/// The relative sizes of a change of one input whose response must be linear: 1e-15 to 1e-6.
pub const LINEARITY_SIZES: [f64; 10] = [
    1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6,
];

/// The sample of the linearity probe (that of the probe that found the amplification).
pub const LINEARITY_SAMPLE: usize = 10;

/// How a replay of a recording responds to small changes of its inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// The replay of the unchanged inputs differs from the recording by this much, in N (0: the
    /// replay retraces the closed loop).
    pub unchanged: f64,
    /// The largest change of the force in N for one ulp up of a single input sample, over
    /// [`probed_samples`] and [`Signal::ALL`].
    pub worst_ulp: f64,
    /// Where that came from: the sample index and the input.
    pub worst_ulp_at: (usize, Signal),
    /// The largest change of the force in N with every input rounded to 16 significant digits.
    pub rounded: f64,
    /// For each of [`LINEARITY_SIZES`] (relative to `|x2|`, or in rad/s where `x2` is 0), `x2`
    /// of sample [`LINEARITY_SAMPLE`] changed by that much: the change of `x2` in rad/s and
    /// the largest change of the force in N.
    pub responses: Vec<Response>,
}

/// The response of a replay to one change of an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// The relative size of the change.
    pub size: f64,
    /// The change of the input (rad/s for `x2`).
    pub delta: f64,
    /// The largest change of the force in N.
    pub du: f64,
}

impl Response {
    /// The gain `du / delta` (N per unit of the input).
    pub fn gain(&self) -> f64 {
        self.du / self.delta
    }
}

impl Stability {
    /// The gain of the largest change (the linear response, far above rounding).
    pub fn gain(&self) -> f64 {
        self.responses.last().map_or(f64::NAN, Response::gain)
    }

    /// The largest factor by which the gain of a change whose response exceeds `floor` (N, the
    /// rounding level of a replay) differs from [`Stability::gain`], either way; 1 when no
    /// response exceeds the floor but the largest.
    pub fn gain_spread(&self, floor: f64) -> f64 {
        let g = self.gain();
        self.responses
            .iter()
            .filter(|r| r.du > floor)
            .map(|r| (r.gain() / g).max(g / r.gain()))
            .fold(1.0, f64::max)
    }
}

/// Probes the replay of `rec` (see [`Stability`]).
pub fn probe(rec: &Recording) -> Stability {
    let unchanged = largest_change(rec, &rec.inputs);
    let mut worst_ulp = 0.0;
    let mut worst_ulp_at = (0, Signal::X1);
    let mut changed = rec.inputs.clone();
    for k in probed_samples(rec.inputs.len()) {
        for signal in Signal::ALL {
            let original = *signal.of(&mut changed[k]);
            *signal.of(&mut changed[k]) = ulp_up(original);
            let du = largest_change(rec, &changed);
            *signal.of(&mut changed[k]) = original;
            if du > worst_ulp {
                worst_ulp = du;
                worst_ulp_at = (k, signal);
            }
        }
    }
    let rounded_inputs: Vec<Inputs> = rec
        .inputs
        .iter()
        .map(|i| {
            let r = |v: f64| round_to_digits(v, 16);
            let mut o = *i;
            o.x1 = r(i.x1);
            o.x2 = r(i.x2);
            o.x2_dot = r(i.x2_dot);
            o.reference.x1d = r(i.reference.x1d);
            o.reference.x1d_dot = r(i.reference.x1d_dot);
            o.reference.x1d_ddot = r(i.reference.x1d_ddot);
            o
        })
        .collect();
    let rounded = largest_change(rec, &rounded_inputs);
    let k = LINEARITY_SAMPLE.min(rec.inputs.len() - 1);
    let responses = LINEARITY_SIZES
        .iter()
        .map(|&size| {
            let original = changed[k].x2;
            let scale = if original == 0.0 { 1.0 } else { original.abs() };
            changed[k].x2 = original + size * scale;
            let delta = (changed[k].x2 - original).abs();
            let du = largest_change(rec, &changed);
            changed[k].x2 = original;
            Response { size, delta, du }
        })
        .collect();
    Stability {
        unchanged,
        worst_ulp,
        worst_ulp_at,
        rounded,
        responses,
    }
}
