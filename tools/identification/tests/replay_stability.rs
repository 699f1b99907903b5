//! Replay stability of the default estimator: an open-loop replay of a recorded closed loop (an
//! input file, as fmpy, fmusim and the FMI-LS-REF reference results use it) must move the force
//! by no more than the rounding of its inputs times the loop's gain.
//!
//! In a replay the controller's own force never reaches the plant, so a change of an input in
//! its last bit changes the force while the recorded response stays the one of the recorded
//! force. An estimator that predicts the plant with the force the law chose cancels that to
//! first order; the informed estimator's identification filter did not while its disturbance
//! estimate drifted away from the law's (`rls.rs`, the informed mode), and one ulp of one input
//! grew to 1.7 N. Each recording here (the FMI-LS-REF reference experiment and every estimator
//! target case, in the default mode) is replayed with (a) one input sample one ulp up, for
//! samples 1-50 and a spread of later ones and each of `x1`, `x2`, `x2_dot`, (b) every input
//! rounded to 16 significant digits, (c) `x2` of sample 10 changed by 1e-15 to 1e-6 of itself.
//! (a) and (b) must move the force by at most 1e-12 N, and in (c) every response above that
//! rounding level must have the gain of the largest change within a factor 2.

use identification::replay::{probe, Recording, Stability};
use identification::EstimatorCase;
use prnn_abc::rls::RlsMode;
use prnn_abc::ControllerParams;

/// The largest force change in N that a last-bit change of the inputs may cause.
const ROUNDING_LEVEL: f64 = 1e-12;

fn assert_replay_stable(rec: &Recording) -> Stability {
    assert_eq!(rec.params.rls.mode, RlsMode::Informed, "the default mode");
    let s = probe(rec);
    println!("{}: {s:?}", rec.name);
    assert_eq!(
        s.unchanged, 0.0,
        "{}: the replay retraces the loop",
        rec.name
    );
    assert!(
        s.worst_ulp <= ROUNDING_LEVEL,
        "{}: one ulp of {} at sample {} moved the force by {:e} N",
        rec.name,
        s.worst_ulp_at.1.name(),
        s.worst_ulp_at.0,
        s.worst_ulp
    );
    assert!(
        s.rounded <= ROUNDING_LEVEL,
        "{}: the inputs rounded to 16 digits moved the force by {:e} N",
        rec.name,
        s.rounded
    );
    assert!(
        s.gain_spread(ROUNDING_LEVEL) <= 2.0,
        "{}: not linear: {:?}",
        rec.name,
        s.responses
    );
    // The largest change is far above rounding, so the gain is measured.
    assert!(s.responses.last().unwrap().du > 1e3 * ROUNDING_LEVEL);
    s
}

#[test]
fn the_default_mode_is_the_informed_estimator() {
    assert_eq!(ControllerParams::default().rls.mode, RlsMode::Informed);
}

#[test]
fn the_reference_experiment_replays_stably_in_the_default_mode() {
    assert_replay_stable(&Recording::reference_experiment(ControllerParams::default()));
}

#[test]
fn every_estimator_case_replays_stably_in_the_default_mode() {
    for case in EstimatorCase::ALL {
        assert_replay_stable(&Recording::estimator_case(
            case,
            case.params(RlsMode::default()),
        ));
    }
}
