//! How far an open-loop replay of a recorded closed loop moves the force when its inputs differ
//! from the recording in their last bits, for every estimator mode: the FMI-LS-REF reference
//! experiment and the estimator's target cases are recorded in closed loop, then replayed into a
//! fresh controller with one input sample one ulp up (samples 1-50 and a spread of later ones,
//! `x1`, `x2`, `x2_dot`), with every input rounded to 16 significant digits, and with `x2` of
//! sample 10 changed by 1e-15 to 1e-6 of itself: the gain of the largest change, and how far the
//! gain of any change whose response exceeds 1e-12 N (the rounding level) differs from it. In the
//! replay the controller's force no longer moves the plant, so its estimator sees a response
//! that another force produced. `tests/replay_stability.rs` asserts the default mode's figures.
//!
//! ```sh
//! cargo run --release -p identification --example replay_probe
//! ```

use identification::replay::{probe, Recording};
use identification::EstimatorCase;
use prnn_abc::rls::RlsMode;
use prnn_abc::ControllerParams;

fn main() {
    let modes = [
        RlsMode::Off,
        RlsMode::Paper,
        RlsMode::Robust,
        RlsMode::Disturbance,
        RlsMode::DisturbanceOnly,
        RlsMode::Informed,
    ];
    println!(
        "{:<34} {:<17} {:>10} {:>12} {:>10} {:>12} {:>12}",
        "recording", "rls_mode", "1 ulp: N", "at", "16 dig.: N", "gain N/(rad/s)", "gain spread"
    );
    for mode in modes {
        let mut recordings = Vec::new();
        let mut params = ControllerParams::default();
        params.rls.mode = mode;
        recordings.push(Recording::reference_experiment(params));
        for case in EstimatorCase::ALL {
            recordings.push(Recording::estimator_case(case, case.params(mode)));
        }
        for rec in &recordings {
            let s = probe(rec);
            println!(
                "{:<34} {:<17} {:>10.2e} {:>12} {:>10.2e} {:>12.3e} {:>12.3}",
                rec.name,
                format!("{mode:?}"),
                s.worst_ulp,
                format!("{} {}", s.worst_ulp_at.1.name(), s.worst_ulp_at.0),
                s.rounded,
                s.gain(),
                s.gain_spread(1e-12)
            );
        }
    }
}
