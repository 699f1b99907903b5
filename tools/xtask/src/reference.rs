//! Reference results inside each FMU, as the Modelica Reference FMUs ship them (FMI-LS-REF
//! 1.0.0-alpha.1): `extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml` names `<Model>_in.csv`
//! (the inputs of the default experiment) and `<Model>_out.csv` (its result).
//!
//! The inputs are recorded from a closed loop so that they move: the controller PrnnAbc at its
//! default parameters (10 N bound, the informed estimator) regulates the analytic cart-pole from
//! x1 = 0.2 rad for the default experiment (1 s at 1 ms). The controller's input file holds the
//! plant's `x1` (rad), `x2` (rad/s) and `x2_dot` (rad/s^2) of that loop; the plants' input file
//! holds its force `u` (N). Each result is the FMU's own default experiment (default start
//! values, 0 to 1 s at 1 ms) driven by its input file, run by the master's open-loop importer in
//! the order of fmpy and fmusim ([`open_loop::Recording::Importer`]: the inputs of `t_n` set,
//! the step taken, the row of `t_(n+1)` read), so that both reproduce it to the bit.

use anyhow::{Context, Result};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_cosim::import::Fmu;
use prnn_cosim::master::open_loop::{self, InputTable};

/// The folder of the FMI-LS-REF files inside an FMU.
pub const LS_REF_DIR: &str = "extra/org.fmi-standard.fmi-ls-ref";

/// Stop time of the default experiment of every FMU, in s.
pub const STOP_TIME: f64 = 1.0;
/// Communication step of the default experiment, in s.
pub const STEP_SIZE: f64 = 1e-3;
/// Initial pole angle of the recorded regulation, in rad.
pub const X1_START: f64 = 0.2;

/// The signals of the recorded closed loop, one row per communication point.
#[derive(Debug, Clone, Default)]
pub struct ClosedLoopRecord {
    /// Communication points in s.
    pub time: Vec<f64>,
    /// Pole angle in rad.
    pub x1: Vec<f64>,
    /// Pole angular velocity in rad/s.
    pub x2: Vec<f64>,
    /// Pole angular acceleration in rad/s^2.
    pub x2_dot: Vec<f64>,
    /// The controller's force on the cart in N, applied from this point to the next.
    pub u: Vec<f64>,
}

/// Runs the regulation from `X1_START` with the controller FMU `controller` (its default
/// parameters) and the analytic plant (default parameters, 4 RK4 substeps) and records it.
pub fn record_closed_loop(controller: &Fmu) -> Result<ClosedLoopRecord> {
    let vr = |name: &str| -> Result<u32> { Ok(controller.variable(name)?.vr) };
    let in_vrs = [vr("x1")?, vr("x2")?, vr("x2_dot")?];
    let u_vr = [vr("u")?];
    let mut plant = AnalyticPlant::new(
        ModelParams::default(),
        CartPoleState {
            x1: X1_START,
            ..CartPoleState::default()
        },
        4,
    );
    let mut instance = controller.instantiate("reference-loop", false)?;
    instance.enter_initialization(0.0, Some(STOP_TIME))?;
    let inputs = |p: &AnalyticPlant| [p.x1(), p.x2(), p.x2_dot()];
    instance.set_real(&in_vrs, &inputs(&plant))?;
    instance.exit_initialization()?;
    let steps = (STOP_TIME / STEP_SIZE).round() as u64;
    let mut rec = ClosedLoopRecord::default();
    let mut u = [0.0];
    for k in 0..=steps {
        let t = k as f64 * STEP_SIZE;
        let x = inputs(&plant);
        instance.set_real(&in_vrs, &x)?;
        instance.get_real(&u_vr, &mut u)?;
        rec.time.push(t);
        rec.x1.push(x[0]);
        rec.x2.push(x[1]);
        rec.x2_dot.push(x[2]);
        rec.u.push(u[0]);
        if k < steps {
            plant.set_force(u[0]);
            plant.set_disturbance(0.0);
            plant.step(STEP_SIZE);
            instance
                .do_step(t, STEP_SIZE)
                .with_context(|| format!("reference loop at t = {t} s"))?;
        }
    }
    Ok(rec)
}

/// The input table of model `id`, one column per input of the FMU: `x1, x2, x2_dot` of the loop
/// and the reference `x1d, x1d_dot, x1d_ddot` (0: regulation) for the controller PrnnAbc; the
/// force `u` of the loop and the disturbance `d` (0) for a plant.
pub fn input_table(id: &str, rec: &ClosedLoopRecord) -> Result<InputTable> {
    let zero = vec![0.0; rec.time.len()];
    let (names, signals): (Vec<&str>, Vec<&Vec<f64>>) = if id == "PrnnAbc" {
        (
            vec!["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"],
            vec![&rec.x1, &rec.x2, &rec.x2_dot, &zero, &zero, &zero],
        )
    } else {
        (vec!["u", "d"], vec![&rec.u, &zero])
    };
    let mut columns = vec!["time".to_string()];
    columns.extend(names.iter().map(|s| s.to_string()));
    let rows = (0..rec.time.len())
        .map(|k| {
            let mut row = vec![rec.time[k]];
            row.extend(signals.iter().map(|s| s[k]));
            row
        })
        .collect();
    InputTable::new(columns, rows)
}

/// A CSV in the layout of the Reference FMUs: quoted header, `time` first, one row per point,
/// every number in its shortest exact decimal form.
pub fn csv_text(columns: &[String], rows: &[Vec<f64>]) -> String {
    let mut s = columns
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for row in rows {
        let line: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// The FMI-LS-REF manifest naming `<id>_in.csv` (role `testcase`: the stimuli of the default
/// experiment) and `<id>_out.csv` (role `result`).
pub fn manifest(id: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences
    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
    fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
    fmi-ls:fmi-ls-version="1.0.0-alpha.1"
    fmi-ls:fmi-ls-description="Layered Standard providing information on related files included in an FMU.">
    <Related type="text/csv" source="{id}_in.csv" role="testcase" description="Input of the default experiment (recorded from a closed-loop regulation from 0.2 rad)"/>
    <Related type="text/csv" source="{id}_out.csv" role="result" description="Output of the default experiment"/>
</fmiReferences>
"#
    )
}

/// The FMI-LS-REF files of `fmu` (model `id`) driven by `rec`: (path inside the FMU, contents).
pub fn reference_files(
    fmu: &Fmu,
    id: &str,
    rec: &ClosedLoopRecord,
) -> Result<Vec<(String, Vec<u8>)>> {
    let table = input_table(id, rec)?;
    let mut in_columns = vec!["time".to_string()];
    in_columns.extend(table.names.iter().cloned());
    let in_rows: Vec<Vec<f64>> = (0..rec.time.len())
        .map(|k| {
            let mut row = vec![rec.time[k]];
            let mut v = vec![0.0; table.names.len()];
            table.at(rec.time[k], &mut v);
            row.extend(v);
            row
        })
        .collect();
    let (columns, rows) = open_loop::run(
        fmu,
        &table,
        STOP_TIME,
        STEP_SIZE,
        &[],
        open_loop::Recording::Importer,
    )
    .with_context(|| format!("default experiment of {id}"))?;
    Ok(vec![
        (
            format!("{LS_REF_DIR}/fmi-ls-manifest.xml"),
            manifest(id).into_bytes(),
        ),
        (
            format!("{LS_REF_DIR}/{id}_in.csv"),
            csv_text(&in_columns, &in_rows).into_bytes(),
        ),
        (
            format!("{LS_REF_DIR}/{id}_out.csv"),
            csv_text(&columns, &rows).into_bytes(),
        ),
    ])
}
