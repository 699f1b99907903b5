//! The rapier cart-pole against a fine RK4 of the analytic model (the paper's eq. 1 and the cart
//! equation from the horizontal momentum) with the same held force. Rapier integrates like
//! symplectic Euler with `substeps` solver substeps per step, so at dt = 1 ms with 4 substeps an
//! angle error of about 1e-3 rad over 2 s of free fall is expected, shrinking about in proportion
//! to the substep length.

use plant_rapier::agreement::{closed_loop, open_loop, OpenLoopForce};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::Plant;

const H: f64 = 1e-3;

fn settings(substeps: usize) -> RapierSettings {
    RapierSettings {
        substeps,
        ..RapierSettings::default()
    }
}

#[test]
fn rapier_pole_matches_analytic_free_fall() {
    let a = open_loop(
        ModelParams::default(),
        settings(4),
        0.1,
        OpenLoopForce::FreeFall,
        H,
        2.0,
    );
    println!("{a:?}");
    assert!(a.max_angle_error <= 2e-3, "{a:?}");
    assert!(a.max_cart_error <= 5e-4, "{a:?}");
}

#[test]
fn rapier_pole_matches_analytic_under_a_sine_force() {
    let force = OpenLoopForce::Sine {
        amplitude: 2.0,
        omega: 5.0,
    };
    let a = open_loop(ModelParams::default(), settings(4), 0.1, force, H, 2.0);
    println!("{a:?}");
    assert!(a.max_angle_error <= 2e-3, "{a:?}");
    assert!(a.max_cart_error <= 5e-4, "{a:?}");
}

#[test]
fn rapier_closed_loop_matches_analytic_closed_loop() {
    let a = closed_loop(ModelParams::default(), settings(4), 0.1, H, 10.0);
    println!("{a:?}");
    assert!(a.max_angle_error <= 1e-4, "{a:?}");
}

#[test]
fn error_shrinks_about_first_order_as_substeps_grow() {
    let errors: Vec<f64> = [4, 8, 16, 32]
        .iter()
        .map(|&n| {
            open_loop(
                ModelParams::default(),
                settings(n),
                0.1,
                OpenLoopForce::FreeFall,
                H,
                2.0,
            )
            .max_angle_error
        })
        .collect();
    println!("{errors:?}");
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        // First order: doubling the substeps halves the error (ratio 2); allow 1.5 to 3.
        assert!((1.5..3.0).contains(&ratio), "ratio {ratio} in {errors:?}");
    }
}

#[test]
fn upright_at_rest_stays_at_rest_and_angle_unwraps_past_pi() {
    let p = ModelParams::default();
    let mut rest = RapierCartPole::new(p, CartPoleState::default(), RapierSettings::default());
    for _ in 0..1000 {
        rest.step(H);
    }
    assert!(rest.x1().abs() < 1e-12 && rest.cart_position().abs() < 1e-12);
    // A fast spin passes pi several times; the angle keeps growing.
    let spin = CartPoleState {
        x2: 20.0,
        ..CartPoleState::default()
    };
    let mut plant = RapierCartPole::new(p, spin, RapierSettings::default());
    for _ in 0..2000 {
        plant.step(H);
    }
    assert!(plant.x1() > 4.0 * std::f64::consts::PI, "{}", plant.x1());
}

#[test]
fn disturbance_enters_the_angular_acceleration_like_the_analytic_model() {
    let p = ModelParams::default();
    let x0 = CartPoleState {
        x1: 0.3,
        ..CartPoleState::default()
    };
    let mut with_d = RapierCartPole::new(p, x0, settings(16));
    let mut without = RapierCartPole::new(p, x0, settings(16));
    with_d.set_disturbance(2.0);
    with_d.step(H);
    without.step(H);
    let delta = with_d.x2_dot() - without.x2_dot();
    assert!((delta - 2.0).abs() < 1e-2, "{delta}");
    // A torque leaves the horizontal momentum of cart and pole unchanged.
    let momentum = |pl: &RapierCartPole| p.horizontal_momentum(&pl.state());
    assert!((momentum(&with_d) - momentum(&without)).abs() < 1e-9);
}
