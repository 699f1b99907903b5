//! A sweep's `[tuning.<controller>]` tables: the named controller's runs take the values, every
//! other value of every run stays as drawn, and bad tables are refused with their key.

use prnn_cosim::baselines::ControllerKind;
use prnn_cosim::master::evaluate::evaluate;
use prnn_cosim::scenario::PlantKind;
use prnn_cosim::studies::sweep::{self, RunValue, Sweep, PARAMETERS};

const SAMPLE: &str = r#"
runs = 40
seed = 7
[parameters]
controller = ["lqr", "exact-qp", "lqr-dob"]
x1 = { min = -0.3, max = 0.3 }
model_error_l = { min = -0.5, max = 0.5 }
disturbance = { min = 0.0, max = 2.0 }
stop_time = 6.0
"#;

fn index(name: &str) -> usize {
    PARAMETERS.iter().position(|(k, _)| *k == name).unwrap()
}

#[test]
fn a_tuning_table_sets_its_controllers_values_and_leaves_every_draw_alone() {
    let plain = Sweep::parse(SAMPLE).unwrap();
    let tuned = Sweep::parse(&format!(
        "{SAMPLE}[tuning.lqr]\nlqr_r = 0.5\n[tuning.exact-qp]\nc1 = 9.0\nc2 = 8.0\n"
    ))
    .unwrap();
    assert_eq!(plain.len(), tuned.len());
    let (r, c1, c2) = (index("lqr_r"), index("c1"), index("c2"));
    let mut seen = [0; 3];
    for i in 0..plain.len() {
        let (a, b) = (plain.values(i), tuned.values(i));
        assert_eq!(plain.draw(i), tuned.draw(i));
        let controller = a[0].to_string();
        for k in 0..a.len() {
            let expected = match (controller.as_str(), k) {
                ("lqr", k) if k == r => RunValue::Num(0.5),
                ("exact-qp", k) if k == c1 => RunValue::Num(9.0),
                ("exact-qp", k) if k == c2 => RunValue::Num(8.0),
                _ => a[k].clone(),
            };
            assert_eq!(
                b[k], expected,
                "run {i} ({controller}), {}",
                PARAMETERS[k].0
            );
        }
        match controller.as_str() {
            "lqr" => seen[0] += 1,
            "exact-qp" => seen[1] += 1,
            _ => seen[2] += 1,
        }
    }
    assert_eq!(seen, [40, 40, 40]);
}

#[test]
fn a_tuned_run_is_the_run_of_its_scenario_with_that_gain() {
    let tuned = Sweep::parse(&format!("{SAMPLE}[tuning.lqr]\nlqr_r = 0.5\n")).unwrap();
    let plain = Sweep::parse(SAMPLE).unwrap();
    // Run 3 is draw 1's lqr run (controllers cross in list order).
    let ids = [3usize];
    let got = sweep::run_ids(&tuned, &ids, None, None, None).unwrap();
    let (kind, plant, mut scenario) = plain.scenario(3).unwrap();
    assert_eq!(kind, ControllerKind::Lqr);
    let untuned = evaluate(kind, None, &scenario, plant, true, &mut |_| {}).unwrap();
    scenario.lqr_weights.r = 0.5;
    let expected = evaluate(
        kind,
        None,
        &scenario,
        PlantKind::Analytic,
        true,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(got[0].1, expected);
    assert_ne!(got[0].1, untuned, "the gain must change the run");
}

#[test]
fn bad_tuning_tables_are_refused_with_their_key() {
    for (table, needle) in [
        ("[tuning.pid]\nc1 = 1.0\n", "tuning.pid"),
        (
            "[tuning.mpc]\nlqr_r = 1.0\n",
            "tuning.mpc: the controller is not in",
        ),
        ("[tuning.lqr]\nplant = \"rapier\"\n", "tuning.lqr.plant"),
        ("[tuning.lqr]\nr = 1.0\n", "tuning.lqr.r"),
        ("[tuning.lqr]\nlqr_r = \"x\"\n", "tuning.lqr.lqr_r"),
        ("[tuning.lqr]\nlqr_r = -1.0\n", "lqr_r = -1"),
    ] {
        let err = Sweep::parse(&format!("{SAMPLE}{table}")).unwrap_err();
        let text = format!("{err:#}");
        assert!(text.contains(needle), "{table}: {text}");
    }
}
