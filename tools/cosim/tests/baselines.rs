//! The baseline controllers: the linear machinery against independent computations, every
//! baseline on the regulation scenarios, and the MPC's bound and optimality.

use nalgebra::{Matrix2, Vector2};
use prnn_abc::model::ModelParams;
use prnn_cosim::controllers::{BaselineSettings, ControllerKind, Mpc, MpcSettings};
use prnn_cosim::evaluate::evaluate;
use prnn_cosim::linear::{dare, finite_horizon_gain, PoleLinearisation, Weights};
use prnn_cosim::scenario::{PlantKind, Scenario};
use std::path::PathBuf;

fn scenario(file: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(file);
    Scenario::load(&path).unwrap()
}

#[test]
fn linearisation_matches_a_finite_difference_of_the_model() {
    let p = ModelParams::default();
    let lin = PoleLinearisation::of(&p);
    let eps = 1e-6;
    let pole = |x1: f64| prnn_abc::PoleState { x1, x2: 0.0 };
    let a_fd = (p.a(pole(eps)) - p.a(pole(-eps))) / (2.0 * eps);
    assert!((lin.a - a_fd).abs() < 1e-6 * a_fd, "{} vs {a_fd}", lin.a);
    assert!((lin.b - p.b(pole(0.0))).abs() < 1e-12);
}

#[test]
fn zoh_discretisation_matches_a_fine_integration() {
    let lin = PoleLinearisation::of(&ModelParams::default());
    let h = 0.02;
    let d = lin.discretise(h);
    // Integrate z'' = a z + b u with RK4 at 1 us from a state and a held force.
    let (z0, u) = (Vector2::new(0.3, -0.7), 2.5);
    let f = |z: Vector2<f64>| Vector2::new(z[1], lin.a * z[0] + lin.b * u);
    let mut z = z0;
    let dt = 1e-6;
    for _ in 0..(h / dt).round() as usize {
        let k1 = f(z);
        let k2 = f(z + k1 * (dt / 2.0));
        let k3 = f(z + k2 * (dt / 2.0));
        let k4 = f(z + k3 * dt);
        z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
    }
    let exact = d.ad * z0 + d.bd * u;
    assert!((exact - z).norm() < 1e-10, "{exact} vs {z}");
}

#[test]
fn lqr_gain_solves_the_riccati_equation_and_stabilises() {
    let lin = PoleLinearisation::of(&ModelParams::default());
    let w = Weights::default();
    for h in [1e-3, 1e-2] {
        let d = lin.discretise(h);
        let (p, k) = dare(&d, &w);
        // The DARE evaluated term by term.
        let btpb = (d.bd.transpose() * p * d.bd)[0];
        let atpb = d.ad.transpose() * p * d.bd;
        let residual =
            w.q() + d.ad.transpose() * p * d.ad - atpb * atpb.transpose() / (w.r + btpb) - p;
        assert!(residual.norm() < 1e-8 * p.norm(), "h = {h}: {residual}");
        let closed: Matrix2<f64> = d.ad - d.bd * k;
        let eig = closed.complex_eigenvalues();
        for e in eig.iter() {
            assert!(e.norm() < 1.0, "h = {h}: eigenvalue {e}");
            // As fast as backstepping with c1 = c2 = 5: continuous poles faster than -3 1/s.
            let s = e.ln() / h;
            assert!(s.re < -3.0, "h = {h}: continuous pole {s}");
        }
    }
}

#[test]
fn lqr_gain_matches_scipy() {
    // scipy.linalg.solve_discrete_are for the same model, expm discretisation at 1 ms and
    // weights: an independent implementation.
    let lin = PoleLinearisation::of(&ModelParams::default());
    let (_, k) = dare(&lin.discretise(1e-3), &Weights::default());
    let scipy = [110.197_414_57, 15.752_356_98];
    for i in 0..2 {
        assert!(
            (k[i] - scipy[i]).abs() < 1e-6 * scipy[i],
            "{k} vs {scipy:?}"
        );
    }
}

#[test]
fn every_baseline_balances_the_regulation_scenarios_on_the_analytic_plant() {
    for (file, bound) in [
        ("regulation-0.2.toml", 10.0),
        ("regulation-0.5.toml", 10.0),
        ("regulation-1.0.toml", 30.0),
    ] {
        let sc = scenario(file);
        for kind in [
            ControllerKind::ExactQp,
            ControllerKind::SaturatedBackstepping,
            ControllerKind::Lqr,
            ControllerKind::Mpc,
        ] {
            let mut max_raw: f64 = 0.0;
            let o = evaluate(kind, None, &sc, PlantKind::Analytic, false, &mut |s| {
                max_raw = max_raw.max(s.command.u_raw.abs())
            })
            .unwrap();
            let name = kind.name();
            assert!(!o.fell, "{file} {name}: {o:?}");
            assert!(o.balance_time < 3.0, "{file} {name}: {o:?}");
            assert!(o.rms_error_after_5s.is_nan() || o.rms_error_after_5s < 1e-3);
            assert!(o.max_abs_u <= bound, "{file} {name}: {o:?}");
            if kind == ControllerKind::Mpc {
                // A hard constraint: even the raw command stays within the bound.
                assert_eq!(o.time_outside_bound, 0.0, "{file} mpc: {o:?}");
                assert!(max_raw <= bound + 1e-6, "{file} mpc: {max_raw}");
            }
        }
    }
}

fn settings(bound: f64) -> BaselineSettings {
    let mut sc = scenario("regulation-0.5.toml");
    sc.controller.insert(
        "u_min".into(),
        prnn_cosim::scenario::StartValue::Real(-bound),
    );
    sc.controller.insert(
        "u_max".into(),
        prnn_cosim::scenario::StartValue::Real(bound),
    );
    BaselineSettings::of(&sc).unwrap()
}

/// The MPC's cost of moves `v` from `z0`, by simulating the prediction model step by step.
fn rollout_cost(mpc: &Mpc, m: &MpcSettings, z0: Vector2<f64>, v: &[f64]) -> f64 {
    let d = mpc.prediction();
    let (p_terminal, _) = dare(d, &m.weights);
    let q = m.weights.q();
    let mut z = z0;
    let mut cost = 0.0;
    for &vk in v {
        cost += (z.transpose() * q * z)[0] + m.weights.r * vk * vk;
        z = d.ad * z + d.bd * vk;
    }
    cost + (z.transpose() * p_terminal * z)[0]
}

#[test]
fn unconstrained_mpc_first_move_is_the_finite_horizon_lqr_gain() {
    let m = MpcSettings::default();
    let mut mpc = Mpc::new(settings(1e6), m).unwrap();
    let d = *mpc.prediction();
    let (p_terminal, k_inf) = dare(&d, &m.weights);
    let k = finite_horizon_gain(&d, &m.weights, &p_terminal, m.horizon);
    // With the DARE solution as terminal weight the finite-horizon gain is the stationary one.
    assert!((k - k_inf).norm() < 1e-9 * k_inf.norm());
    for z0 in [
        Vector2::new(0.01, 0.0),
        Vector2::new(-0.02, 0.1),
        Vector2::new(0.005, -0.05),
    ] {
        let v = mpc.solve(z0, 0.0).unwrap();
        let expected = -(k * z0)[0];
        assert!(
            (v[0] - expected).abs() < 1e-6 * expected.abs().max(1.0),
            "{z0}: {} vs {expected}",
            v[0]
        );
    }
}

#[test]
fn constrained_mpc_respects_the_bound_and_meets_the_kkt_conditions() {
    let m = MpcSettings::default();
    let bound = 10.0;
    let mut mpc = Mpc::new(settings(bound), m).unwrap();
    for (z0, u_ff) in [
        (Vector2::new(0.5, 0.0), 0.0),
        (Vector2::new(-0.3, 1.0), 0.0),
        (Vector2::new(0.2, 0.5), 3.0),
    ] {
        let v = mpc.solve(z0, u_ff).unwrap();
        let (lo, hi) = (-bound - u_ff, bound - u_ff);
        assert!(v.iter().all(|&x| x >= lo - 1e-7 && x <= hi + 1e-7), "{v:?}");
        assert!(
            (v[0] - lo).abs() < 1e-5 || (v[0] - hi).abs() < 1e-5,
            "{z0}: the first move {} should lie on the bound",
            v[0]
        );
        // KKT from the gradient of the rolled-out cost (central differences).
        let cost = |v: &[f64]| rollout_cost(&mpc, &m, z0, v);
        let j0 = cost(&v);
        let scale = j0.abs().max(1.0);
        for i in 0..v.len() {
            let eps = 1e-5;
            let mut plus = v.clone();
            let mut minus = v.clone();
            plus[i] += eps;
            minus[i] -= eps;
            let g = (cost(&plus) - cost(&minus)) / (2.0 * eps);
            let tol = 1e-4 * scale;
            if v[i] > hi - 1e-5 {
                assert!(g <= tol, "{z0} move {i} on the upper bound: gradient {g}");
            } else if v[i] < lo + 1e-5 {
                assert!(g >= -tol, "{z0} move {i} on the lower bound: gradient {g}");
            } else {
                assert!(
                    g.abs() <= tol,
                    "{z0} free move {i} = {}: gradient {g}, cost {j0}, moves {v:?}",
                    v[i]
                );
            }
        }
        // No feasible random perturbation does better.
        let mut seed = 0x9e3779b97f4a7c15u64;
        for _ in 0..2000 {
            let w: Vec<f64> = v
                .iter()
                .map(|&x| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let r = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    (x + r).clamp(lo, hi)
                })
                .collect();
            assert!(cost(&w) >= j0 - 1e-7 * scale);
        }
    }
}
