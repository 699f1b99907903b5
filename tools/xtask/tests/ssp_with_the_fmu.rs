//! The shipped SSP closed loops (`cargo xtask fmu` writes them into target/ssp) through the
//! master's SSP run: the measured-force variants connect plant.u_applied to the controller's
//! u_applied and bind force_source = input, and the force the controller is given is exactly
//! the one the plant applied over the last step.

use prnn_cosim::master::ssp::{self, Options, SspRun, Variant};
use std::io::Read;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The shipped SSP files, written once from freshly packaged FMUs.
fn shipped() -> &'static [PathBuf] {
    static FILES: OnceLock<Vec<PathBuf>> = OnceLock::new();
    FILES.get_or_init(|| {
        xtask::package::build_fmu(false).expect("packaging the FMUs");
        xtask::package::write_shipped_ssp().expect("writing the SSP files")
    })
}

fn path(plant: &str, variant: Variant) -> PathBuf {
    let name = format!("{}.ssp", variant.name(plant));
    shipped()
        .iter()
        .find(|p| p.file_name().is_some_and(|f| f == name.as_str()))
        .unwrap_or_else(|| panic!("{name} is not among {:?}", shipped()))
        .clone()
}

fn column<'a>(run: &'a SspRun, name: &str) -> impl Iterator<Item = f64> + 'a {
    let i = run
        .columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", run.columns));
    run.rows.iter().map(move |r| r[i])
}

#[test]
fn the_shipped_ssp_files_are_both_variants_for_both_plants() {
    assert_eq!(shipped().len(), 4);
    for plant in ["CartPole", "CartPoleRapier"] {
        for variant in Variant::ALL {
            let mut text = String::new();
            zip::ZipArchive::new(std::fs::File::open(path(plant, variant)).unwrap())
                .unwrap()
                .by_name("SystemStructure.ssd")
                .unwrap()
                .read_to_string(&mut text)
                .unwrap();
            assert_eq!(text, ssp::system_structure_of(plant, variant));
        }
    }
}

#[test]
fn the_measured_force_variant_runs_and_feeds_the_force_the_plant_applied() {
    for plant in ["CartPole", "CartPoleRapier"] {
        for no_initial_exchange in [false, true] {
            let options = Options {
                no_initial_exchange,
                ..Options::default()
            };
            let command = ssp::run(&path(plant, Variant::Command), &options).unwrap();
            let measured = ssp::run(&path(plant, Variant::MeasuredForce), &options).unwrap();
            let mut columns = command.columns.clone();
            columns.extend(["plant.u_applied", "controller.u_applied"].map(String::from));
            assert_eq!(measured.columns, columns);
            assert_eq!(measured.rows.len(), 10_001);
            // The controller gets at t the u the plant held over [t - h, t] (0 before the first
            // step): bit for bit the plant's input one row earlier.
            let given: Vec<u64> = column(&measured, "controller.u_applied")
                .map(f64::to_bits)
                .collect();
            let held: Vec<u64> = std::iter::once(0.0)
                .chain(column(&measured, "plant.u"))
                .take(given.len())
                .map(f64::to_bits)
                .collect();
            assert!(given == held, "{plant}: u_applied is not the held force");
            // Both variants regulate to upright within the bound. They are not the same bits:
            // in this Jacobi scheme the force that acts over a step (u read at t, from the
            // inputs of t - h) is not the command the controller remembers (its u at the
            // inputs of t), and only the measured-force variant regresses on the former.
            for run in [&command, &measured] {
                let late: Vec<f64> = column(run, "plant.x1").skip(5000).collect();
                assert!(late.iter().all(|x| x.abs() < 0.01), "{plant}");
                assert!(column(run, "plant.u").all(|u| u.abs() <= ssp::U_BOUND));
            }
            let gap = column(&command, "plant.x1")
                .zip(column(&measured, "plant.x1"))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{plant} (no_initial_exchange = {no_initial_exchange}): max |dx1| = {gap:e} rad"
            );
            // Without the exchange the first update regresses across the jump of the inputs
            // from 0 to the plant's state, on either force: the variants part further there.
            let bound = if no_initial_exchange { 0.1 } else { 5e-3 };
            assert!(gap < bound, "{plant}: the variants differ by {gap} rad");
            // ... but they differ: the binding force_source = input reached the controller.
            assert!(gap > 0.0, "{plant}: the measured force changed nothing");
        }
    }
}
