//! The optional settings of the rapier plant, all off by default: rail limits stop the cart,
//! cart friction and pivot damping dissipate energy.

use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::Plant;

const H: f64 = 1e-3;

#[test]
fn rail_limits_stop_the_cart() {
    let settings = RapierSettings {
        rail_limits: Some([-0.5, 0.5]),
        ..RapierSettings::default()
    };
    let mut plant = RapierCartPole::new(ModelParams::default(), CartPoleState::default(), settings);
    plant.set_force(20.0);
    let mut max_x: f64 = 0.0;
    for _ in 0..2000 {
        plant.step(H);
        max_x = max_x.max(plant.cart_position());
    }
    // Without limits 20 N would move the cart about 18 m in 2 s.
    assert!(max_x < 0.5 + 1e-2, "{max_x}");
    assert!(max_x > 0.45, "{max_x}");
}

#[test]
fn cart_friction_slows_a_sliding_cart() {
    let x0 = CartPoleState {
        vc: 1.0,
        ..CartPoleState::default()
    };
    let run = |friction: f64| {
        let settings = RapierSettings {
            cart_friction: friction,
            ..RapierSettings::default()
        };
        let mut plant = RapierCartPole::new(ModelParams::default(), x0, settings);
        for _ in 0..1000 {
            plant.step(H);
        }
        plant.cart_velocity()
    };
    assert!(
        (run(0.0) - 1.0).abs() < 1e-9,
        "no friction: the cart keeps its speed"
    );
    let slowed = run(2.0);
    assert!(slowed < 0.5 && slowed > 0.0, "{slowed}");
}

#[test]
fn joint_damping_dissipates_the_pole_swing() {
    let p = ModelParams::default();
    // Hanging pole (x1 = pi) swinging: a stable oscillation that damping must shrink.
    let x0 = CartPoleState {
        x1: std::f64::consts::PI - 0.3,
        ..CartPoleState::default()
    };
    let energy_after = |damping: f64| {
        let settings = RapierSettings {
            joint_damping: damping,
            ..RapierSettings::default()
        };
        let mut plant = RapierCartPole::new(p, x0, settings);
        for _ in 0..3000 {
            plant.step(H);
        }
        p.energy(&plant.state())
    };
    // Swing energy: above the pole at rest at the bottom.
    let bottom = p.energy(&CartPoleState {
        x1: std::f64::consts::PI,
        ..CartPoleState::default()
    });
    let e0 = p.energy(&x0) - bottom;
    let undamped = energy_after(0.0) - bottom;
    let damped = energy_after(0.05) - bottom;
    assert!((undamped - e0).abs() < 1e-2 * e0, "{undamped} vs {e0}");
    assert!(damped < 0.8 * undamped, "{damped} vs {undamped}");
}
