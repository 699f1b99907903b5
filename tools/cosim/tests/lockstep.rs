//! Two runs in lockstep (the sweeps' `evaluate_pair`) give each run's figures alone, to the bit:
//! on the analytic plant with equal and with different substeps, with a run that falls and ends
//! early, and with a rapier plant beside an analytic one.

use prnn_cosim::baselines::ControllerKind;
use prnn_cosim::master::evaluate::{evaluate, evaluate_pair, Outcome};
use prnn_cosim::scenario::{PlantKind, Scenario, StartValue};
use std::path::PathBuf;

fn scenario(file: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(file);
    Scenario::load(&path).unwrap()
}

fn alone(kind: ControllerKind, sc: &Scenario, plant: PlantKind) -> Outcome {
    evaluate(kind, None, sc, plant, true, &mut |_| {}).unwrap()
}

/// Every field to the bit (`Outcome`'s `PartialEq` would take NaN for unequal).
fn assert_same(a: &Outcome, b: &Outcome, what: &str) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}");
}

#[test]
fn a_pair_in_lockstep_gives_each_runs_own_figures() {
    let lqr = ControllerKind::Lqr;
    let exact = ControllerKind::ExactQp;
    let regulation = scenario("regulation-0.5.toml");
    let mut tracking = scenario("tracking.toml");
    tracking.stop_time = 3.0;
    let mut one_substep = regulation.clone();
    one_substep.plant.analytic_substeps = 1;
    one_substep.initial.x1 = -0.3;
    // From 1.4 rad a 10 N bound cannot hold the pole: the run falls and ends early.
    let mut falls = scenario("near-horizontal.toml");
    falls
        .controller
        .insert("u_min".into(), StartValue::Real(-10.0));
    falls
        .controller
        .insert("u_max".into(), StartValue::Real(10.0));
    let mut short = regulation.clone();
    short.stop_time = 0.5;
    let analytic = PlantKind::Analytic;
    let cases = [
        ((lqr, &regulation, analytic), (exact, &tracking, analytic)),
        (
            (exact, &regulation, analytic),
            (lqr, &one_substep, analytic),
        ),
        ((lqr, &falls, analytic), (exact, &regulation, analytic)),
        ((exact, &tracking, analytic), (lqr, &falls, analytic)),
        (
            (lqr, &short, PlantKind::Rapier),
            (exact, &regulation, analytic),
        ),
    ];
    let mut fell = 0;
    for (i, (a, b)) in cases.into_iter().enumerate() {
        let (pa, pb) = evaluate_pair(a, b, None, true).unwrap();
        assert_same(&pa, &alone(a.0, a.1, a.2), &format!("case {i}, first run"));
        assert_same(&pb, &alone(b.0, b.1, b.2), &format!("case {i}, second run"));
        // A run that stays up steps through its whole scenario; one that falls ends early.
        for (o, sc) in [(&pa, a.1), (&pb, b.1)] {
            let whole = (sc.stop_time / sc.step_size).round() as u64;
            if o.fell {
                assert!(
                    o.periods > 0 && o.periods < whole,
                    "case {i}: {}",
                    o.periods
                );
            } else {
                assert_eq!(o.periods, whole, "case {i}");
            }
        }
        fell += usize::from(pa.fell) + usize::from(pb.fell);
    }
    assert_eq!(
        fell, 2,
        "the falling runs fell (and ended before their partners)"
    );
}
