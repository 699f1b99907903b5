//! Open-loop co-simulation of any FMI 2.0 or 3.0 Co-Simulation FMU with inputs from a CSV file,
//! in the order of calls that fmpy (`simulate_fmu`) and fmusim (the Reference FMUs' importer)
//! use, so that the three agree to the bit on the same FMU and input file.
//!
//! With [`Recording::Importer`] (the default), the inputs of the start time are set in
//! Initialization Mode and the first row is read after `ExitInitializationMode`; then each step
//! sets the inputs at its communication point `t_n`, calls `DoStep(t_n, h)` and reads the row of
//! `t_(n+1)`, whose outputs still see the inputs of `t_n` (held over the step). An output with
//! direct feedthrough therefore shows the input of the previous row. [`Recording::Sampled`]
//! sets the inputs of `t_n` and reads the outputs before the step: each row pairs the outputs
//! with the inputs of its own instant, which is what a sampled-data controller computes at
//! `t_n`.
//!
//! Continuous Real inputs are interpolated linearly between rows; discrete ones (Real with
//! variability discrete or tunable, Integer, Enumeration, Boolean) hold the value of the last row
//! at or before the time (before an event in Initialization Mode, after it in a step), as in
//! fmpy's `Input`.

use crate::import::{BaseType, Fmu, ImportedVariable, Instance};
use crate::scenario::StartValue;
use anyhow::{bail, Context, Result};

/// Two communication points closer than this, relative, are the same (fmpy's `math.isclose`).
const REL_TOL: f64 = 1e-9;

fn is_close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL_TOL * a.abs().max(b.abs())
}

/// The order of set, get and step at each communication point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Recording {
    /// As fmpy and fmusim: set the inputs of `t_n`, step, read the row of `t_(n+1)`.
    #[default]
    Importer,
    /// Set the inputs of `t_n`, read the row of `t_n`, then step.
    Sampled,
}

/// Input signals: a time column and one column per input, held constant outside the table.
pub struct InputTable {
    /// Input names (the CSV header without `time`).
    pub names: Vec<String>,
    times: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl InputTable {
    /// Builds a table from CSV columns (must start with `time`, increasing).
    pub fn new(columns: Vec<String>, rows: Vec<Vec<f64>>) -> Result<Self> {
        if columns.first().map(|c| c.trim_matches('"')) != Some("time") {
            bail!("the input CSV must start with a time column");
        }
        if rows.is_empty() {
            bail!("the input CSV has no rows");
        }
        let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        if let Some(k) = times.windows(2).position(|w| w[1] < w[0]) {
            bail!(
                "the input CSV's time column decreases at row {}: {} after {}",
                k + 2,
                times[k + 1],
                times[k]
            );
        }
        Ok(Self {
            names: columns[1..]
                .iter()
                .map(|c| c.trim_matches('"').to_string())
                .collect(),
            times,
            values: rows.into_iter().map(|r| r[1..].to_vec()).collect(),
        })
    }

    /// The inputs at `t`, every column linearly interpolated.
    pub fn at(&self, t: f64, out: &mut [f64]) {
        self.at_mixed(t, out, &vec![true; out.len()], true);
    }

    /// The inputs at `t`, as fmpy's `Input.interpolate` computes them: column `j` linearly
    /// interpolated if `continuous[j]` (`w0 v0 + (1 - w0) v1`, exact at a row's time), else held
    /// at the last row at or before `t` (`after_event`) or strictly before it. Before the first
    /// row the first row holds; after the last, the last. Of rows with equal times, a
    /// continuous column takes the last after an event and the first before it.
    pub fn at_mixed(&self, t: f64, out: &mut [f64], continuous: &[bool], after_event: bool) {
        let n = self.times.len();
        // The first row not before t (numpy's searchsorted, side left).
        let i0 = self.times.partition_point(|&x| x < t);
        if i0 == 0 {
            out.copy_from_slice(&self.values[0]);
            return;
        }
        if i0 == n {
            out.copy_from_slice(&self.values[n - 1]);
            return;
        }
        // Rows at t (to fmpy's tolerance), if any, run from i0 to last_at.
        let at_t = |k: usize| is_close(self.times[k], t);
        let mut last_at = i0;
        while last_at + 1 < n && at_t(last_at + 1) {
            last_at += 1;
        }
        let held = if at_t(i0) {
            if after_event {
                last_at
            } else {
                i0 - 1
            }
        } else {
            i0 - 1
        };
        for (j, o) in out.iter_mut().enumerate() {
            *o = if !continuous[j] {
                self.values[held][j]
            } else if at_t(i0) {
                self.values[if after_event { last_at } else { i0 }][j]
            } else {
                let (t0, t1) = (self.times[i0 - 1], self.times[i0]);
                let (v0, v1) = (self.values[i0 - 1][j], self.values[i0][j]);
                let w0 = (t1 - t) / (t1 - t0);
                w0 * v0 + (1.0 - w0) * v1
            };
        }
    }
}

/// How one CSV column is written to the FMU.
#[derive(Clone, Copy)]
enum Kind {
    Real,
    Integer,
    Boolean,
}

fn kind_of(v: &ImportedVariable) -> Option<Kind> {
    match v.base_type {
        BaseType::Real => Some(Kind::Real),
        BaseType::Integer | BaseType::Enumeration | BaseType::Int64 => Some(Kind::Integer),
        BaseType::Boolean => Some(Kind::Boolean),
        BaseType::String | BaseType::Other => None,
    }
}

/// Variables of one kind with their value references.
struct Group {
    kind: Kind,
    vrs: Vec<u32>,
    /// For inputs: the table columns of these variables.
    columns: Vec<usize>,
}

fn groups<'a>(vars: impl Iterator<Item = (usize, &'a ImportedVariable)>) -> Vec<Group> {
    let mut out = vec![
        Group {
            kind: Kind::Real,
            vrs: vec![],
            columns: vec![],
        },
        Group {
            kind: Kind::Integer,
            vrs: vec![],
            columns: vec![],
        },
        Group {
            kind: Kind::Boolean,
            vrs: vec![],
            columns: vec![],
        },
    ];
    for (column, v) in vars {
        if let Some(kind) = kind_of(v) {
            let g = &mut out[kind as usize];
            g.vrs.push(v.vr);
            g.columns.push(column);
        }
    }
    out.retain(|g| !g.vrs.is_empty());
    out
}

fn set_inputs(instance: &mut Instance<'_>, groups: &[Group], values: &[f64]) -> Result<()> {
    for g in groups {
        let vals = g.columns.iter().map(|&c| values[c]);
        match g.kind {
            Kind::Real => instance.set_real(&g.vrs, &vals.collect::<Vec<_>>())?,
            Kind::Integer => {
                let ints = vals
                    .map(|x| {
                        if x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX) {
                            Ok(x as i32)
                        } else {
                            Err(anyhow::anyhow!("{x} is not an integer"))
                        }
                    })
                    .collect::<Result<Vec<_>>>()?;
                instance.set_integer(&g.vrs, &ints)?
            }
            Kind::Boolean => {
                instance.set_boolean(&g.vrs, &vals.map(|x| x != 0.0).collect::<Vec<_>>())?
            }
        }
    }
    Ok(())
}

fn read_outputs(
    instance: &mut Instance<'_>,
    groups: &[Group],
    time: f64,
    width: usize,
) -> Result<Vec<f64>> {
    let mut row = vec![0.0; width + 1];
    row[0] = time;
    for g in groups {
        let n = g.vrs.len();
        let values: Vec<f64> = match g.kind {
            Kind::Real => {
                let mut y = vec![0.0; n];
                instance.get_real(&g.vrs, &mut y)?;
                y
            }
            Kind::Integer => {
                let mut y = vec![0; n];
                instance.get_integer(&g.vrs, &mut y)?;
                y.into_iter().map(f64::from).collect()
            }
            Kind::Boolean => {
                let mut y = vec![false; n];
                instance.get_boolean(&g.vrs, &mut y)?;
                y.into_iter().map(|b| f64::from(u8::from(b))).collect()
            }
        };
        for (&c, v) in g.columns.iter().zip(values) {
            row[c + 1] = v;
        }
    }
    Ok(row)
}

/// Runs `fmu` from 0 to `stop_time` with communication step `step_size` (s), inputs from
/// `inputs`, start values `starts`, in the order `recording`; returns the columns (time and
/// every Real, Integer, Enumeration and Boolean output; a Boolean as 0 or 1) and rows.
///
/// The communication points are `n h`, never a running sum. If `h` does not divide the stop
/// time (to 1e-9 relative), the last step is shorter and ends at the stop time, as in fmpy and
/// fmusim for FMUs that can handle variable steps.
pub fn run(
    fmu: &Fmu,
    inputs: &InputTable,
    stop_time: f64,
    step_size: f64,
    starts: &[(String, StartValue)],
    recording: Recording,
) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut columns = Vec::new();
    let mut rows = Vec::new();
    run_with(
        fmu,
        inputs,
        stop_time,
        step_size,
        starts,
        recording,
        &mut |c| {
            columns = c.to_vec();
            Ok(())
        },
        &mut |r| {
            rows.push(r.to_vec());
            Ok(())
        },
    )?;
    Ok((columns, rows))
}

/// [`run`], handing the columns to `start` once the FMU is initialized and each row to `row`
/// as it is made, so that a long run needs no memory for its rows (`prnn-cosim open-loop`
/// streams them to its CSV file).
#[allow(clippy::too_many_arguments)]
pub fn run_with(
    fmu: &Fmu,
    inputs: &InputTable,
    stop_time: f64,
    step_size: f64,
    starts: &[(String, StartValue)],
    recording: Recording,
    start: &mut dyn FnMut(&[String]) -> Result<()>,
    row: &mut dyn FnMut(&[f64]) -> Result<()>,
) -> Result<()> {
    if !(step_size.is_finite() && step_size > 0.0) {
        bail!("step size {step_size}: need a finite step size > 0");
    }
    if !(stop_time.is_finite() && stop_time > 0.0) {
        bail!("stop time {stop_time}: need a finite stop time > 0");
    }
    let mut input_vars = Vec::new();
    let mut continuous = Vec::new();
    for name in &inputs.names {
        let v = fmu
            .variable(name)
            .with_context(|| format!("input CSV column {name}"))?;
        let settable =
            v.causality == "input" || (v.causality == "parameter" && v.variability == "tunable");
        if !settable || kind_of(v).is_none() {
            bail!(
                "input CSV column {name}: not a Real, Integer, Enumeration or Boolean input (or \
                 tunable parameter) of the FMU (it is a {:?} {})",
                v.base_type,
                v.causality
            );
        }
        continuous.push(v.base_type == BaseType::Real && v.variability == "continuous");
        input_vars.push(v.clone());
    }
    let in_groups = groups(input_vars.iter().enumerate());
    let outputs: Vec<ImportedVariable> = fmu
        .with_causality("output")
        .filter(|v| kind_of(v).is_some())
        .cloned()
        .collect();
    let out_groups = groups(outputs.iter().enumerate());
    let width = outputs.len();
    let mut instance = fmu.instantiate("open-loop", true)?;
    instance.enter_initialization(0.0, Some(stop_time))?;
    for (k, v) in starts {
        instance.set_start(k, v)?;
    }
    let mut u = vec![0.0; input_vars.len()];
    inputs.at_mixed(0.0, &mut u, &continuous, false);
    set_inputs(&mut instance, &in_groups, &u)?;
    instance.exit_initialization()?;
    let mut columns = vec!["time".to_string()];
    columns.extend(outputs.iter().map(|v| v.name.clone()));
    start(&columns)?;
    if recording == Recording::Importer {
        row(&read_outputs(&mut instance, &out_groups, 0.0, width)?)?;
    }
    let mut time = 0.0;
    let mut n: u64 = 0;
    loop {
        let last = time > stop_time || is_close(time, stop_time);
        if last && recording == Recording::Importer {
            break;
        }
        inputs.at_mixed(time, &mut u, &continuous, true);
        set_inputs(&mut instance, &in_groups, &u)
            .with_context(|| format!("setting the inputs at t = {time} s"))?;
        if recording == Recording::Sampled {
            row(&read_outputs(&mut instance, &out_groups, time, width)?)?;
            if last {
                break;
            }
        }
        let planned = (n + 1) as f64 * step_size;
        let next = if planned > stop_time && !is_close(planned, stop_time) {
            stop_time
        } else {
            planned
        };
        instance
            .do_step(time, next - time)
            .with_context(|| format!("the step from t = {time} s"))?;
        time = next;
        if recording == Recording::Importer {
            row(&read_outputs(&mut instance, &out_groups, time, width)?)?;
        }
        if is_close(time, planned) {
            n += 1;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> InputTable {
        InputTable::new(
            vec!["time".into(), "a".into()],
            vec![
                vec![0.0, 0.0],
                vec![1.0, 2.0],
                vec![1.0, 5.0],
                vec![2.0, -1.0],
            ],
        )
        .unwrap()
    }

    #[test]
    fn continuous_inputs_interpolate_and_discrete_ones_hold_the_last_row() {
        let t = table();
        let mut v = [0.0];
        t.at_mixed(0.25, &mut v, &[true], true);
        assert_eq!(v[0], 0.5);
        t.at_mixed(0.25, &mut v, &[false], true);
        assert_eq!(v[0], 0.0);
        t.at_mixed(1.5, &mut v, &[true], true);
        assert_eq!(v[0], 2.0);
        t.at_mixed(7.0, &mut v, &[true], true);
        assert_eq!(v[0], -1.0);
    }

    #[test]
    fn rows_with_equal_times_are_an_event() {
        let t = table();
        let mut v = [0.0];
        // After the event the later row, before it the earlier one (continuous) or the row
        // before the event time (discrete).
        t.at_mixed(1.0, &mut v, &[true], true);
        assert_eq!(v[0], 5.0);
        t.at_mixed(1.0, &mut v, &[true], false);
        assert_eq!(v[0], 2.0);
        t.at_mixed(1.0, &mut v, &[false], true);
        assert_eq!(v[0], 5.0);
        t.at_mixed(1.0, &mut v, &[false], false);
        assert_eq!(v[0], 0.0);
    }
}
