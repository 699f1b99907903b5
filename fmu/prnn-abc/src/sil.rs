//! One closed loop of the law and the analytic plant that the host and a microcontroller run
//! alike (software and processor in the loop), and the C99 hex-float text of its samples, so that
//! the two trajectories compare to the bit as text. No allocation, no standard library.
//!
//! The firmware (`firmware/`) prints [`Case::Regulation`] and [`Case::Adaptive`] through
//! semihosting; `cargo run -p prnn-abc --example sil` prints the same on the host.

use crate::backstepping::Reference;
use crate::controller::{Controller, ControllerParams};
use crate::model::{CartPoleState, ModelParams};
use crate::plant::AnalyticPlant;
use crate::rls::RlsMode;
use crate::sim::{run_closed_loop, Record};
use core::fmt::{self, Write};

/// The closed loops of the comparison, 5 s at 1 ms with the analytic plant (RK4, 4 substeps)
/// from 0.2 rad.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// `scenarios/regulation-0.2.toml`: the exact model, bounds of ±10 N, the estimator off.
    Regulation,
    /// The default estimator (`rls_mode = 5`, informed) with the controller's model 1.5 times
    /// the plant's (`m_c = 1.5` kg, `m = 0.15` kg, `l = 0.75` m) and a disturbance
    /// `d = 0.1 sin 2t` rad/s^2
    /// on the plant: the estimator and the law's every branch run.
    Adaptive,
}

impl Case {
    /// Both cases, in the order the firmware prints them.
    pub const ALL: [Case; 2] = [Case::Regulation, Case::Adaptive];

    /// The case's name, as the firmware prints it before its samples.
    pub fn name(self) -> &'static str {
        match self {
            Case::Regulation => "regulation-0.2",
            Case::Adaptive => "adaptive",
        }
    }

    /// The case named `name`.
    pub fn from_name(name: &str) -> Option<Case> {
        Case::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Time step in s.
pub const STEP: f64 = 1e-3;
/// Number of steps: 5 s.
pub const STEPS: u64 = 5000;

/// The controller and the plant of `case`.
pub fn setup(case: Case) -> (Controller, AnalyticPlant) {
    let plant_model = ModelParams::default();
    let mut params = ControllerParams {
        u_min: -10.0,
        u_max: 10.0,
        ..ControllerParams::default()
    };
    match case {
        Case::Regulation => params.rls.mode = RlsMode::Off,
        Case::Adaptive => {
            params.model = ModelParams {
                m_c: 1.5,
                m: 0.15,
                l: 0.75,
                ..plant_model
            };
        }
    }
    let controller = Controller::new(params).expect("the cases' parameters are valid");
    let state = CartPoleState {
        x1: 0.2,
        ..CartPoleState::default()
    };
    (controller, AnalyticPlant::new(plant_model, state, 4))
}

/// The disturbance of `case` at `t` s, in rad/s^2.
pub fn disturbance(case: Case, t: f64) -> f64 {
    match case {
        Case::Regulation => 0.0,
        Case::Adaptive => 0.1 * crate::math::sin(2.0 * t),
    }
}

/// Runs `case` and hands every sample (5001 of them, `t = 0` to 5 s) to `observe`.
pub fn run(case: Case, observe: impl FnMut(&Record)) {
    let (mut controller, mut plant) = setup(case);
    run_closed_loop(
        &mut controller,
        &mut plant,
        STEP,
        STEPS,
        |_| Reference::default(),
        |t| disturbance(case, t),
        observe,
    );
}

/// The columns of a sample line, after the time.
pub const COLUMNS: [&str; 15] = [
    "u",
    "u_prnn",
    "u_qp",
    "phi",
    "S1",
    "S2",
    "V",
    "theta1_hat",
    "theta2_hat",
    "theta3_hat",
    "d_hat",
    "plant.x1",
    "plant.x2",
    "plant.xc",
    "plant.vc",
];

/// Writes a sample as one line: `t` and [`COLUMNS`], each as [`HexFloat`], separated by spaces,
/// ended by a newline.
pub fn write_record(out: &mut impl Write, r: &Record) -> fmt::Result {
    let o = &r.outputs;
    let values = [
        r.t, o.u, o.u_prnn, o.u_qp, o.phi, o.terms.s1, o.terms.s2, o.terms.v, o.theta[0],
        o.theta[1], o.theta[2], o.d_hat, r.state.x1, r.state.x2, r.state.xc, r.state.vc,
    ];
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.write_char(' ')?;
        }
        write!(out, "{}", HexFloat(*v))?;
    }
    out.write_char('\n')
}

/// A line of text in a fixed buffer (no allocation), for [`write_record`] on a target without
/// an allocator: write into it with `core::fmt::Write`, send [`Line::as_bytes`], then
/// [`Line::clear`]. Writing past its [`Line::CAPACITY`] bytes fails with `fmt::Error`.
#[derive(Debug, Clone)]
pub struct Line {
    buf: [u8; Line::CAPACITY],
    len: usize,
}

impl Line {
    /// The buffer's size in bytes: a sample line is at most 16 values of 24 characters.
    pub const CAPACITY: usize = 512;

    /// An empty line.
    pub const fn new() -> Line {
        Line {
            buf: [0; Line::CAPACITY],
            len: 0,
        }
    }

    /// The text written so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// Empties the line.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

impl Default for Line {
    fn default() -> Self {
        Line::new()
    }
}

impl Write for Line {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        self.buf
            .get_mut(self.len..end)
            .ok_or(fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// An `f64` shown as C99's `%a` shows it (glibc's form): `-0x1.8p+1`, `0x0p+0`, subnormals as
/// `0x0.0000000000001p-1022`, and `inf`, `-inf`, `nan`. Python's `float.fromhex` reads it back
/// exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexFloat(pub f64);

impl fmt::Display for HexFloat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let bits = x.to_bits();
        let sign = if bits >> 63 == 1 { "-" } else { "" };
        if x.is_nan() {
            return f.write_str(if sign.is_empty() { "nan" } else { "-nan" });
        }
        if x.is_infinite() {
            return write!(f, "{sign}inf");
        }
        let exponent = ((bits >> 52) & 0x7ff) as i32;
        let mut mantissa = bits & ((1u64 << 52) - 1);
        let (lead, exp) = match exponent {
            0 if mantissa == 0 => (0, 0),
            0 => (0, -1022),
            e => (1, e - 1023),
        };
        write!(f, "{sign}0x{lead}")?;
        if mantissa != 0 {
            let mut digits: usize = 13;
            while mantissa & 0xf == 0 {
                mantissa >>= 4;
                digits -= 1;
            }
            write!(f, ".{mantissa:0digits$x}")?;
        }
        write!(f, "p{exp:+}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(x: f64) -> Line {
        let mut t = Line::new();
        write!(t, "{}", HexFloat(x)).unwrap();
        t
    }

    /// The text equals what glibc's printf("%a") prints for the same values (copied from its
    /// output, a fixed external expectation).
    #[test]
    fn hex_floats_look_like_c99_percent_a() {
        let cases: [(f64, &str); 9] = [
            (0.0, "0x0p+0"),
            (-0.0, "-0x0p+0"),
            (1.0, "0x1p+0"),
            (-3.0, "-0x1.8p+1"),
            (0.1, "0x1.999999999999ap-4"),
            (1e-3, "0x1.0624dd2f1a9fcp-10"),
            (f64::from_bits(1), "0x0.0000000000001p-1022"),
            (f64::MAX, "0x1.fffffffffffffp+1023"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (x, want) in cases {
            let t = hex(x);
            assert_eq!(core::str::from_utf8(t.as_bytes()).unwrap(), want, "{x:e}");
        }
    }

    /// A line refuses what does not fit and keeps what did.
    #[test]
    fn a_line_refuses_to_overflow() {
        let mut line = Line::new();
        for _ in 0..Line::CAPACITY - 2 {
            line.write_char('x').unwrap();
        }
        assert!(line.write_str("abc").is_err());
        assert_eq!(line.as_bytes().len(), Line::CAPACITY - 2);
        line.clear();
        assert!(line.as_bytes().is_empty());
    }
}
