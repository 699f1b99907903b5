//! The projection recurrent network against the QP it solves and against an independent fine
//! integration of its ODE (paper eq. 28-32, ERRATA 6-9).

use prnn_abc::prnn::{equilibrium, flow, rate, raw_output};
use prnn_abc::qp::Qp;

fn qp(p: f64, q: f64) -> Qp {
    Qp {
        p,
        q,
        u_min: -10.0,
        u_max: 10.0,
    }
}

/// Classic RK4 on `phi' = rate(phi)` with a fixed step `dt`, written independently of the exact
/// flow.
fn rk4(phi0: f64, qp: &Qp, lambda: f64, h: f64, dt: f64) -> f64 {
    let n = (h / dt).round() as usize;
    let dt = h / n as f64;
    let f = |phi: f64| {
        let u = (phi - qp.p) / qp.q;
        lambda * ((u - phi).clamp(qp.u_min, qp.u_max) - u)
    };
    let mut phi = phi0;
    for _ in 0..n {
        let k1 = f(phi);
        let k2 = f(phi + 0.5 * dt * k1);
        let k3 = f(phi + 0.5 * dt * k2);
        let k4 = f(phi + dt * k3);
        phi += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    phi
}

#[test]
fn equilibrium_output_is_the_clipped_qp_solution_in_the_interior_and_on_each_bound() {
    // Interior: -P/Q = 3; upper: -P/Q = 25 -> 10; lower: -P/Q = -40 -> -10.
    for (p, q, expected) in [(-6.0, 2.0, 3.0), (-50.0, 2.0, 10.0), (20.0, 0.5, -10.0)] {
        let qp = qp(p, q);
        let phi_star = equilibrium(&qp);
        assert!(rate(phi_star, &qp, 1000.0).abs() < 1e-9, "not at rest");
        assert!((raw_output(phi_star, &qp) - expected).abs() < 1e-12);
        assert!((qp.solution() - expected).abs() < 1e-12);
        // A long step from far away lands on the same equilibrium.
        let phi = flow(-1e3, &qp, 1000.0, 10.0);
        assert!((raw_output(phi, &qp) - expected).abs() < 1e-9);
    }
}

#[test]
fn exact_step_agrees_with_fine_rk4_across_regime_changes() {
    // Pairs (P, Q, phi0) that start in each regime, some crossing one or two boundaries,
    // with Q below, at and above 1.
    let cases = [
        (-6.0, 2.0, 0.0),
        (-6.0, 2.0, 40.0),
        (-6.0, 2.0, -35.0),
        (-50.0, 2.0, 0.0),
        (-50.0, 2.0, 60.0),
        (20.0, 0.5, 0.0),
        (20.0, 0.5, -30.0),
        (3.0, 0.4, 25.0),
        (-3.0, 1.0, 4.0),
        (-30.0, 1.0, 4.0),
        (1.0, 3.0, -80.0),
    ];
    for lambda in [100.0, 1000.0] {
        for &(p, q, phi0) in &cases {
            let qp = qp(p, q);
            for h in [1e-4, 1e-3, 3e-3] {
                let exact = flow(phi0, &qp, lambda, h);
                let fine = rk4(phi0, &qp, lambda, h, 1e-8);
                let tol = 1e-9 * (1.0 + phi0.abs());
                assert!(
                    (exact - fine).abs() < tol,
                    "P={p} Q={q} phi0={phi0} lambda={lambda} h={h}: exact {exact} rk4 {fine}"
                );
            }
        }
    }
}

#[test]
fn exact_step_is_stable_for_any_lambda_h() {
    let qp = qp(-50.0, 2.0);
    for lambda_h in [1e-3, 1.0, 1e3, 1e9, 1e300] {
        let phi = flow(7.0, &qp, lambda_h, 1.0);
        assert!(phi.is_finite());
        let dist0 = (7.0 - equilibrium(&qp)).abs();
        assert!((phi - equilibrium(&qp)).abs() <= dist0);
    }
    assert_eq!(flow(7.0, &qp, 1e300, 1.0), equilibrium(&qp));
}

#[test]
fn convergence_rate_is_lambda_inside_the_bounds_and_lambda_over_q_on_an_active_bound() {
    let lambda = 1000.0;
    let h = 1e-3;
    // Interior: phi* = 0, start close to it.
    let inner = qp(-6.0, 2.0);
    let phi0 = 0.5;
    let phi1 = flow(phi0, &inner, lambda, h);
    let measured = -(phi1 / phi0).ln() / h;
    assert!((measured - lambda).abs() < 1e-6 * lambda, "{measured}");
    // Active upper bound: start close to phi* on the bound side.
    let bound = qp(-50.0, 2.0);
    let star = equilibrium(&bound);
    let phi0 = star + 0.5;
    let phi1 = flow(phi0, &bound, lambda, h);
    let measured = -((phi1 - star) / (phi0 - star)).ln() / h;
    assert!(
        (measured - lambda / 2.0).abs() < 1e-6 * lambda,
        "{measured}"
    );
}

#[test]
fn qp_solution_minimises_the_cost_over_the_box() {
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200 {
        let p = (next() - 0.5) * 200.0;
        let q = 0.01 + next() * 10.0;
        let u_min = -next() * 20.0 - 0.1;
        let u_max = next() * 20.0 + 0.1;
        let qp = Qp { p, q, u_min, u_max };
        let star = qp.solution();
        assert!((u_min..=u_max).contains(&star));
        let j_star = qp.cost(star);
        let n = 20_000;
        let grid_min = (0..=n)
            .map(|i| qp.cost(u_min + (u_max - u_min) * i as f64 / n as f64))
            .fold(f64::INFINITY, f64::min);
        // Nothing on the grid beats the solution, and the grid comes close to it.
        assert!(j_star <= grid_min + 1e-9 * (1.0 + grid_min.abs()));
        let spacing = (u_max - u_min) / n as f64;
        assert!(grid_min - j_star <= 0.5 * q * spacing * spacing + (p + q * star).abs() * spacing);
    }
}
