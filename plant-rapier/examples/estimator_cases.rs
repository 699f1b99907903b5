//! Prints the estimator tables of docs/estimator.md: the informed estimator's noise setting against a
//! 0.5 rad/s^2 sensor; every case of the `identification` crate with each estimator (off,
//! robust, disturbance RLS, informed) on the analytic and the rapier plant; and how far the two
//! plants' runs part.
//!
//! ```sh
//! cargo run --release -p plant-rapier --example estimator_cases
//! ```

use identification::{run_case, CaseRun, EstimatorCase};
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::model::ModelParams;
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::rls::RlsMode;

const MODES: [(RlsMode, &str); 4] = [
    (RlsMode::Off, "0 off"),
    (RlsMode::Robust, "2 robust"),
    (RlsMode::Disturbance, "3 disturbance"),
    (RlsMode::Informed, "5 informed"),
];

fn run(case: EstimatorCase, mode: RlsMode, rapier: bool) -> CaseRun {
    run_case(case, case.params(mode), plant_for(case, rapier).as_mut())
}

/// The default plant at the case's initial state: rapier's or the analytic one.
fn plant_for(case: EstimatorCase, rapier: bool) -> Box<dyn Plant> {
    if rapier {
        Box::new(RapierCartPole::new(
            ModelParams::default(),
            case.initial_state(),
            RapierSettings::default(),
        ))
    } else {
        Box::new(AnalyticPlant::new(
            ModelParams::default(),
            case.initial_state(),
            4,
        ))
    }
}

/// The largest `|x1 rapier - x1 analytic|` in rad over `case` with estimator `mode` (no noise
/// on either plant: the cases' noise is left out here).
fn plant_difference(case: EstimatorCase, mode: RlsMode) -> f64 {
    let mut params = case.params(mode);
    params.acceleration_source = prnn_abc::AccelerationSource::FiniteDifference;
    let mut runs: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for (i, rapier) in [false, true].into_iter().enumerate() {
        let mut plant = plant_for(case, rapier);
        let mut c = prnn_abc::Controller::new(params).expect("valid parameters");
        let reference = case.reference();
        prnn_abc::sim::run_closed_loop(
            &mut c,
            plant.as_mut(),
            1e-3,
            (case.stop_time() / 1e-3).round() as u64,
            |t| reference.at(t),
            |t| case.disturbance(t),
            |r| runs[i].push(r.state.x1),
        );
    }
    runs[0]
        .iter()
        .zip(&runs[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

fn pct(e: [f64; 2]) -> String {
    format!("{:.2} %, {:.2} %", 100.0 * e[0], 100.0 * e[1])
}

fn main() {
    // The informed estimator told a wrong noise level (the sensor's is 0.5 rad/s^2).
    println!("informed estimator, rls_noise against the sensor's 0.5 rad/s^2 (analytic plant):");
    println!("| case | rls_noise / (rad/s^2) | RMS after 5 s / rad | final estimate errors |");
    println!("|---|---|---|---|");
    for case in [
        EstimatorCase::NoisyExactModel,
        EstimatorCase::LargeModelNoisy,
    ] {
        for noise in [0.03, 0.1, 0.5, 2.5] {
            let mut params = case.params(RlsMode::Informed);
            params.rls.noise = noise;
            let mut plant = AnalyticPlant::new(ModelParams::default(), case.initial_state(), 4);
            let r = run_case(case, params, &mut plant);
            println!(
                "| {} | {noise} | {:.2e} | {} |",
                case.name(),
                r.rms_error,
                pct(r.final_errors)
            );
        }
    }
    for rapier in [false, true] {
        println!("\n{} plant", if rapier { "rapier" } else { "analytic" });
        let header: Vec<&str> = MODES.iter().map(|m| m.1).collect();
        println!("| case | figure | {} |", header.join(" | "));
        println!("|---|---|{}", "---|".repeat(MODES.len()));
        for case in EstimatorCase::ALL {
            let runs: Vec<CaseRun> = MODES.iter().map(|&(m, _)| run(case, m, rapier)).collect();
            let fell = |r: &CaseRun| r.max_abs_x1 >= std::f64::consts::FRAC_PI_2;
            let row = |figure: &str, f: &dyn Fn(&CaseRun) -> String| {
                let cells: Vec<String> = runs
                    .iter()
                    .zip(MODES)
                    .map(|(r, (m, _))| {
                        if fell(r) {
                            "falls".into()
                        } else if m == RlsMode::Off && figure.contains("estimate") {
                            "-".into()
                        } else {
                            f(r)
                        }
                    })
                    .collect();
                println!("| {} | {figure} | {} |", case.name(), cells.join(" | "));
            };
            row("RMS after 5 s / rad", &|r| format!("{:.2e}", r.rms_error));
            row("final estimate errors", &|r| pct(r.final_errors));
            if case.step_time().is_some() {
                row("worst estimate error from the step on", &|r| {
                    format!("{:.2} %", 100.0 * r.worst_error_after_step)
                });
            }
            if case == EstimatorCase::StepDisturbance {
                row("steady offset / rad", &|r| {
                    format!("{:.2e}", r.steady_offset)
                });
            }
            if case == EstimatorCase::LargeModelSine {
                row("within 5 % of the truth from / s", &|r| {
                    format!("{:.2}", r.within_five_percent_from)
                });
            }
        }
    }
    println!("\nmax |x1 rapier - x1 analytic| / rad (finite difference, no noise):");
    println!("| case | 3 disturbance | 5 informed |\n|---|---|---|");
    for case in EstimatorCase::ALL {
        println!(
            "| {} | {:.1e} | {:.1e} |",
            case.name(),
            plant_difference(case, RlsMode::Disturbance),
            plant_difference(case, RlsMode::Informed)
        );
    }
}
