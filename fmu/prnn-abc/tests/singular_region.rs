//! Near and beyond |x1| = pi/2 the input gain B goes to 0 (and changes sign); huge rates and
//! references push every term towards overflow. Whatever the finite inputs and the estimator
//! mode, the outputs stay finite and the applied force within its bounds.

use prnn_abc::backstepping::Reference;
use prnn_abc::rls::RlsMode;
use prnn_abc::{Controller, ControllerParams, Inputs};
use std::f64::consts::FRAC_PI_2;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A value of random sign and magnitude 10^[-3, 308], or a special one.
    fn extreme(&mut self) -> f64 {
        let sign = if self.next() < 0.5 { -1.0 } else { 1.0 };
        match (self.next() * 10.0) as u32 {
            0 => sign * f64::MAX,
            1 => 0.0,
            2 => sign * FRAC_PI_2,
            3 => sign * (FRAC_PI_2 + (self.next() - 0.5) * 1e-9),
            _ => sign * 10f64.powf(self.next() * 311.0 - 3.0),
        }
    }
}

fn check(c: &Controller, inputs: &Inputs) {
    let o = c.outputs(inputs);
    let p = &c.params;
    for (name, v) in [
        ("u", o.u),
        ("u_prnn", o.u_prnn),
        ("u_qp", o.u_qp),
        ("phi", o.phi),
        ("S1", o.terms.s1),
        ("S2", o.terms.s2),
        ("V", o.terms.v),
        ("theta1", o.theta[0]),
        ("theta2", o.theta[1]),
        ("theta3", o.theta[2]),
    ] {
        assert!(v.is_finite(), "{name} = {v} for {inputs:?}");
    }
    assert!(
        (p.u_min..=p.u_max).contains(&o.u),
        "u = {} for {inputs:?}",
        o.u
    );
    assert!((p.u_min..=p.u_max).contains(&o.u_qp));
}

#[test]
fn outputs_stay_finite_and_force_bounded_for_any_finite_inputs() {
    let mut rng = Rng(7);
    for mode in [
        RlsMode::Off,
        RlsMode::Paper,
        RlsMode::Robust,
        RlsMode::Disturbance,
        RlsMode::DisturbanceOnly,
        RlsMode::Informed,
    ] {
        for _ in 0..200 {
            let mut params = ControllerParams::default();
            params.rls.mode = mode;
            params.prnn_rate = 10f64.powf(rng.next() * 12.0);
            params.r = 10f64.powf(rng.next() * 24.0 - 12.0);
            let mut c = Controller::new(params).unwrap();
            let mut inputs = Inputs::default();
            c.initialize(&inputs);
            for _ in 0..20 {
                inputs = Inputs {
                    x1: rng.extreme(),
                    x2: rng.extreme(),
                    x2_dot: rng.extreme(),
                    reference: Reference {
                        x1d: rng.extreme(),
                        x1d_dot: rng.extreme(),
                        x1d_ddot: rng.extreme(),
                    },
                };
                check(&c, &inputs);
                let h = 10f64.powf(rng.next() * 20.0 - 15.0);
                c.step(&inputs, h);
                check(&c, &inputs);
            }
        }
    }
}

#[test]
fn force_fades_as_the_pole_reaches_horizontal_and_reverses_beyond() {
    let mut params = ControllerParams::default();
    params.rls.mode = RlsMode::Off;
    let c = Controller::new(params).unwrap();
    let u_at = |x1: f64| {
        let inputs = Inputs {
            x1,
            ..Inputs::default()
        };
        c.outputs(&inputs).u_qp
    };
    // Leaning towards -x (x1 > 0) the law pushes towards -x, saturated, until B -> 0 near pi/2,
    // where the cart has no authority and the QP's cost R u^2 wins: u -> 0.
    assert_eq!(u_at(1.0), -10.0);
    let near = u_at(FRAC_PI_2 - 1e-9);
    assert!(near.abs() < 1e-3, "{near}");
    assert!(u_at(FRAC_PI_2).abs() < 1e-6);
    // Beyond horizontal B < 0: the sign of the force reverses.
    assert!(u_at(2.0) > 0.0);
}
