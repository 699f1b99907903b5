//! The analytic cart-pole (paper eq. 1-3) against the rigid-body mechanics it stands for: a
//! Lagrangian derivation solved numerically, energy, momentum and the upright equilibrium.

use nalgebra::{Matrix2, Vector2};
use prnn_abc::model::{CartPoleState, ModelParams, PoleState};
use prnn_abc::plant::{AnalyticPlant, Plant};

/// Accelerations from the Lagrangian of a cart (mass mc) with a uniform rod (mass m, half-length
/// l, inertia m l^2/3 about its centre), solved as a 2x2 linear system: the mass matrix times
/// (xc'', x1'') equals the generalised forces. `tau` is a torque on the pole in N m.
fn lagrangian_accelerations(p: &ModelParams, x: &CartPoleState, u: f64, tau: f64) -> (f64, f64) {
    let (s, c) = x.x1.sin_cos();
    let (m, l, mt) = (p.m, p.l, p.m_c + p.m);
    // Pole centre at (xc - l sin x1, l cos x1).
    let mass = Matrix2::new(mt, -m * l * c, -m * l * c, m * l * l + m * l * l / 3.0);
    let rhs = Vector2::new(u - m * l * s * x.x2 * x.x2, m * p.g * l * s + tau);
    let acc = mass.lu().solve(&rhs).unwrap();
    (acc[0], acc[1])
}

#[test]
fn paper_equation_matches_lagrangian_mechanics_with_stated_sign_convention() {
    let p = ModelParams::default();
    for &(x1, x2, u) in &[
        (0.0, 0.0, 1.0),
        (0.3, -1.2, 4.0),
        (-1.0, 2.0, -7.0),
        (2.5, 0.4, 3.0),
    ] {
        let x = CartPoleState {
            x1,
            x2,
            xc: 0.0,
            vc: 0.3,
        };
        let (xc_dd, x1_dd) = lagrangian_accelerations(&p, &x, u, 0.0);
        let der = p.derivative(&x, u, 0.0);
        assert!(
            (der.x2 - x1_dd).abs() < 1e-12,
            "x1'': {} vs {}",
            der.x2,
            x1_dd
        );
        assert!(
            (der.vc - xc_dd).abs() < 1e-12,
            "xc'': {} vs {}",
            der.vc,
            xc_dd
        );
    }
    // Positive force on the cart tips the upright pole towards positive angles (top to -x).
    assert!(p.b(PoleState { x1: 0.0, x2: 0.0 }) > 0.0);
}

#[test]
fn disturbance_is_a_pole_torque_that_enters_x2_dot_additively() {
    let p = ModelParams::default();
    let x = CartPoleState {
        x1: 0.4,
        x2: 0.7,
        xc: 0.0,
        vc: 0.0,
    };
    let d = 0.8;
    // The torque that produces d: d times the effective inertia of the pole on a free cart.
    let c = x.x1.cos();
    let tau = d * p.m * p.l * p.l * (4.0 / 3.0 - p.m * c * c / (p.m_c + p.m));
    let (xc_dd, x1_dd) = lagrangian_accelerations(&p, &x, 2.0, tau);
    let der = p.derivative(&x, 2.0, d);
    assert!((der.x2 - x1_dd).abs() < 1e-12);
    assert!((der.vc - xc_dd).abs() < 1e-12);
}

#[test]
fn energy_is_conserved_without_force() {
    let p = ModelParams::default();
    let x0 = CartPoleState {
        x1: 0.3,
        x2: 0.0,
        xc: 0.0,
        vc: 0.2,
    };
    let mut plant = AnalyticPlant::new(p, x0, 4);
    let e0 = p.energy(&x0);
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        plant.step(1e-3);
        worst = worst.max((p.energy(&plant.state) - e0).abs());
    }
    // The pole falls through the bottom and swings: a hard test of the integrator.
    assert!(plant.state.x1.abs() > 1.0);
    assert!(worst < 1e-8 * e0.abs().max(1.0), "energy drift {worst}");
}

#[test]
fn horizontal_momentum_is_conserved_without_force() {
    let p = ModelParams::default();
    let x0 = CartPoleState {
        x1: 0.5,
        x2: -0.3,
        xc: 0.1,
        vc: 0.4,
    };
    let mut plant = AnalyticPlant::new(p, x0, 4);
    let p0 = p.horizontal_momentum(&x0);
    for _ in 0..3000 {
        plant.step(1e-3);
        assert!((p.horizontal_momentum(&plant.state) - p0).abs() < 1e-9);
    }
    // Centre of mass moves uniformly: mt xc - m l sin x1 = p0 t + const.
    let com = |x: &CartPoleState| (p.m_c + p.m) * x.xc - p.m * p.l * x.x1.sin();
    let expected = com(&x0) + p0 * 3.0;
    assert!((com(&plant.state) - expected).abs() < 1e-9);
}

#[test]
fn upright_is_an_equilibrium_and_a_constant_force_accelerates_the_cart() {
    let p = ModelParams::default();
    let mut plant = AnalyticPlant::new(p, CartPoleState::default(), 4);
    for _ in 0..1000 {
        plant.step(1e-3);
    }
    assert_eq!(plant.state, CartPoleState::default());
    assert_eq!(plant.x2_dot(), 0.0);
    // At the upright, u alone gives xc'' = u (4/3) / (4/3 mt - m) from the mass matrix.
    let x = CartPoleState::default();
    let der = p.derivative(&x, 1.0, 0.0);
    let expected = (4.0 / 3.0) / ((4.0 / 3.0) * (p.m_c + p.m) - p.m);
    assert!((der.vc - expected).abs() < 1e-12);
}

#[test]
fn the_fused_derivative_equals_the_separate_terms_to_the_bit() {
    // Dynamics (what the RK4 plant evaluates) against pole_acceleration, A + B u + d and
    // cart_acceleration, which computes the cart's momentum balance on its own, over many states,
    // forces, disturbances and models (a deterministic sweep, no random seed to pass).
    let models = [
        ModelParams::default(),
        ModelParams {
            m_c: 2.5,
            m: 0.3,
            l: 0.9,
            ..ModelParams::default()
        },
    ];
    for p in &models {
        let fused = prnn_abc::model::Dynamics::new(p);
        for i in 0..2000 {
            let k = f64::from(i);
            let x = CartPoleState {
                x1: (k * 0.37).sin() * 3.5,
                x2: (k * 0.11).cos() * 8.0,
                xc: k * 1e-3,
                vc: (k * 0.05).sin(),
            };
            let (u, d) = ((k * 0.7).sin() * 30.0, (k * 0.3).cos() * 2.0);
            let pole = PoleState { x1: x.x1, x2: x.x2 };
            let x2_dot = p.pole_acceleration(pole, u, d);
            let vc_dot = p.cart_acceleration(pole, x2_dot, u);
            let der = fused.derivative(&x, u, d);
            assert_eq!(der.x2.to_bits(), x2_dot.to_bits(), "x2' at {x:?}");
            // The one-division form is A + B u + d (paper eq. 3) to rounding.
            let (a, b) = (p.a(pole), p.b(pole));
            let scale = a.abs() + (b * u).abs() + d.abs();
            assert!(
                (x2_dot - (a + b * u + d)).abs() <= 4.0 * f64::EPSILON * scale,
                "x2' = {x2_dot} against A + B u + d = {} at {x:?}",
                a + b * u + d
            );
            assert_eq!(der.vc.to_bits(), vc_dot.to_bits(), "vc' at {x:?}");
            assert_eq!((der.x1, der.xc), (x.x2, x.vc));
        }
    }
}

#[test]
fn the_laws_a_and_b_together_equal_each_on_its_own_to_the_bit() {
    // a_b_from_theta (one sin_cos, one denominator: what the law evaluates every period) against
    // a_from_theta and b_from_theta over angles around the circle, rates and estimates.
    use prnn_abc::model::{a_b_from_theta, a_from_theta, b_from_theta};
    for i in 0..5000 {
        let k = f64::from(i);
        let x = PoleState {
            x1: (k * 0.37).sin() * 3.5,
            x2: (k * 0.11).cos() * 8.0,
        };
        let theta = prnn_abc::model::Theta::new(
            0.05 + 0.4 * (k * 0.013).sin().abs(),
            0.5 + 4.0 * (k * 0.017).cos().abs(),
            0.2 + 9.0 * (k * 0.019).sin().abs(),
        );
        let (a, b) = a_b_from_theta(&theta, 9.8, x);
        assert_eq!(
            a.to_bits(),
            a_from_theta(&theta, 9.8, x).to_bits(),
            "A at {x:?}"
        );
        assert_eq!(b.to_bits(), b_from_theta(&theta, x).to_bits(), "B at {x:?}");
    }
}

#[test]
fn two_plants_stepped_together_give_each_plants_own_steps_to_the_bit() {
    // AnalyticPlant::step_pair (what the sweep's lockstep runs use) against Plant::step of each
    // plant alone: two models, forces and disturbances that differ, and plants with different
    // substeps (stepped one after the other).
    let other = ModelParams {
        m_c: 2.5,
        m: 0.3,
        l: 0.9,
        ..ModelParams::default()
    };
    for (sa, sb) in [(4, 4), (1, 1), (4, 2)] {
        let x0 = |x1: f64| CartPoleState {
            x1,
            x2: -0.3,
            xc: 0.1,
            vc: 0.0,
        };
        let mut alone = [
            AnalyticPlant::new(ModelParams::default(), x0(0.2), sa),
            AnalyticPlant::new(other, x0(-0.35), sb),
        ];
        let mut together = alone.clone();
        for k in 0..5000 {
            let t = f64::from(k) * 1e-3;
            for (i, plant) in alone.iter_mut().chain(together.iter_mut()).enumerate() {
                let i = i % 2;
                let x = plant.state();
                // A stabilising feedback, so the runs stay in the range of interest.
                let u = -(40.0 * x.x1 + 8.0 * x.x2) + 2.0 * (t * (1.0 + i as f64)).sin();
                plant.set_force(u);
                plant.set_disturbance(0.5 * (3.0 * t).cos() * i as f64);
            }
            for plant in &mut alone {
                plant.step(1e-3);
            }
            let [a, b] = &mut together;
            AnalyticPlant::step_pair(a, b, 1e-3);
            for (p, q) in alone.iter().zip(&together) {
                let (x, y) = (p.state(), q.state());
                for (v, w) in [(x.x1, y.x1), (x.x2, y.x2), (x.xc, y.xc), (x.vc, y.vc)] {
                    assert_eq!(v.to_bits(), w.to_bits(), "substeps {sa}, {sb} at step {k}");
                }
            }
        }
        assert!(
            alone.iter().all(|p| p.state().x1.abs() < 1.0),
            "the runs stayed up"
        );
    }
}
