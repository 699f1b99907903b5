//! The shipped scenarios through the packaged PrnnAbc.fmu with both plants, against the
//! project's requirements; scenario-file errors name the key.

use prnn_cosim::fmi_import::Fmu;
use prnn_cosim::run::run_scenario;
use prnn_cosim::scenario::{PlantKind, Scenario};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn root() -> PathBuf {
    xtask::package::workspace_root()
}

fn fmu_path() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| xtask::package::build_fmu(false).expect("packaging the FMU"))
}

#[test]
fn regulation_scenarios_meet_the_requirements_with_both_plants() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    for (file, bound) in [
        ("regulation-0.2.toml", 10.0),
        ("regulation-0.5.toml", 10.0),
        ("regulation-1.0.toml", 30.0),
    ] {
        let scenario = Scenario::load(&root().join("scenarios").join(file)).unwrap();
        for plant in PlantKind::ALL {
            let r = run_scenario(&fmu, &scenario, file, plant, &[], false).unwrap();
            let m = r.metrics;
            assert_eq!(r.bounds, (-bound, bound));
            assert!(m.settling_time < 2.0, "{file} {plant:?}: {m:?}");
            assert!(m.overshoot_percent < 1.0, "{file} {plant:?}: {m:?}");
            assert!(m.max_abs_u <= bound, "{file} {plant:?}: {m:?}");
            assert_eq!(m.time_outside_bound, 0.0);
        }
    }
}

#[test]
fn tracking_and_adaptation_scenarios_meet_the_requirements() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    let tracking = Scenario::load(&root().join("scenarios/tracking.toml")).unwrap();
    let r = run_scenario(&fmu, &tracking, "tracking", PlantKind::Rapier, &[], false).unwrap();
    assert!(r.metrics.rms_error_after_5s < 1e-3, "{:?}", r.metrics);
    assert!(r.metrics.max_abs_u <= 4.0);
    let adaptation = Scenario::load(&root().join("scenarios/adaptation.toml")).unwrap();
    let r = run_scenario(
        &fmu,
        &adaptation,
        "adaptation",
        PlantKind::Analytic,
        &[],
        false,
    )
    .unwrap();
    assert!(r.metrics.rms_error_after_5s < 0.01, "{:?}", r.metrics);
    assert!(r.metrics.max_abs_x1 < 0.5);
    let th2 = r.column("theta2_hat").unwrap();
    let th3 = r.column("theta3_hat").unwrap();
    assert!(
        th2.iter().chain(&th3).all(|&v| v > 0.0),
        "estimates stay physical"
    );
}

#[test]
fn start_value_overrides_reach_the_fmu() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    let scenario = Scenario::load(&root().join("scenarios/regulation-0.2.toml")).unwrap();
    let r = run_scenario(
        &fmu,
        &scenario,
        "c1",
        PlantKind::Analytic,
        &[("c1".into(), "4".into())],
        false,
    )
    .unwrap();
    // S2 = x2 - x1d' + c1 S1 at t = 0 with x2 = 0, S1 = 0.2.
    let s2 = r.column("S2").unwrap()[0];
    assert!((s2 - 4.0 * 0.2).abs() < 1e-15, "{s2}");
    let err = run_scenario(
        &fmu,
        &scenario,
        "bad",
        PlantKind::Analytic,
        &[("c9".into(), "4".into())],
        false,
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("c9"), "{err:#}");
}

#[test]
fn an_fmu_error_stops_the_run_with_the_fmus_message() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    let mut scenario = Scenario::load(&root().join("scenarios/regulation-0.2.toml")).unwrap();
    scenario
        .controller
        .insert("u_min".into(), prnn_cosim::scenario::StartValue::Real(20.0));
    let err = run_scenario(&fmu, &scenario, "bad", PlantKind::Analytic, &[], false).unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("fmi2ExitInitializationMode"), "{text}");
    assert!(text.contains("u_max"), "{text}");
}

#[test]
fn bad_scenario_files_give_errors_naming_the_key() {
    let base = "stop_time = 1.0\n";
    for (text, key) in [
        ("stop_time = 1.0\nstep_sise = 0.001\n", "step_sise"),
        ("stop_time = -1.0\n", "stop_time"),
        ("stop_time = 1.0\nstep_size = 0.0\n", "step_size"),
        (&format!("{base}[initial]\nx3 = 1.0\n"), "x3"),
        (&format!("{base}[reference]\nkind = \"square\"\n"), "square"),
        (
            &format!("{base}[reference]\nkind = \"sine\"\namplitude = 0.1\n"),
            "reference.omega",
        ),
        (
            &format!("{base}[disturbance]\nkind = \"step\"\ntime = \"soon\"\nvalue = 1.0\n"),
            "time",
        ),
        (&format!("{base}[plant]\nkind = \"bullet\"\n"), "bullet"),
        (
            &format!("{base}[plant.params]\nm_c = 0.0\n"),
            "plant.params.m_c",
        ),
        (
            &format!("{base}[plant.rapier]\nsubsteps = 0\n"),
            "plant.rapier.substeps",
        ),
    ] {
        let err = Scenario::parse(text).expect_err(text);
        let msg = format!("{err:#}");
        assert!(msg.contains(key), "{key} not in: {msg}");
    }
    let ok = Scenario::parse(base).unwrap();
    assert_eq!(ok.steps(), 1000);
}

#[test]
fn every_shipped_scenario_parses() {
    let files = prnn_cosim::demo::scenario_files(&root().join("scenarios")).unwrap();
    assert!(files.len() >= 7);
    for f in files {
        Scenario::load(&f).unwrap();
    }
}

#[test]
fn the_readme_scenario_example_parses() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find("```toml\n").expect("a TOML example") + "```toml\n".len();
    let end = start + readme[start..].find("```").unwrap();
    let scenario = Scenario::parse(&readme[start..end]).unwrap();
    assert_eq!(scenario.steps(), 5000);
}
