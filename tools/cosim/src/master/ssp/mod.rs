//! SSP 1.0 closed loops: writes `target/ssp/ClosedLoop-<Plant>.ssp` (a `SystemStructure.ssd`
//! and the FMI 2.0 FMUs under `resources/`) and runs any such SSP file with the master's
//! importer.
//!
//! The written system: a plant component `plant` (CartPole or CartPoleRapier) and a controller
//! component `controller` (PrnnAbc); connections plant `x1`, `x2`, `x2_dot` to the controller's
//! inputs of the same names and controller `u` to plant `u`; parameter bindings for a regulation
//! from 0.2 rad with a 10 N bound (plant `x1_0` = 0.2 rad, controller `u_min` = -10 N,
//! `u_max` = 10 N); the unconnected inputs (the reference `x1d`, `x1d_dot`, `x1d_ddot` and the
//! plant's disturbance `d`) keep their start values 0 (upright, no disturbance). The default
//! experiment runs from 0 to 10 s; the communication step of 1 ms is given in the
//! Open Simulation Platform annotation (`osp:FixedStepMaster stepSize`) that libcosim reads, as
//! SSP 1.0 itself has no step size.
//!
//! The variant `target/ssp/ClosedLoop-<Plant>-MeasuredForce.ssp` ([`Variant::MeasuredForce`])
//! is the same system plus the connection plant `u_applied` (the force held over the last step,
//! a state without dependencies: no algebraic loop) to the controller's input `u_applied`, and
//! the controller binding `force_source` = 1 (the item `input`, as an `ssv:Integer`): the
//! estimator regresses on the force the plant measured instead of the controller's own last
//! command.
//!
//! The master's SSP run ([`run`]) is a fixed-step Jacobi scheme: at each communication point
//! `t = t0 + k h` it reads every connected output of every component, then sets every connected
//! input, then steps every component from `t` by `h`. A controller output with direct
//! feedthrough (`u` depends on `x1`, `x2` at the same instant) therefore sees the inputs set at
//! `t - h`: one step of delay on the plant-to-controller-to-plant path, as in libcosim.
//!
//! Algebraic loops (a cycle of connections through outputs with direct feedthrough) are
//! therefore handled, not refused: every loop is broken by that step of delay. In
//! initialization mode the connections are propagated as many times as there are connections,
//! which settles every chain; a loop is not iterated to a fixed point there, and the values it
//! holds after the last pass are the start of the run. A connection from a component to itself
//! is refused ([`parse_system_structure`]): it would feed a component's output to its own input a step late.
//!
//! The archive is read as hostile ([`inspect`]): before anything is unpacked, the SSP file, its
//! system structure, each component's FMU and the connections are checked within
//! [`Options::limits`] from the archive's bytes (a component whose source is not in the archive,
//! or lies outside it, is refused by name); each component's FMU is then loaded within the same
//! limits.
//!
//! Because of that delay the force the plant applies over `[t, t + h]` (the `u` read at `t`,
//! computed from the inputs of `t - h`) is not the command the controller remembers for its
//! estimator (its `u` at the inputs of `t`): in this scheme the two variants differ slightly,
//! and the measured-force one regresses on the force that actually acted. In the master's
//! scenario loop ([`crate::master`]), which reads `u` after setting the inputs, they are equal
//! and the two settings give the same bits.

pub mod write;

pub use fmi_import::ssp::*;
pub use write::*;

use crate::import::{Fmu, ImportLimits};
use anyhow::{ensure, Context, Result};
use std::path::Path;

/// How the master runs an SSP file.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// Stop time in s (default: the SSD's default experiment, else an error).
    pub stop_time: Option<f64>,
    /// Communication step in s (default: the SSD's OSP annotation, else an error).
    pub step_size: Option<f64>,
    /// No exchange before the first step: the connected inputs keep their start values during
    /// initialization and over the first step, and the first exchange happens at `t0 + h` (what
    /// fmpy.ssp does). Without it, the connections are propagated in initialization mode (each
    /// connection once per connection, in file order, so that chains settle) and at `t0`.
    pub no_initial_exchange: bool,
    /// The limits the SSP archive, its system structure and each component's FMU are held to.
    pub limits: ImportLimits,
    /// Show a progress bar (on stderr) over the communication points.
    pub progress: bool,
}

/// The record of an SSP run.
#[derive(Debug, Clone)]
pub struct SspRun {
    /// `time`, then `component.variable` of every connected variable: each connection's output
    /// and input, in connection order, without repeats.
    pub columns: Vec<String>,
    /// One row per communication point, `t0` to the stop time.
    pub rows: Vec<Vec<f64>>,
}

/// Runs the SSP archive `path` with the master's importer: unpacks it, loads each component's
/// FMU (FMI 2.0 or 3.0), enters initialization, applies the parameter bindings, exchanges the
/// connections (see [`Options::no_initial_exchange`]), exits initialization, then runs the
/// fixed-step Jacobi scheme of the module's documentation and records every connected variable
/// at every communication point (inputs as set at that point, outputs as read).
pub fn run(path: &Path, options: &Options) -> Result<SspRun> {
    let mut columns = Vec::new();
    let mut rows = Vec::new();
    run_with(
        path,
        options,
        &mut |c| {
            columns = c.to_vec();
            Ok(())
        },
        &mut |row| {
            rows.push(row.to_vec());
            Ok(())
        },
    )?;
    Ok(SspRun { columns, rows })
}

/// [`run`], handing the columns to `start` before the first row and each row to `row` as it is
/// made, so that a long run needs no memory for its rows (`prnn-cosim ssp` streams them to its
/// CSV file).
pub fn run_with(
    path: &Path,
    options: &Options,
    start: &mut dyn FnMut(&[String]) -> Result<()>,
    row: &mut dyn FnMut(&[f64]) -> Result<()>,
) -> Result<()> {
    // Everything is checked from the archive's bytes before anything is written or loaded.
    let bytes = crate::import::archive::read_file(path, &options.limits)?;
    let shown = path.display().to_string();
    let (ssd, _) = inspect(&bytes, &shown, &options.limits)?;
    let dir = crate::cleanup::TempFolder::new("ssp-")?;
    crate::import::archive::Archive::open(&bytes, &shown, &options.limits)?.unpack(dir.path())?;
    let t0 = ssd.start_time;
    let stop = options
        .stop_time
        .or(ssd.stop_time)
        .context("no stop time: the SSD has no DefaultExperiment stopTime; pass --stop-time")?;
    let h = options.step_size.or(ssd.step_size).context(
        "no step size: the SSD has no osp:FixedStepMaster stepSize annotation; pass --step-size",
    )?;
    ensure!(
        h > 0.0 && h.is_finite(),
        "step size {h} s: must be positive"
    );
    ensure!(
        stop >= t0,
        "stop time {stop} s lies before the start time {t0} s"
    );
    let steps = if stop > t0 {
        crate::scenario::whole_steps(stop - t0, h).with_context(|| format!("{}", path.display()))?
    } else {
        0
    };

    let fmus = ssd
        .components
        .iter()
        .map(|c| {
            Fmu::load_with(&dir.path().join(&c.source), &options.limits)
                .with_context(|| format!("component {} ({})", c.name, c.source))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut instances = Vec::new();
    for (c, fmu) in ssd.components.iter().zip(&fmus) {
        let mut i = fmu.instantiate(&c.name, false)?;
        i.enter_initialization(t0, Some(stop))?;
        for (name, text) in &c.parameters {
            fmu.parse_start(name, text)
                .and_then(|value| i.set_start(name, &value))
                .with_context(|| format!("component {}: parameter binding {name}", c.name))?;
        }
        instances.push(i);
    }
    // Value references of each connection's ends.
    let links = ssd
        .connections
        .iter()
        .map(|c| {
            let out = fmus[c.from].variable(&c.output).with_context(|| {
                format!(
                    "connection from {}.{}",
                    ssd.components[c.from].name, c.output
                )
            })?;
            let inp = fmus[c.to].variable(&c.input).with_context(|| {
                format!("connection to {}.{}", ssd.components[c.to].name, c.input)
            })?;
            Ok((out.vr, inp.vr))
        })
        .collect::<Result<Vec<_>>>()?;
    let read = |instances: &mut Vec<crate::import::Instance<'_>>| -> Result<Vec<f64>> {
        ssd.connections
            .iter()
            .zip(&links)
            .map(|(c, &(vr, _))| {
                let mut v = [0.0];
                instances[c.from].get_real(&[vr], &mut v)?;
                Ok(v[0])
            })
            .collect()
    };
    let write = |instances: &mut Vec<crate::import::Instance<'_>>, values: &[f64]| {
        for ((c, &(_, vr)), &v) in ssd.connections.iter().zip(&links).zip(values) {
            instances[c.to].set_real(&[vr], &[v])?;
        }
        anyhow::Ok(())
    };
    if !options.no_initial_exchange {
        for _ in 0..ssd.connections.len() {
            let values = read(&mut instances).context("exchange in initialization mode")?;
            write(&mut instances, &values)?;
        }
    }
    for i in &mut instances {
        i.exit_initialization()?;
    }

    // Columns: each connection's output and input, without repeats.
    let mut columns = vec!["time".to_string()];
    let mut sources = Vec::new(); // for each column after time: (connection index)
    for (k, c) in ssd.connections.iter().enumerate() {
        for name in [
            format!("{}.{}", ssd.components[c.from].name, c.output),
            format!("{}.{}", ssd.components[c.to].name, c.input),
        ] {
            if !columns.contains(&name) {
                columns.push(name);
                sources.push(k);
            }
        }
    }
    let inputs_of = |instances: &mut Vec<crate::import::Instance<'_>>| -> Result<Vec<f64>> {
        ssd.connections
            .iter()
            .zip(&links)
            .map(|(c, &(_, vr))| {
                let mut v = [0.0];
                instances[c.to].get_real(&[vr], &mut v)?;
                Ok(v[0])
            })
            .collect()
    };
    // Whether each column after time is its connection's output (else its input).
    let is_output: Vec<bool> = columns[1..]
        .iter()
        .zip(&sources)
        .map(|(col, &conn)| {
            let c = &ssd.connections[conn];
            *col == format!("{}.{}", ssd.components[c.from].name, c.output)
        })
        .collect();
    let mut values = Vec::with_capacity(columns.len());
    start(&columns)?;
    let bar = (options.progress && steps >= 100_000).then(|| {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps, {elapsed} elapsed, eta {eta}",
            )
            .expect("a valid template"),
        );
        b
    });
    for k in 0..=steps {
        let t = t0 + k as f64 * h;
        let outputs = read(&mut instances).with_context(|| format!("at t = {t} s"))?;
        let exchange = k > 0 || !options.no_initial_exchange;
        if exchange {
            write(&mut instances, &outputs).with_context(|| format!("at t = {t} s"))?;
        }
        let inputs = inputs_of(&mut instances).with_context(|| format!("at t = {t} s"))?;
        values.clear();
        values.push(t);
        values.extend(is_output.iter().zip(&sources).map(|(&out, &conn)| {
            if out {
                outputs[conn]
            } else {
                inputs[conn]
            }
        }));
        row(&values)?;
        if let Some(b) = &bar {
            if k % 1000 == 0 {
                b.set_position(k);
            }
        }
        if k == steps {
            break;
        }
        for (i, c) in instances.iter_mut().zip(&ssd.components) {
            i.do_step(t, h)
                .with_context(|| format!("component {} at t = {t} s", c.name))?;
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_structure_reads_back() {
        let s = parse_system_structure(&system_structure("CartPole")).unwrap();
        assert_eq!(s.components.len(), 2);
        assert_eq!(s.components[0].source, "resources/CartPole.fmu");
        assert_eq!(
            s.components[0].parameters,
            vec![("x1_0".to_string(), "0.2".to_string())]
        );
        assert_eq!(
            s.components[1].parameters,
            vec![
                ("u_min".to_string(), "-10".to_string()),
                ("u_max".to_string(), "10".to_string())
            ]
        );
        assert_eq!(s.connections.len(), 4);
        assert_eq!(
            s.connections[3],
            Connection {
                from: 1,
                output: "u".into(),
                to: 0,
                input: "u".into()
            }
        );
        assert_eq!(s.stop_time, Some(10.0));
        assert_eq!(s.step_size, Some(1e-3));
    }

    #[test]
    fn the_measured_force_variant_adds_one_connection_and_one_binding() {
        for plant in ["CartPole", "CartPoleRapier"] {
            let command = parse_system_structure(&system_structure(plant)).unwrap();
            let xml = system_structure_of(plant, Variant::MeasuredForce);
            assert!(xml.contains(&format!("name=\"ClosedLoop-{plant}-MeasuredForce\"")));
            assert!(xml.contains("<ssv:Integer value=\"1\"/>"), "{xml}");
            let measured = parse_system_structure(&xml).unwrap();
            assert_eq!(measured.components[0], command.components[0]);
            let mut parameters = command.components[1].parameters.clone();
            parameters.push(("force_source".into(), "1".into()));
            assert_eq!(measured.components[1].parameters, parameters);
            assert_eq!(measured.connections[..4], command.connections[..]);
            assert_eq!(
                measured.connections[4..],
                [Connection {
                    from: 0,
                    output: "u_applied".into(),
                    to: 1,
                    input: "u_applied".into()
                }]
            );
            assert_eq!(
                (measured.start_time, measured.stop_time, measured.step_size),
                (command.start_time, command.stop_time, command.step_size)
            );
            // Exactly the connectors of the new connection are new.
            let connectors = |xml: &str| xml.matches("<ssd:Connector ").count();
            assert_eq!(connectors(&xml), connectors(&system_structure(plant)) + 2);
        }
    }

    #[test]
    fn unsupported_structures_are_refused() {
        let xml = system_structure("CartPole").replace(
            "<ssd:ParameterBinding>",
            "<ssd:ParameterBinding source=\"resources/p.ssv\">",
        );
        let e = parse_system_structure(&xml).unwrap_err();
        assert!(format!("{e:#}").contains("from a file"), "{e:#}");
        let xml =
            system_structure("CartPole").replace("endElement=\"plant\"", "endElement=\"nowhere\"");
        let e = parse_system_structure(&xml).unwrap_err();
        assert!(
            format!("{e:#}").contains("unknown element nowhere"),
            "{e:#}"
        );
    }
}
