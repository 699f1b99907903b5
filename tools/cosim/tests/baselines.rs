//! The baseline controllers: the linear machinery against independent computations, every
//! baseline on the regulation scenarios, and the MPC's bound and optimality.

use nalgebra::{Matrix2, Vector2};
use prnn_abc::model::ModelParams;
use prnn_abc::plant::Plant;
use prnn_cosim::baselines::linear::{dare, PoleLinearisation, Weights};
use prnn_cosim::baselines::{
    Adaptation, BaselineSettings, Command, ControlLaw, ControllerKind, Knowledge, Lqr, LqrAdaptive,
    Measurement, Mpc, MpcPath, MpcSettings,
};
use prnn_cosim::master::evaluate::evaluate;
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
            ControllerKind::LqrAdaptive,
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

/// The MPC's predicted moves and cost for the perturbations `c` from `z0`, by simulating the
/// prediction model step by step with `v_k = -K z_k + c_(block of k)` (the cost with the DARE
/// solution as terminal weight).
fn rollout(mpc: &Mpc, w: &Weights, z0: Vector2<f64>, c: &[f64]) -> (Vec<f64>, f64) {
    let d = mpc.prediction();
    let (p_terminal, _) = dare(d, w);
    let k = mpc.gain();
    let q = w.q();
    let mut z = z0;
    let (mut moves, mut cost) = (Vec::new(), 0.0);
    for (j, &len) in mpc.blocks().iter().enumerate() {
        for _ in 0..len {
            let v = -(k * z)[0] + c[j];
            cost += (z.transpose() * q * z)[0] + w.r * v * v;
            moves.push(v);
            z = d.ad * z + d.bd * v;
        }
    }
    (moves, cost + (z.transpose() * p_terminal * z)[0])
}

#[test]
fn mpc_predicts_at_the_control_period_over_half_a_second() {
    let mpc = Mpc::new(settings(10.0), MpcSettings::default(), 1e-3, false).unwrap();
    assert_eq!(mpc.prediction().h, 1e-3);
    assert_eq!(mpc.blocks().iter().sum::<usize>(), 500);
    assert_eq!(mpc.blocks(), &[1, 2, 4, 8, 16, 32, 64, 128, 245]);
}

#[test]
fn unconstrained_mpc_first_move_is_the_lqr_gain() {
    // scipy.linalg.solve_discrete_are at 1 ms (as in lqr_gain_matches_scipy): an independent
    // gain, to 11 digits.
    let scipy = [110.197_414_57, 15.752_356_98];
    for bound in [1e6, 10.0] {
        let mut mpc = Mpc::new(settings(bound), MpcSettings::default(), 1e-3, false).unwrap();
        for z0 in [
            Vector2::new(0.01, 0.0),
            Vector2::new(-0.02, 0.1),
            Vector2::new(0.005, -0.05),
        ] {
            let sol = mpc.solve(z0, 0.0).unwrap();
            let expected = -(scipy[0] * z0[0] + scipy[1] * z0[1]);
            assert_eq!(sol.path, MpcPath::Unconstrained, "{bound} {z0}");
            assert!(
                (sol.first_move - expected).abs() <= 1e-9 * expected.abs(),
                "{z0}: {} vs {expected}",
                sol.first_move
            );
        }
    }
}

#[test]
fn the_cost_of_the_closed_loop_form_is_the_lqr_cost_plus_the_perturbations() {
    // Rossiter's identity, on which the MPC's diagonal QP rests, against a rollout.
    let w = Weights::default();
    let mpc = Mpc::new(settings(10.0), MpcSettings::default(), 1e-3, false).unwrap();
    let d = *mpc.prediction();
    let (p, _) = dare(&d, &w);
    let weight = w.r + (d.bd.transpose() * p * d.bd)[0];
    let z0 = Vector2::new(0.3, -0.4);
    for c in [
        vec![0.0; 9],
        vec![1.0, -2.0, 0.5, 0.0, 3.0, -1.0, 0.25, 0.1, -0.05],
    ] {
        let (_, cost) = rollout(&mpc, &w, z0, &c);
        let identity = (z0.transpose() * p * z0)[0]
            + weight
                * mpc
                    .blocks()
                    .iter()
                    .zip(&c)
                    .map(|(&l, c)| l as f64 * c * c)
                    .sum::<f64>();
        assert!(
            (cost - identity).abs() < 1e-9 * identity,
            "{cost} vs {identity}"
        );
    }
}

#[test]
fn constrained_mpc_holds_the_bound_over_the_horizon_and_is_optimal() {
    let w = Weights::default();
    let bound = 10.0;
    let mut mpc = Mpc::new(settings(bound), MpcSettings::default(), 1e-3, false).unwrap();
    let checked = mpc.checked_steps().to_vec();
    for (z0, u_ff) in [
        (Vector2::new(0.5, 0.0), 0.0),
        (Vector2::new(-0.3, 1.0), 0.0),
        (Vector2::new(0.2, 0.5), 3.0),
    ] {
        let sol = mpc.solve(z0, u_ff).unwrap();
        assert_eq!(sol.path, MpcPath::Solved, "{z0}");
        let (lo, hi) = (-bound - u_ff, bound - u_ff);
        let feasible = |c: &[f64], tol: f64| {
            let (v, _) = rollout(&mpc, &w, z0, c);
            checked
                .iter()
                .all(|&k| v[k] >= lo - tol && v[k] <= hi + tol)
        };
        assert!(feasible(&sol.c, 1e-6), "{z0}: {:?}", sol.c);
        let (v, cost) = rollout(&mpc, &w, z0, &sol.c);
        assert!((v[0] - sol.first_move).abs() < 1e-9 * bound);
        // The unconstrained LQR's prediction leaves the bound, and the MPC's first move differs
        // from the clipped LQR move.
        let (lqr, _) = rollout(&mpc, &w, z0, &[0.0; 9]);
        assert!(checked.iter().any(|&k| lqr[k] < lo || lqr[k] > hi), "{z0}");
        // No feasible perturbation of the solution does better: every coordinate and every pair
        // of coordinates moved by +-1e-3 .. +-1 N.
        let mut tried = 0;
        let n = sol.c.len();
        for i in 0..n {
            for j in i..n {
                for delta in [1e-3, 1e-2, 0.1, 1.0] {
                    for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                        let mut c = sol.c.clone();
                        c[i] += si * delta;
                        if j != i {
                            c[j] += sj * delta;
                        }
                        if feasible(&c, 0.0) {
                            tried += 1;
                            assert!(
                                rollout(&mpc, &w, z0, &c).1 >= cost - 1e-9 * cost,
                                "{z0}: {c:?}"
                            );
                        }
                    }
                }
            }
        }
        assert!(tried >= 4, "{z0}: only {tried} feasible perturbations");
    }
}

#[test]
fn the_disturbance_observer_removes_the_offset_of_every_baseline() {
    // step-disturbance: d = 2 rad/s^2 from 2 s, exact model. Without the estimate the fixed-model
    // baselines keep an offset; with it the error goes to zero.
    let sc = scenario("step-disturbance.toml");
    for (plain, dob) in [
        (ControllerKind::ExactQp, ControllerKind::ExactQpDob),
        (ControllerKind::Lqr, ControllerKind::LqrDob),
        (ControllerKind::Mpc, ControllerKind::MpcDob),
    ] {
        let mut last = (0.0, 0.0);
        let a = evaluate(plain, None, &sc, PlantKind::Analytic, false, &mut |s| {
            last.0 = s.state.x1 - s.reference.x1d
        })
        .unwrap();
        let b = evaluate(dob, None, &sc, PlantKind::Analytic, false, &mut |s| {
            last.1 = s.state.x1 - s.reference.x1d
        })
        .unwrap();
        assert!(!a.fell && !b.fell);
        assert!(last.0.abs() > 1e-3, "{plain}: final error {}", last.0);
        // The QP's R > 0 scales the force by T B^2 / (T B^2 + R), so exact-qp-dob keeps a small
        // offset; the linear laws cancel the estimate fully.
        let tolerance = if dob == ControllerKind::ExactQpDob {
            0.25 * last.0.abs()
        } else {
            1e-5
        };
        assert!(
            last.1.abs() < tolerance,
            "{dob}: final error {} ({plain}: {})",
            last.1,
            last.0
        );
        assert!(
            b.rms_error_after_5s < 0.25 * a.rms_error_after_5s,
            "{plain} {a:?} {dob} {b:?}"
        );
    }
}

/// One run of `law` on `scenario`'s analytic plant, as [`evaluate`] runs it (no sensor): the
/// command at every communication point, with `after` called after every advance.
fn drive<L: ControlLaw>(
    law: &mut L,
    sc: &Scenario,
    after: &mut dyn FnMut(&L, f64),
) -> Vec<Command> {
    let mut plant = prnn_cosim::master::run::analytic_plant(sc);
    let h = sc.step_size;
    let mut commands = Vec::new();
    for k in 0..=sc.steps() {
        let t = k as f64 * h;
        let m = Measurement {
            t,
            state: plant.state(),
            x2_dot: 0.0,
            reference: sc.reference.at(t),
        };
        let c = law.control(&m).unwrap();
        commands.push(c);
        if k == sc.steps() {
            break;
        }
        plant.set_force(c.u);
        plant.set_disturbance(sc.disturbance.at(t));
        law.applied(c.u);
        plant.step(h);
        law.advance(t, h).unwrap();
        after(law, t + h);
    }
    commands
}

/// `scenario(file)` with the controller's model `m_c`, `m`, `l` (the plant keeps its own, the
/// defaults 1 kg, 0.1 kg, 0.5 m), as the sweeps set them with `model_error_*`.
fn with_model(file: &str, m_c: f64, m: f64, l: f64) -> Scenario {
    let mut sc = scenario(file);
    for (k, v) in [("m_c", m_c), ("m", m), ("l", l)] {
        sc.controller
            .insert(k.into(), prnn_cosim::scenario::StartValue::Real(v));
    }
    sc
}

fn bits(c: &[Command]) -> Vec<(u64, u64)> {
    c.iter()
        .map(|c| (c.u.to_bits(), c.u_raw.to_bits()))
        .collect()
}

#[test]
fn lqr_adaptive_is_a_parameter_adaptation_controller_with_d_hat() {
    let kind: ControllerKind = "lqr-adaptive".parse().unwrap();
    assert_eq!(kind, ControllerKind::LqrAdaptive);
    assert_eq!(kind.knowledge(), Knowledge::ParameterAdaptation);
    assert!(kind.estimates_disturbance());
    assert_eq!(kind.rls_mode(), None);
    assert_eq!(ControllerKind::ALL.last(), Some(&kind));
}

#[test]
fn lqr_adaptive_with_its_estimates_frozen_is_lqr_dob_to_the_bit() {
    // A step disturbance on a model with l 40 % long: d-hat works, and theta-hat would move.
    let sc = with_model("step-disturbance.toml", 1.0, 0.1, 0.7);
    let s = BaselineSettings::of(&sc).unwrap();
    let (w, h) = (sc.lqr_weights, sc.step_size);
    let mut frozen = LqrAdaptive::new(s, w, h, Adaptation::Frozen);
    let a = drive(&mut frozen, &sc, &mut |_, _| {});
    let b = drive(&mut Lqr::new(s, w, h, true), &sc, &mut |_, _| {});
    assert_eq!(a.len(), b.len());
    assert!(a.iter().any(|c| c.u != a[0].u), "the force never changed");
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(frozen.designs(), 1);
    assert_eq!(frozen.theta(), s.model.theta());
    // Through the master: before the estimator has data (the first two points) lqr-adaptive's
    // commands are lqr-dob's, and after it they are the informed law's.
    let mut through = [Vec::new(), Vec::new()];
    for (i, kind) in [ControllerKind::LqrAdaptive, ControllerKind::LqrDob]
        .into_iter()
        .enumerate()
    {
        evaluate(kind, None, &sc, PlantKind::Analytic, false, &mut |x| {
            through[i].push(x.command)
        })
        .unwrap();
    }
    assert_eq!(bits(&through[0][..2]), bits(&through[1][..2]));
    assert_eq!(bits(&through[1]), bits(&b));
    let mut informed = LqrAdaptive::new(s, w, h, Adaptation::Informed);
    assert_eq!(
        bits(&through[0]),
        bits(&drive(&mut informed, &sc, &mut |_, _| {}))
    );
    assert_ne!(bits(&through[0]), bits(&b));
    // The exact model without a disturbance: the informed estimates stay within the redesign
    // threshold, so the law keeps lqr-dob's design; only d-hat (the informed mode's, which moves
    // with the identification filter's) differs, by little.
    let sc = scenario("regulation-0.2.toml");
    let s = BaselineSettings::of(&sc).unwrap();
    let mut law = LqrAdaptive::new(s, w, h, Adaptation::Informed);
    let a = drive(&mut law, &sc, &mut |_, _| {});
    let b = drive(&mut Lqr::new(s, w, h, true), &sc, &mut |_, _| {});
    assert_eq!(law.designs(), 1);
    assert_eq!(law.gain(), Lqr::new(s, w, h, true).gain());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.u - y.u).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "{worst} N");
}

#[test]
fn lqr_adaptive_identifies_the_model_and_its_gain_approaches_the_true_design() {
    // adaptation.toml (sine reference, d = 0.1 sin 2t, 4 N) with the controller's l 40 % long.
    let sc = with_model("adaptation.toml", 1.0, 0.1, 0.7);
    let s = BaselineSettings::of(&sc).unwrap();
    let (w, h) = (sc.lqr_weights, sc.step_size);
    let truth = sc.plant.params.model();
    assert_eq!(truth, ModelParams::default());
    // The LQR designed on the true model, as lqr on the exact model would have it.
    let k_true = dare(&PoleLinearisation::of(&truth).discretise(h), &w).1;
    let mut law = LqrAdaptive::new(s, w, h, Adaptation::Informed);
    let k_start = law.gain();
    let theta_start = law.theta();
    drive(&mut law, &sc, &mut |_, _| {});
    let theta_end = law.theta();
    for i in [1, 2] {
        let (start, end) = (
            (theta_start[i] - truth.theta()[i]).abs(),
            (theta_end[i] - truth.theta()[i]).abs(),
        );
        assert!(end < 0.1 * start, "theta{}: {start} -> {end}", i + 1);
    }
    let (start, end) = ((k_start - k_true).norm(), (law.gain() - k_true).norm());
    assert!(
        end < 0.25 * start,
        "|K - K_true|: {start} -> {end} ({} vs {k_true})",
        law.gain()
    );
    // And it tracks better than lqr-dob, which keeps the wrong model, at the same weights (its
    // d-hat is the informed mode's too, which alone already lowers the error on this sine
    // disturbance with the exact model).
    let run = |kind| evaluate(kind, None, &sc, PlantKind::Analytic, false, &mut |_| {}).unwrap();
    let (a, b) = (
        run(ControllerKind::LqrAdaptive),
        run(ControllerKind::LqrDob),
    );
    assert!(!a.fell && !b.fell);
    assert!(
        a.rms_error_after_5s < b.rms_error_after_5s,
        "lqr-adaptive {a:?} lqr-dob {b:?}"
    );
}

#[test]
fn lqr_adaptive_redesigns_when_its_estimates_move_and_only_then() {
    let sc = with_model("adaptation.toml", 1.0, 0.1, 0.7);
    let s = BaselineSettings::of(&sc).unwrap();
    let (w, h) = (sc.lqr_weights, sc.step_size);
    let mut law = LqrAdaptive::new(s, w, h, Adaptation::Informed);
    let (mut designed, mut gain, mut designs) = (law.designed_theta(), law.gain(), law.designs());
    let (mut redesigns, mut kept, mut moved_but_kept) = (0, 0, 0);
    drive(&mut law, &sc, &mut |law, t| {
        let theta = law.theta();
        let moved = (0..3).any(|i| (theta[i] - designed[i]).abs() > 1e-3 * designed[i].abs());
        if moved {
            redesigns += 1;
            assert_eq!(law.designs(), designs + 1, "t = {t}");
            assert_eq!(law.designed_theta(), theta, "t = {t}");
            // The new gain is the LQR of the current estimates.
            let lin = PoleLinearisation::of_theta(&theta, s.model.g);
            assert_eq!(law.gain(), dare(&lin.discretise(h), &w).1, "t = {t}");
            assert_eq!(law.linearisation(), lin, "t = {t}");
        } else {
            kept += 1;
            if theta != designed {
                moved_but_kept += 1;
            }
            assert_eq!(law.designs(), designs, "t = {t}");
            assert_eq!(law.designed_theta(), designed, "t = {t}");
            assert_eq!(law.gain(), gain, "t = {t}");
        }
        (designed, gain, designs) = (law.designed_theta(), law.gain(), law.designs());
    });
    // The estimates move for most of the run, but by more than 0.1 % only now and then.
    assert!(redesigns >= 10, "{redesigns} redesigns");
    assert!(redesigns * 20 < kept, "{redesigns} redesigns, {kept} kept");
    assert!(moved_but_kept > kept / 2, "{moved_but_kept} of {kept}");
}
