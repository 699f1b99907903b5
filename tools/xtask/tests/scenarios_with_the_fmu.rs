//! The shipped scenarios through the packaged PrnnAbc.fmu with both plants, against the
//! project's requirements; scenario-file errors name the key; the measured force
//! (`force_source = input`) gives the command's results to the bit in the master's loops.

use prnn_abc::ForceSource;
use prnn_cosim::baselines::{
    controller_params, measured_force_input, ControlLaw, ControllerKind, ControllerPorts, SlaveLaw,
};
use prnn_cosim::import::Fmu;
use prnn_cosim::master::evaluate::{evaluate, Sample};
use prnn_cosim::master::run::{run_scenario, run_scenario_with_plant_fmu, with_starts, RunResult};
use prnn_cosim::master::{ClosedLoop, LoopPlant, Slave};
use prnn_cosim::scenario::{PlantKind, Scenario, StartValue};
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
        &[("c1".into(), StartValue::Integer(4))],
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
        &[("c9".into(), StartValue::Integer(4))],
        false,
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("c9"), "{err:#}");
}

#[test]
fn start_values_the_fmu_refuses_stop_the_run_with_the_fmus_message() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    let mut scenario = Scenario::load(&root().join("scenarios/regulation-0.2.toml")).unwrap();
    scenario
        .controller
        .insert("u_min".into(), StartValue::Real(20.0));
    let err = run_scenario(&fmu, &scenario, "bad", PlantKind::Analytic, &[], false).unwrap_err();
    let text = format!("{err:#}");
    // The FMU's own judgement of the set, as its fmi2ExitInitializationMode gives it.
    let mut instance = fmu.instantiate("direct", false).unwrap();
    instance.enter_initialization(0.0, Some(1.0)).unwrap();
    for (key, value) in &scenario.controller {
        instance.set_start(key, value).unwrap();
    }
    let direct = format!("{:#}", instance.exit_initialization().unwrap_err());
    let message = "invalid parameter u_max = 10: must be > u_min = 20";
    assert!(
        text.contains(message) && direct.contains(message),
        "{text} / {direct}"
    );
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
    let files = prnn_cosim::studies::demo::scenario_files(&root().join("scenarios")).unwrap();
    assert!(files.len() >= 7);
    for f in files {
        Scenario::load(&f).unwrap();
    }
}

#[test]
fn the_readme_scenario_example_parses() {
    // The master's guide carries the example scenario file.
    let readme = std::fs::read_to_string(root().join("tools/cosim/README.md")).unwrap();
    let start = readme.find("```toml\n").expect("a TOML example") + "```toml\n".len();
    let end = start + readme[start..].find("```").unwrap();
    let scenario = Scenario::parse(&readme[start..end]).unwrap();
    assert_eq!(scenario.steps(), 5000);
}

/// The bits of every row of a run.
fn bits(r: &RunResult) -> Vec<u64> {
    r.rows.iter().flatten().map(|v| v.to_bits()).collect()
}

/// The bits of every recorded sample of an evaluation.
fn sample_bits(s: &Sample) -> [u64; 10] {
    [
        s.t,
        s.reference.x1d,
        s.state.x1,
        s.state.x2,
        s.state.xc,
        s.state.vc,
        s.disturbance,
        s.command.u,
        s.command.u_raw,
        s.reference.x1d_dot,
    ]
    .map(f64::to_bits)
}

fn adaptation_pair() -> (Scenario, Scenario) {
    let dir = root().join("scenarios");
    let command = std::fs::read_to_string(dir.join("adaptation.toml")).unwrap();
    let measured = std::fs::read_to_string(dir.join("measured-force-adaptation.toml")).unwrap();
    // The measured-force scenario is adaptation with force_source = input (and its own
    // description), nothing else.
    let keep = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with("description = ") && !l.starts_with("force_source = "))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(keep(&measured), keep(&command));
    assert!(measured.contains("\nforce_source = \"input\""));
    (
        Scenario::parse(&command).unwrap(),
        Scenario::parse(&measured).unwrap(),
    )
}

#[test]
fn the_measured_force_scenario_gives_adaptations_results_to_the_bit() {
    let fmu = Fmu::load(fmu_path()).unwrap();
    let (command, measured) = adaptation_pair();
    let fed = |sc: &Scenario| {
        let params = controller_params(&sc.controller, None).unwrap();
        measured_force_input(&fmu, &params)
    };
    let force_source = |sc: &Scenario| {
        controller_params(&sc.controller, None)
            .unwrap()
            .force_source
    };
    assert_eq!(force_source(&measured), ForceSource::Input);
    assert_eq!(force_source(&command), ForceSource::Command);
    let u_applied = fmu.variable("u_applied").unwrap().vr;
    assert_eq!(fed(&measured), Some(u_applied));
    assert_eq!(fed(&command), None);
    // A --start override has the last word.
    let to = |v: StartValue| [("force_source".to_string(), v)];
    let command_1 = with_starts(&command, &to(StartValue::Integer(1))).unwrap();
    assert_eq!(fed(&command_1), Some(u_applied));
    let measured_command = with_starts(&measured, &to(StartValue::Item("command".into()))).unwrap();
    assert_eq!(fed(&measured_command), None);

    // `run` and `demo`: the built-in plants, and the packaged CartPole FMU as the plant.
    let plant_fmu = Fmu::load(&fmu_path().with_file_name("CartPole.fmu")).unwrap();
    for plant in PlantKind::ALL {
        let a = run_scenario(&fmu, &command, "command", plant, &[], false).unwrap();
        let b = run_scenario(&fmu, &measured, "measured", plant, &[], false).unwrap();
        assert_eq!(a.columns, b.columns);
        assert_eq!(a.rows.len(), 20_001);
        assert!(bits(&a) == bits(&b), "{plant:?}: the runs differ");
        assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics));
        let runs = [("command", &command), ("measured", &measured)].map(|(name, sc)| {
            run_scenario_with_plant_fmu(&fmu, &plant_fmu, sc, name, plant, &[], false).unwrap()
        });
        assert!(
            bits(&runs[0]) == bits(&runs[1]),
            "with the plant FMU: the runs differ"
        );
    }
    // `sweep` and `report`: every PRNN-ABC variant through the master's evaluation.
    for kind in ControllerKind::ALL {
        if kind.rls_mode().is_none() {
            continue;
        }
        let plants: &[PlantKind] = if kind == ControllerKind::PrnnAbc {
            &PlantKind::ALL
        } else {
            &[PlantKind::Analytic]
        };
        for &plant in plants {
            let record = |sc: &Scenario| {
                let mut samples = Vec::new();
                let o = evaluate(kind, Some(&fmu), sc, plant, false, &mut |s| {
                    samples.push(sample_bits(s))
                })
                .unwrap();
                (format!("{o:?}"), samples)
            };
            let (a, b) = (record(&command), record(&measured));
            assert_eq!(a.0, b.0, "{kind} {plant:?}");
            assert!(a.1 == b.1, "{kind} {plant:?}: the evaluations differ");
        }
    }
}

/// The FMU as a slave of the master's loop, with the measured force it is given replaced by
/// `edit` of it.
struct EditedForce<'a> {
    inner: prnn_cosim::import::Instance<'a>,
    u_applied: u32,
    edit: fn(f64) -> f64,
}

impl Slave for EditedForce<'_> {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> anyhow::Result<()> {
        let edited: Vec<f64> = vrs
            .iter()
            .zip(values)
            .map(|(&vr, &v)| {
                if vr == self.u_applied {
                    (self.edit)(v)
                } else {
                    v
                }
            })
            .collect();
        self.inner.set_real(vrs, &edited)
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> anyhow::Result<()> {
        self.inner.get_real(vrs, values)
    }
    fn do_step(&mut self, t: f64, h: f64) -> anyhow::Result<()> {
        self.inner.do_step(t, h)
    }
}

/// The final `theta2_hat` of the measured-force scenario on the analytic plant through the
/// master's loop, with the measured force the master sets replaced by `edit` of it.
fn final_theta2_with(fmu: &Fmu, scenario: &Scenario, edit: fn(f64) -> f64) -> f64 {
    let params = controller_params(&scenario.controller, None).unwrap();
    let u_applied = measured_force_input(fmu, &params).expect("the measured force is fed");
    let outputs = ["u".to_string(), "theta2_hat".to_string()];
    let ports = ControllerPorts::resolve(|n| Ok(fmu.variable(n)?.vr), &outputs)
        .unwrap()
        .with_u_applied(u_applied);
    let mut make = |first: &prnn_cosim::baselines::Measurement| {
        let mut instance = fmu.instantiate("edited", false)?;
        instance.enter_initialization(0.0, Some(scenario.stop_time))?;
        for (key, value) in &scenario.controller {
            instance.set_start(key, value)?;
        }
        let slave = EditedForce {
            inner: instance,
            u_applied,
            edit,
        };
        let mut law = SlaveLaw::new(slave, ports.clone(), true);
        law.set_inputs(first)?;
        law.slave_mut().inner.exit_initialization()?;
        Ok(Box::new(law) as Box<dyn ControlLaw + '_>)
    };
    let plant = LoopPlant::new(scenario, PlantKind::Analytic).unwrap();
    let run = ClosedLoop::with_law(
        "edited",
        &mut make,
        (params.u_min, params.u_max),
        false,
        scenario,
        plant,
        false,
    )
    .unwrap();
    let mut last = f64::NAN;
    run.run(&mut |p| {
        last = p.outputs[1];
        Ok(())
    })
    .unwrap();
    last
}

#[test]
fn the_estimator_takes_the_measured_force_the_master_sets() {
    // The control for the test above: with force_source = input the FMU does regress on the
    // u_applied the master sets (a wrong one moves the estimates), and a missing measurement
    // (NaN) falls back to the command.
    let fmu = Fmu::load(fmu_path()).unwrap();
    let (command, measured) = adaptation_pair();
    let r = run_scenario(&fmu, &command, "command", PlantKind::Analytic, &[], false).unwrap();
    let expected = *r.column("theta2_hat").unwrap().last().unwrap();
    assert_eq!(
        final_theta2_with(&fmu, &measured, |u| u).to_bits(),
        expected.to_bits()
    );
    assert_eq!(
        final_theta2_with(&fmu, &measured, |_| f64::NAN).to_bits(),
        expected.to_bits()
    );
    let wrong = final_theta2_with(&fmu, &measured, |u| 0.5 * u);
    assert!(
        (wrong - expected).abs() > 1e-3 * expected.abs(),
        "{wrong} against {expected}"
    );
}
