//! The unmodelled dynamics of the analytic plant (actuator lag, Coulomb friction at the cart):
//! their defaults against today's plant, the lag against its closed-form step response, the
//! friction against the model's equations, and the sweep parameters against the sample's other
//! columns.

use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_cosim::baselines::ControllerKind;
use prnn_cosim::master::evaluate::evaluate;
use prnn_cosim::master::run::make_plant;
use prnn_cosim::master::unmodelled::{UnmodelledPlant, FRICTION_VELOCITY};
use prnn_cosim::scenario::{PlantKind, Scenario};
use prnn_cosim::studies::sweep::{header, run_ids, RunValue, Sweep, METRICS, PARAMETERS};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The state's four numbers as bits, for comparisons to the bit.
fn bits(s: &CartPoleState) -> [u64; 4] {
    [
        s.x1.to_bits(),
        s.x2.to_bits(),
        s.xc.to_bits(),
        s.vc.to_bits(),
    ]
}

/// Drives `plant` and `reference` with the same varying force and disturbance for 1.5 s of 1 ms
/// steps and checks that every state and acceleration reading agrees to the bit.
fn same_bits_as(plant: &mut dyn Plant, reference: &mut AnalyticPlant) {
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let u = 4.0 * (7.0 * t).sin() - 30.0 * reference.x1() - 0.5 * reference.cart_velocity();
        let d = 0.3 * (2.0 * t).cos();
        for p in [&mut *plant, reference as &mut dyn Plant] {
            p.set_force(u);
            p.set_disturbance(d);
        }
        assert_eq!(
            plant.x2_dot().to_bits(),
            reference.x2_dot().to_bits(),
            "step {k}"
        );
        plant.step(1e-3);
        reference.step(1e-3);
        assert_eq!(bits(&plant.state()), bits(&reference.state), "step {k}");
    }
}

fn x0() -> CartPoleState {
    CartPoleState {
        x1: 0.2,
        x2: -0.1,
        xc: 0.05,
        vc: 0.3,
    }
}

#[test]
fn without_lag_and_friction_the_plant_is_the_analytic_plant_to_the_bit() {
    let scenario = Scenario::parse(
        "stop_time = 2.0\n[initial]\nx1 = 0.2\nx2 = -0.1\nxc = 0.05\nvc = 0.3\n\
         [plant]\nactuator_lag = 0.0\ncart_friction = 0.0\n",
    )
    .unwrap();
    assert_eq!(scenario.plant.actuator_lag, 0.0);
    let today = || AnalyticPlant::new(ModelParams::default(), x0(), 4);
    // The scenario's plant ...
    same_bits_as(
        make_plant(&scenario, PlantKind::Analytic).unwrap().as_mut(),
        &mut today(),
    );
    // ... and the plant with unmodelled dynamics set to 0 (its own RK4 of five states).
    let params = ModelParams {
        m_c: 1.3,
        l: 0.4,
        ..ModelParams::default()
    };
    for substeps in [1, 4, 7] {
        same_bits_as(
            &mut UnmodelledPlant::new(params, x0(), substeps, 0.0, 0.0),
            &mut AnalyticPlant::new(params, x0(), substeps),
        );
    }
    // A scenario without the keys has them 0.
    let plain = Scenario::parse("stop_time = 1.0\n").unwrap();
    assert_eq!(
        (plain.plant.actuator_lag, plain.plant.cart_friction),
        (0.0, 0.0)
    );
}

/// The RK4 amplification factor of `y' = z y / dt` over one substep `dt`: `1 + z + ... + z^4/24`.
fn rk4_factor(z: f64) -> f64 {
    1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0
}

#[test]
fn a_step_in_the_command_gives_the_first_order_step_response() {
    // tau = 5 ms, 1 ms steps of 4 RK4 substeps (z = -dt/tau = -0.05), a 3 N step at t = 0 from
    // u_a = 0, the pole upright at rest. u_a(t) = u (1 - exp(-t/tau)); RK4 gives
    // u (1 - R(z)^n) after n substeps, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, whose distance to
    // the exponential is at most n |R(z) - e^z| u, |R(z) - e^z| ~ |z|^5 / 120 = 2.6e-9: about
    // n e^(n z) 2.6e-9 u, largest at t = tau (n = 20), 1.9e-8 u. So: 2e-8 relative at a 1 ms step
    // with 4 substeps, 1e-14 against RK4's own recurrence.
    let (tau, u, h, substeps) = (5e-3, 3.0, 1e-3, 4u32);
    let params = ModelParams::default();
    let mut plant = UnmodelledPlant::new(params, CartPoleState::default(), substeps, tau, 0.0);
    plant.set_force(u);
    let z = -(h / f64::from(substeps)) / tau;
    let local = (rk4_factor(z) - z.exp()).abs();
    assert!(local < 2.7e-9, "{local}");
    let momentum0 = params.horizontal_momentum(&plant.state);
    let mut worst = 0.0f64;
    for n in 1..=50 {
        plant.step(h);
        let t = n as f64 * h;
        let exact = u * (1.0 - (-t / tau).exp());
        let rk4 = u * (1.0 - rk4_factor(z).powi(n * substeps as i32));
        let ua = plant.actuator_force;
        // The lag integrated by RK4, to rounding.
        assert!((ua - rk4).abs() <= 1e-14 * u, "t = {t}: {ua} vs {rk4}");
        // The closed form, to RK4's error bound.
        let bound = f64::from(n as u32 * substeps) * local * u;
        assert!((ua - exact).abs() <= bound, "t = {t}: {ua} vs {exact}");
        worst = worst.max((ua - exact).abs() / u);
        // The lagged force is what drives the cart: the horizontal momentum grows by its
        // integral, which the lag's equation tau u_a' = u - u_a gives as u t - tau u_a (a
        // linear relation between the states, which RK4 keeps to rounding), and in closed form
        // u (t - tau (1 - exp(-t/tau))), to tau times the lag's error bound.
        let gained = params.horizontal_momentum(&plant.state) - momentum0;
        let integral = u * t - tau * ua;
        assert!(
            (gained - integral).abs() <= 1e-13 * u * t,
            "t = {t}: {gained} vs {integral}"
        );
        let impulse = u * (t - tau * (1.0 - (-t / tau).exp()));
        assert!(
            (gained - impulse).abs() <= tau * bound,
            "t = {t}: {gained} vs {impulse}"
        );
    }
    assert!(worst < 2.5e-8 && worst > 1e-9, "{worst}");
    // Without a lag the force is the command at once.
    let mut direct = UnmodelledPlant::new(params, CartPoleState::default(), 4, 0.0, 0.0);
    direct.set_force(u);
    direct.step(h);
    assert_eq!(direct.actuator_force, u);
}

#[test]
fn coulomb_friction_decelerates_a_moving_cart() {
    // No force, the pole upright at rest, the cart at 0.5 m/s: the friction is -F_c (tanh(500)
    // is 1 in f64). From the model's equations at x1 = x2 = 0 with a force F on the cart:
    //   x2' = F / (l (4/3 (m_c + m) - m)),   vc' = (F + m l x2') / (m_c + m) = F / (m_c + m/4),
    // and the horizontal momentum (m_c + m) vc - m l cos(x1) x2 changes at F whatever the pole
    // does: the centre of mass decelerates at F_c / (m_c + m).
    let params = ModelParams::default();
    let (mc, m, l, fc, v0) = (params.m_c, params.m, params.l, 0.8, 0.5);
    let start = CartPoleState {
        vc: v0,
        ..CartPoleState::default()
    };
    let mut plant = UnmodelledPlant::new(params, start, 4, 0.0, fc);
    plant.set_force(0.0);
    let pole_acceleration = -fc / (l * (4.0 / 3.0 * (mc + m) - m));
    assert!(
        (plant.x2_dot() - pole_acceleration).abs() <= 1e-14 * pole_acceleration.abs(),
        "{} vs {pole_acceleration}",
        plant.x2_dot()
    );
    // The cart's acceleration over the first step: a central estimate from two steps of 0.1 ms.
    let cart_acceleration = -fc / (mc + m / 4.0);
    let mut probe = plant.clone();
    probe.step(1e-4);
    let v1 = probe.cart_velocity();
    probe.step(1e-4);
    let v2 = probe.cart_velocity();
    let estimate = (-3.0 * v0 + 4.0 * v1 - v2) / 2e-4;
    assert!(
        (estimate - cart_acceleration).abs() <= 1e-6 * cart_acceleration.abs(),
        "{estimate} vs {cart_acceleration}"
    );
    let p0 = params.horizontal_momentum(&plant.state);
    for n in 1..=200 {
        plant.step(1e-3);
        let t = n as f64 * 1e-3;
        let p = params.horizontal_momentum(&plant.state);
        let centre_of_mass_velocity = p / (mc + m);
        let expected = v0 - fc / (mc + m) * t;
        assert!(
            (centre_of_mass_velocity - expected).abs() <= 1e-12,
            "t = {t}: {centre_of_mass_velocity} vs {expected}"
        );
        assert!((p - (p0 - fc * t)).abs() <= 1e-12, "t = {t}");
    }
    assert!(plant.cart_velocity() > 0.3);
}

/// A cart with a massless pole (m = 0, which the model's equations allow: the pole then
/// exerts no force on the cart), a lone cart of 1 kg: `vc' = F / m_c` exactly.
fn lone_cart(cart_friction: f64, vc: f64) -> UnmodelledPlant {
    let params = ModelParams {
        m: 0.0,
        ..ModelParams::default()
    };
    let start = CartPoleState {
        vc,
        ..CartPoleState::default()
    };
    UnmodelledPlant::new(params, start, 4, 0.0, cart_friction)
}

#[test]
fn the_smooth_friction_stops_a_cart_without_reversing_it() {
    // 0.05 m/s against 1 N on 1 kg: the sliding phase lasts 50 ms (v = v0 - F_c t / m while
    // v >> v_s), then the velocity decays to 0 without changing sign (no chatter).
    let (fc, v0) = (1.0, 0.05);
    let mut cart = lone_cart(fc, v0);
    for n in 1..=30 {
        cart.step(1e-3);
        let t = n as f64 * 1e-3;
        assert!(
            (cart.cart_velocity() - (v0 - fc * t)).abs() < 1e-9,
            "t = {t}"
        );
    }
    for _ in 0..200 {
        cart.step(1e-3);
        assert!(cart.cart_velocity() >= 0.0, "{}", cart.cart_velocity());
    }
    assert!(cart.cart_velocity() < 1e-12, "{}", cart.cart_velocity());
}

#[test]
fn a_force_below_the_friction_only_creeps_and_one_above_accelerates_at_the_difference() {
    // The smooth law's exact property: under a constant force F < F_c a cart from rest settles
    // at the speed where F_c tanh(v / v_s) = F, v = v_s atanh(F / F_c), and stays there; above
    // F_c it accelerates at (F - F_c) / m once v >> v_s.
    let fc = 1.0;
    for ratio in [0.1, 0.5, 0.9] {
        let mut cart = lone_cart(fc, 0.0);
        cart.set_force(ratio * fc);
        for _ in 0..300 {
            cart.step(1e-3);
        }
        let creep = FRICTION_VELOCITY * ratio.atanh();
        let v = cart.cart_velocity();
        assert!((v - creep).abs() <= 1e-6 * creep, "{ratio}: {v} vs {creep}");
        assert!(v < 1.5 * FRICTION_VELOCITY);
    }
    let mut cart = lone_cart(fc, 0.0);
    cart.set_force(2.5 * fc);
    for _ in 0..300 {
        cart.step(1e-3);
    }
    let v300 = cart.cart_velocity();
    for _ in 0..200 {
        cart.step(1e-3);
    }
    let mass = cart.params.total_mass();
    let expected = (2.5 - 1.0) * fc / mass * 0.2;
    let gained = cart.cart_velocity() - v300;
    assert!(
        (gained - expected).abs() <= 1e-9 * expected,
        "{gained} vs {expected}"
    );
}

#[test]
fn bad_values_are_refused_with_their_names() {
    let with = |plant: &str| Scenario::parse(&format!("stop_time = 1.0\n[plant]\n{plant}\n"));
    for (text, name) in [
        ("actuator_lag = -0.001", "plant.actuator_lag"),
        ("actuator_lag = nan", "plant.actuator_lag"),
        ("actuator_lag = inf", "plant.actuator_lag"),
        ("actuator_lag = 1e-5", "plant.actuator_lag"),
        ("cart_friction = -1.0", "plant.cart_friction"),
        ("cart_friction = nan", "plant.cart_friction"),
        ("cart_friction = 9.0", "plant.cart_friction"),
    ] {
        let e = format!("{:#}", with(text).unwrap_err());
        assert!(e.contains(name), "{text}: {e}");
    }
    // At the limits: tau = dt / 2 and F_c dt = 2 v_s m_c, with dt = 0.25 ms.
    with("actuator_lag = 1.25e-4\ncart_friction = 8.0").unwrap();
    // More substeps make a stiffer friction possible.
    with("cart_friction = 9.0\nanalytic_substeps = 8").unwrap();
    // The rapier plant refuses them.
    let s = with("actuator_lag = 0.005").unwrap();
    assert!(make_plant(&s, PlantKind::Analytic).is_ok());
    let e = make_plant(&s, PlantKind::Rapier).err().expect("refused");
    assert!(format!("{e:#}").contains("actuator_lag"), "{e:#}");
    let s = with("cart_friction = 0.5").unwrap();
    let e = evaluate(
        ControllerKind::Lqr,
        None,
        &s,
        PlantKind::Rapier,
        true,
        &mut |_| {},
    )
    .expect_err("refused");
    assert!(format!("{e:#}").contains("cart_friction"), "{e:#}");
    let e = Sweep::parse("[parameters]\nplant = \"rapier\"\ncart_friction = 0.5\n").unwrap_err();
    assert!(format!("{e:#}").contains("cart_friction"), "{e:#}");
}

/// The parameters before this change, in column order.
const EARLIER: [&str; 24] = [
    "controller",
    "plant",
    "x1",
    "x2",
    "model_error",
    "u_max",
    "c1",
    "c2",
    "prnn_rate",
    "step_size",
    "disturbance",
    "disturbance_omega",
    "stop_time",
    "analytic_substeps",
    "model_error_m_c",
    "model_error_m",
    "model_error_l",
    "disturbance_constant",
    "noise_x1",
    "noise_x2",
    "noise_x2_dot",
    "delay",
    "acceleration_source",
    "lqr_r",
];

#[test]
fn the_new_parameters_come_last_and_runs_csv_has_their_columns() {
    let names: Vec<&str> = PARAMETERS.iter().map(|(k, _)| *k).collect();
    assert_eq!(names[..24], EARLIER);
    assert_eq!(names[24..], ["actuator_lag", "cart_friction"]);
    let h = header();
    assert_eq!(h.len(), 1 + 26 + METRICS.len() + 1);
    assert_eq!(h.last().map(String::as_str), Some("failure"));
    assert_eq!(h[25..27], ["actuator_lag", "cart_friction"]);
    assert_eq!(h[27], METRICS[0]);
}

#[test]
fn the_robustness_sample_draws_what_it_drew_before() {
    // Drawing the new parameters too (appended after the others) leaves every earlier column
    // of every run of the report's sample as it was, as text (shortest round-trip form: the
    // same bits).
    let text = std::fs::read_to_string(root().join("sweeps/robustness.toml")).unwrap();
    let plain = Sweep::parse(&text).unwrap();
    let lagged = Sweep::parse(&format!(
        "{text}actuator_lag = {{ min = 0.001, max = 0.02 }}\ncart_friction = [0.0, 0.2, 0.5]\n"
    ))
    .unwrap();
    assert_eq!(plain.len(), lagged.len());
    let mut drawn = Vec::new();
    for id in 0..plain.len() {
        let a: Vec<String> = plain.values(id).iter().map(|v| v.to_string()).collect();
        let b: Vec<String> = lagged.values(id).iter().map(|v| v.to_string()).collect();
        assert_eq!(a[..24], b[..24], "run {id}");
        assert_eq!(
            plain.values(id)[24..],
            [RunValue::Num(0.0), RunValue::Num(0.0)]
        );
        drawn.push(lagged.values(id)[24].clone());
    }
    // The lag was drawn (not left at its default).
    assert!(drawn
        .iter()
        .all(|v| matches!(v, RunValue::Num(x) if (0.001..=0.02).contains(x))));
}

#[test]
fn a_sample_with_a_lag_runs_and_keeps_its_other_columns() {
    let base = "runs = 6\nseed = 5\n[parameters]\ncontroller = [\"lqr\", \"exact-qp\"]\n\
                x1 = { min = -0.2, max = 0.2 }\nmodel_error_m_c = { min = -0.3, max = 0.3 }\n\
                disturbance = { min = 0.0, max = 1.0 }\nstop_time = 3.0\n";
    let plain = Sweep::parse(base).unwrap();
    let lagged = Sweep::parse(&format!("{base}actuator_lag = 0.005\n")).unwrap();
    let rubbing = Sweep::parse(&format!("{base}cart_friction = 0.3\n")).unwrap();
    let ids: Vec<usize> = (0..plain.len()).collect();
    let runs = |s: &Sweep| run_ids(s, &ids, None, Some(1), None).unwrap();
    let (a, b, c) = (runs(&plain), runs(&lagged), runs(&rubbing));
    let lag = PARAMETERS
        .iter()
        .position(|(k, _)| *k == "actuator_lag")
        .unwrap();
    for (i, ((va, oa), ((vb, ob), (vc, oc)))) in a.iter().zip(b.iter().zip(&c)).enumerate() {
        for (k, (x, y)) in va.iter().zip(vb).enumerate() {
            if k == lag {
                assert_eq!((x, y), (&RunValue::Num(0.0), &RunValue::Num(0.005)));
            } else {
                assert_eq!(x, y, "run {i} column {}", PARAMETERS[k].0);
            }
        }
        assert_eq!(va[..25], vc[..25], "run {i}");
        // The values reach the plant: the runs differ, and the pole stays up.
        assert_ne!(oa.integral_u2, ob.integral_u2, "run {i}");
        assert_ne!(oa.integral_u2, oc.integral_u2, "run {i}");
        assert!(!ob.fell && !oc.fell, "run {i}");
    }
}
