//! How far an open-loop replay of a recorded closed loop moves the force when one input sample
//! differs in its last bits: a regulation from 0.2 rad (exact model, 1 s at 1 ms) is recorded,
//! then replayed into a fresh controller with `x2` of sample 10 scaled by `1 + 1e-15`. In the
//! replay the controller's force no longer moves the plant, so its estimator sees a response
//! that another force produced. Prints the largest difference of `u` for each estimator setting.
//!
//! ```sh
//! cargo run --release -p prnn-abc --example replay_probe
//! ```

use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::AnalyticPlant;
use prnn_abc::rls::RlsMode;
use prnn_abc::sim::{run_closed_loop, ReferenceSignal};
use prnn_abc::{Controller, ControllerParams, Inputs};

fn replay_difference(params: ControllerParams) -> f64 {
    let mut recorded: Vec<(Inputs, f64)> = Vec::new();
    let mut c = Controller::new(params).expect("valid parameters");
    let x0 = CartPoleState {
        x1: 0.2,
        ..CartPoleState::default()
    };
    let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
    run_closed_loop(
        &mut c,
        &mut plant,
        1e-3,
        1000,
        |t| ReferenceSignal::Constant(0.0).at(t),
        |_| 0.0,
        |r| recorded.push((r.inputs, r.outputs.u)),
    );
    let mut replay = Controller::new(params).expect("valid parameters");
    let mut worst = 0.0f64;
    for (k, (inputs, u)) in recorded.iter().enumerate() {
        let mut i = *inputs;
        if k == 10 {
            i.x2 *= 1.0 + 1e-15;
        }
        if k == 0 {
            replay.initialize(&i);
        }
        worst = worst.max((replay.outputs(&i).u - u).abs());
        replay.step(&i, 1e-3);
    }
    worst
}

fn main() {
    let with = |mode: RlsMode, noise: f64, spread: f64| {
        let mut p = ControllerParams::default();
        p.rls.mode = mode;
        p.rls.noise = noise;
        p.rls.prior_spread = spread;
        p
    };
    let d = prnn_abc::rls::RlsParams::default();
    for (name, params) in [
        (
            "rls_mode 3 (disturbance)",
            with(RlsMode::Disturbance, d.noise, d.prior_spread),
        ),
        (
            "rls_mode 5 (informed), defaults",
            with(RlsMode::Informed, d.noise, d.prior_spread),
        ),
        (
            "rls_mode 5, rls_noise 0.1",
            with(RlsMode::Informed, 0.1, d.prior_spread),
        ),
        (
            "rls_mode 5, rls_prior_spread 0.15",
            with(RlsMode::Informed, d.noise, 0.15),
        ),
    ] {
        println!(
            "{name}: largest |u replayed - u recorded| = {:.2e} N",
            replay_difference(params)
        );
    }
}
