//! `bench`: wall-clock cost of the pieces of a control period, as the median of repeated runs,
//! with ratios between them; the master's whole period on one thread against fmpy driving the same
//! FMU with a Python plant (`tools/scripts/bench_fmpy.py`), measured in the same run; and
//! optionally the wall time of a sweep on all cores.

use crate::import::Fmu;
use anyhow::{Context, Result};
use fmi_export::fmi2::api::*;
use fmi_export::fmi2::types::*;
use fmi_export::CoSimModel;
use plant_rapier::{RapierCartPole, RapierSettings};
use prnn_abc::backstepping::Reference;
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::{Controller, ControllerParams, Inputs};
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::CString;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Median time per iteration in ns of `repeats` runs of `n` iterations of `f`.
fn median_ns(repeats: usize, n: u64, mut f: impl FnMut(u64)) -> f64 {
    let mut samples: Vec<f64> = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            for k in 0..n {
                f(k);
            }
            start.elapsed().as_nanos() as f64 / n as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[repeats / 2]
}

fn inputs_at(k: u64) -> Inputs {
    let t = k as f64 * 1e-3;
    Inputs {
        x1: 0.1 * (3.0 * t).sin(),
        x2: 0.3 * (3.0 * t).cos(),
        x2_dot: 0.0,
        reference: Reference {
            x1d: 0.05 * t.sin(),
            x1d_dot: 0.05 * t.cos(),
            x1d_ddot: -0.05 * t.sin(),
        },
    }
}

/// The five Real inputs (x1, x2, x1d, x1d_dot, x1d_ddot) of period `k`.
fn input_values(k: u64) -> [f64; 5] {
    let i = inputs_at(k);
    let r = i.reference;
    [i.x1, i.x2, r.x1d, r.x1d_dot, r.x1d_ddot]
}

/// Runs the benchmarks and prints a table; `fmu` is the packaged FMU for the dlopen figure and
/// the master's period, `sweep` a sweep file to time on all cores, `python` an interpreter with
/// fmpy (default `.venv/bin/python` of the workspace, skipped if absent).
pub fn run(fmu: &Path, sweep: Option<&Path>, python: Option<&Path>) -> Result<()> {
    let fmu_path = fmu;
    let n = 200_000;
    let repeats = 7;
    let mut rows: Vec<(&str, f64)> = Vec::new();
    // A line on stderr per measurement as it is taken (the table follows on stdout).
    let progress = |what: &str| eprintln!("bench: measuring {}", what.trim());

    let mut c = Controller::new(ControllerParams::default())?;
    c.initialize(&inputs_at(0));
    progress("controller core: outputs + step (default estimator)");
    rows.push((
        "controller core: outputs + step (default estimator)",
        median_ns(repeats, n, |k| {
            let i = inputs_at(k);
            black_box(c.outputs(&i));
            c.step(&i, 1e-3);
        }),
    ));
    let mut inputs_only = 0.0;
    progress("  of which building the inputs");
    rows.push((
        "  of which building the inputs",
        median_ns(repeats, n, |k| {
            inputs_only += black_box(inputs_at(k)).x1;
        }),
    ));

    // The FMI functions in process: set 5 inputs, get u, do a step.
    let functions = fmi2CallbackFunctions::silent();
    let guid = CString::new(M::guid())?;
    let in_vrs = [0u32, 1, 3, 4, 5];
    // SAFETY: the FMI calling sequence with valid pointers.
    let fmi_ns = unsafe {
        let comp = fmi2Instantiate::<M>(
            c"bench".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            c"".as_ptr(),
            &functions,
            0,
            0,
        );
        fmi2SetupExperiment::<M>(comp, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode::<M>(comp);
        fmi2ExitInitializationMode::<M>(comp);
        let mut u = 0.0;
        let mut k0 = 0u64;
        let ns = median_ns(repeats, n, |_| {
            let x = input_values(k0);
            fmi2SetReal::<M>(comp, in_vrs.as_ptr(), 5, x.as_ptr());
            fmi2GetReal::<M>(comp, [10u32].as_ptr(), 1, &mut u);
            fmi2DoStep::<M>(comp, k0 as f64 * 1e-3, 1e-3, 1);
            k0 += 1;
        });
        fmi2FreeInstance::<M>(comp);
        ns
    };
    progress("FMI 2.0 functions in process: set 5, get u, doStep");
    rows.push(("FMI 2.0 functions in process: set 5, get u, doStep", fmi_ns));

    // The same period through the FMI 3.0 functions in process.
    // SAFETY: the FMI 3.0 calling sequence with valid pointers.
    let fmi3_ns = unsafe {
        use fmi_export::fmi3::api as f3;
        let inst = f3::fmi3InstantiateCoSimulation::<M>(
            c"bench".as_ptr(),
            guid.as_ptr(),
            std::ptr::null(),
            0,
            0,
            0,
            0,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        );
        f3::fmi3EnterInitializationMode::<M>(inst, 0, 0.0, 0.0, 0, 0.0);
        f3::fmi3ExitInitializationMode::<M>(inst);
        let (mut u, mut flag, mut last) = (0.0, 0u8, 0.0);
        let mut k0 = 0u64;
        let flags = &mut flag as *mut u8;
        let ns = median_ns(repeats, n, |_| {
            let x = input_values(k0);
            f3::fmi3SetFloat64::<M>(inst, in_vrs.as_ptr(), 5, x.as_ptr(), 5);
            f3::fmi3GetFloat64::<M>(inst, [10u32].as_ptr(), 1, &mut u, 1);
            let t = k0 as f64 * 1e-3;
            f3::fmi3DoStep::<M>(inst, t, 1e-3, 1, flags, flags, flags, &mut last);
            k0 += 1;
        });
        f3::fmi3FreeInstance::<M>(inst);
        ns
    };
    progress("FMI 3.0 functions in process: set 5, get u, doStep");
    rows.push((
        "FMI 3.0 functions in process: set 5, get u, doStep",
        fmi3_ns,
    ));

    // The packaged shared library through the importer (dlopen, C ABI, logger shim).
    let fmu = Fmu::load(fmu)?;
    let mut inst = fmu.instantiate("bench", false)?;
    inst.enter_initialization(0.0, None)?;
    inst.exit_initialization()?;
    let mut u = [0.0];
    let mut k0 = 0u64;
    let mut failed = false;
    let dl_ns = median_ns(repeats, n, |_| {
        let x = input_values(k0);
        failed |= inst.set_real(&in_vrs, &x).is_err();
        failed |= inst.get_real(&[10], &mut u).is_err();
        failed |= inst.do_step(k0 as f64 * 1e-3, 1e-3).is_err();
        k0 += 1;
    });
    anyhow::ensure!(!failed, "an FMI call failed during the benchmark");
    progress("PrnnAbc.so (FMI 2.0) through the importer: set 5, get u, doStep");
    rows.push((
        "PrnnAbc.so (FMI 2.0) through the importer: set 5, get u, doStep",
        dl_ns,
    ));
    // The FMI 3.0 FMU packaged beside the FMI 2.0 one (`<dir>/fmi3/`), if there is one.
    let fmu3_path = fmu_path
        .parent()
        .unwrap_or(Path::new("."))
        .join("fmi3")
        .join("PrnnAbc.fmu");
    if fmu3_path.is_file() {
        let fmu3 = Fmu::load(&fmu3_path)?;
        let mut inst = fmu3.instantiate("bench3", false)?;
        inst.enter_initialization(0.0, None)?;
        inst.exit_initialization()?;
        let mut k0 = 0u64;
        let ns = median_ns(repeats, n, |_| {
            let x = input_values(k0);
            failed |= inst.set_real(&in_vrs, &x).is_err();
            failed |= inst.get_real(&[10], &mut u).is_err();
            failed |= inst.do_step(k0 as f64 * 1e-3, 1e-3).is_err();
            k0 += 1;
        });
        anyhow::ensure!(!failed, "an FMI 3.0 call failed during the benchmark");
        progress("PrnnAbc.so (FMI 3.0) through the importer: set 5, get u, doStep");
        rows.push((
            "PrnnAbc.so (FMI 3.0) through the importer: set 5, get u, doStep",
            ns,
        ));
    }

    let x0 = CartPoleState {
        x1: 0.1,
        ..CartPoleState::default()
    };
    let mut analytic = AnalyticPlant::new(ModelParams::default(), x0, 4);
    progress("analytic plant step (RK4, 4 substeps)");
    rows.push((
        "analytic plant step (RK4, 4 substeps)",
        median_ns(repeats, n, |k| {
            analytic.set_force(if k % 2 == 0 { 0.1 } else { -0.1 });
            analytic.step(1e-3);
        }),
    ));
    let mut rapier = RapierCartPole::new(ModelParams::default(), x0, RapierSettings::default());
    progress("rapier plant step (dt 1 ms, 4 substeps)");
    rows.push((
        "rapier plant step (dt 1 ms, 4 substeps)",
        median_ns(repeats, n / 10, |k| {
            rapier.set_force(if k % 2 == 0 { 0.1 } else { -0.1 });
            rapier.step(1e-3);
        }),
    ));

    println!(
        "{:<66} {:>10} {:>9}",
        "per control period (1 ms)", "ns", "x core"
    );
    let core = rows[0].1;
    for (name, ns) in &rows {
        println!("{name:<66} {ns:>10.1} {:>9.2}", ns / core);
    }
    let rapier_ns = rows.last().map_or(f64::NAN, |r| r.1);
    println!(
        "real-time factor of a closed loop with the packaged FMU and the rapier plant: {:.0}x",
        1e6 / (dl_ns + rapier_ns)
    );
    black_box(inputs_only);

    let master_us = master_period_us(&fmu)?;
    println!(
        "master period on one thread (PrnnAbc.so + analytic plant, 10 s regulation runs): {master_us:.3} us"
    );
    let python = python
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new(".venv/bin/python").to_path_buf());
    if python.exists() {
        let fmpy_us = fmpy_period_us(&python, fmu_path, 20_000)?;
        println!(
            "fmpy driving the same FMU with a Python plant (RK4, 4 substeps): {fmpy_us:.3} us per period; the master is {:.0}x faster",
            fmpy_us / master_us
        );
    } else {
        println!(
            "fmpy comparison skipped: no {} (set up the venv)",
            python.display()
        );
    }
    if let Some(file) = sweep {
        let sw = crate::studies::sweep::Sweep::load(file)?;
        let out = crate::cleanup::TempFolder::new("bench-sweep-")?;
        let options = crate::studies::sweep::Options {
            threads: None,
            shard: None,
            fmu: Some(fmu_path.to_path_buf()),
            progress: false,
            resume: false,
            run_timeout: None,
        };
        let s = crate::studies::sweep::run(&sw, out.path(), &options)?;
        println!(
            "sweep {}: {} runs, {} periods in {:.2} s on {} threads ({:.3} us per period per thread)",
            file.display(),
            s.runs,
            s.periods,
            s.wall_time_s,
            s.threads,
            s.wall_time_s * s.threads as f64 / s.periods as f64 * 1e6
        );
    }
    Ok(())
}

/// Wall time per control period in us of the master running PRNN-ABC through the packaged
/// library with the analytic plant (RK4, 4 substeps) on one thread: the median of 5 rounds of
/// 10 runs of 10 s from x1(0) = 0.2 rad.
pub fn master_period_us(fmu: &Fmu) -> Result<f64> {
    use crate::baselines::ControllerKind;
    let sw = crate::studies::sweep::Sweep::parse(
        "[parameters]\nx1 = 0.2\nstop_time = 10.0\ncontroller = \"prnn-abc-no-rls\"\n",
    )?;
    let (_, plant, scenario) = sw.scenario(0)?;
    let mut samples = Vec::new();
    for _ in 0..5 {
        let start = Instant::now();
        let mut periods = 0;
        for _ in 0..10 {
            let o = crate::master::evaluate::evaluate(
                ControllerKind::PrnnAbcNoRls,
                Some(fmu),
                &scenario,
                plant,
                true,
                &mut |_| {},
            )?;
            anyhow::ensure!(!o.fell, "the bench run did not balance");
            periods += o.periods;
        }
        samples.push(start.elapsed().as_secs_f64() / periods as f64 * 1e6);
    }
    samples.sort_by(f64::total_cmp);
    Ok(samples[2])
}

/// `tools/scripts/bench_fmpy.py`: fmpy driving an FMU with a Python plant.
const BENCH_FMPY: &str = include_str!("../../../scripts/bench_fmpy.py");

/// Microseconds per period of fmpy driving `fmu` with a Python plant (`bench_fmpy.py`).
pub fn fmpy_period_us(python: &Path, fmu: &Path, periods: u64) -> Result<f64> {
    use anyhow::Context;
    // The script travels inside the binary, so that an installed prnn-cosim needs no checkout.
    let dir = crate::cleanup::TempFolder::new("bench-fmpy-")?;
    let script = dir.path().join("bench_fmpy.py");
    std::fs::write(&script, BENCH_FMPY)?;
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(fmu)
        .arg(periods.to_string())
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    anyhow::ensure!(
        out.status.success(),
        "bench_fmpy.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    v["us_per_period"]
        .as_f64()
        .context("bench_fmpy.py printed no us_per_period")
}

/// The performance anchors: a hand-written C period of the law (`ref_law.c`), the same period
/// through an unpacked FMI 2.0 PrnnAbc FMU's C ABI (`fmu_period.c`), and an fmpy closed loop
/// (`fmpy_loop.py`), each printing its time per control period. [`anchors`] compiles the C
/// pair with the system's C compiler, runs them alternately and compares their medians with the
/// packaged FMU and with the whole sweep command.
pub const ANCHOR_FILES: [&str; 3] = ["ref_law.c", "fmu_period.c", "fmpy_loop.py"];

/// The first number in `text` that is followed by `unit` (e.g. `" ns"`), or, with `unit`
/// empty, the last number in it.
fn number_in(text: &str, unit: &str) -> Option<f64> {
    let mut found = None;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let start = i;
        while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
            i += 1;
        }
        if i > start {
            if let Ok(v) = text[start..i].parse::<f64>() {
                if unit.is_empty() {
                    found = Some(v);
                } else if text[i..].starts_with(unit) {
                    return Some(v);
                }
            }
        } else {
            i += 1;
        }
    }
    found
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `program` with `args` (and `env`), returning its standard output; fails with the
/// program's own message.
fn output_of(program: &Path, args: &[&std::ffi::OsStr], env: &[(&str, &str)]) -> Result<String> {
    let out = std::process::Command::new(program)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .with_context(|| format!("running {}", program.display()))?;
    anyhow::ensure!(
        out.status.success(),
        "{} failed: {}",
        program.display(),
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Measures, in one run, `rounds` alternating rounds of the C reference law, the FMI 2.0 FMU
/// `fmu` through `fmu_period.c`, the whole command `prnn-cosim sweep SWEEP --threads 1` (process
/// start, unpacking and instantiation included) per period and the fmpy loop of `dir` with
/// `python` (if given): medians, and the ratios FMU / C law and fmpy / sweep command as the
/// median of the rounds' ratios. Prints a table.
pub fn anchors(
    dir: &Path,
    fmu: &Path,
    sweep: &Path,
    python: Option<&Path>,
    rounds: usize,
) -> Result<()> {
    for f in ANCHOR_FILES {
        anyhow::ensure!(
            dir.join(f).is_file(),
            "--anchors {}: no {f} there (the folder must hold {})",
            dir.display(),
            ANCHOR_FILES.join(", ")
        );
    }
    let work = crate::cleanup::TempFolder::new("anchors-")?;
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    let compile = |src: &str, exe: &str, libs: &[&str]| -> Result<std::path::PathBuf> {
        let out = work.path().join(exe);
        let status = std::process::Command::new(&cc)
            .arg("-O2")
            .arg("-o")
            .arg(&out)
            .arg(dir.join(src))
            .args(libs)
            .status()
            .with_context(|| format!("running the C compiler {cc:?} on {src}"))?;
        anyhow::ensure!(
            status.success(),
            "compiling {} failed",
            dir.join(src).display()
        );
        Ok(out)
    };
    let reference = compile("ref_law.c", "ref_law", &["-lm"])?;
    let harness = compile("fmu_period.c", "fmu_period", &["-lm", "-ldl"])?;
    let imported = Fmu::load(fmu)?;
    anyhow::ensure!(
        imported.version == crate::import::FmiVersion::V2,
        "{}: the C harness drives an FMI 2.0 FMU",
        fmu.display()
    );
    let unpacked = imported.unpacked_dir().as_os_str().to_owned();
    let token = imported.token.clone();
    let exe = std::env::current_exe()?;
    let out_dir = work.path().join("sweep");
    // The whole sweep command, as a user runs it: wall time per period.
    let sweep_command = || -> Result<(f64, f64)> {
        let start = Instant::now();
        output_of(
            &exe,
            &[
                "sweep".as_ref(),
                sweep.as_os_str(),
                "--threads".as_ref(),
                "1".as_ref(),
                "--fmu".as_ref(),
                fmu.as_os_str(),
                "--out".as_ref(),
                out_dir.as_os_str(),
            ],
            &[],
        )?;
        let wall = start.elapsed().as_secs_f64();
        let periods = periods_in(&out_dir.join("runs.csv"))?;
        Ok((wall * 1e6 / periods, periods))
    };
    // Every round runs the four anchors one after the other, so that the machine's drift (its
    // other load, its clock) falls on all of them alike; the ratios are taken per round.
    let (mut c_ns, mut fmu_ns, mut sweep_us, mut fmpy_us) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut periods = 0.0;
    for round in 0..rounds {
        eprintln!("anchors: round {} of {rounds}", round + 1);
        let text = output_of(&reference, &[], &[])?;
        c_ns.push(number_in(&text, " ns").context("ref_law.c printed no ns figure")?);
        let args = [unpacked.as_os_str(), std::ffi::OsStr::new(&token)];
        let text = output_of(&harness, &args, &[("PERIODS", "5000000")])?;
        fmu_ns.push(number_in(&text, " ns").context("fmu_period.c printed no ns figure")?);
        let (us, n) = sweep_command()?;
        sweep_us.push(us);
        periods = n;
        if let Some(python) = python {
            let text = output_of(
                python,
                &[dir.join("fmpy_loop.py").as_os_str(), fmu.as_os_str()],
                &[],
            )?;
            fmpy_us.push(number_in(&text, "").context("fmpy_loop.py printed no figure")?);
        }
    }
    let per_round =
        |num: &[f64], den: &[f64]| median(num.iter().zip(den).map(|(n, d)| n / d).collect());
    let (c, f, sw) = (
        median(c_ns.clone()),
        median(fmu_ns.clone()),
        median(sweep_us.clone()),
    );
    println!(
        "anchors in {}, {rounds} alternating rounds, medians (range); ratios as the median of \
         the rounds' ratios:",
        dir.display()
    );
    println!(
        "  C reference law (ref_law.c)                       {c:>8.1} ns per period ({})",
        spread(&c_ns, 1)
    );
    println!(
        "  {} through the C ABI (fmu_period.c) {f:>8.1} ns per period ({}): {:.2}x the C law \
         (target 1.5x)",
        fmu.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        spread(&fmu_ns, 1),
        per_round(&fmu_ns, &c_ns)
    );
    println!(
        "  prnn-cosim sweep {} --threads 1, whole command  {sw:>8.3} us per period \
         ({periods:.0} periods; {} us)",
        sweep.display(),
        spread(&sweep_us, 3)
    );
    if !fmpy_us.is_empty() {
        println!(
            "  fmpy loop (fmpy_loop.py)                          {:>8.3} us per period ({}): the \
             sweep command is {:.0}x faster (target 50x)",
            median(fmpy_us.clone()),
            spread(&fmpy_us, 1),
            per_round(&fmpy_us, &sweep_us)
        );
    }
    Ok(())
}

/// `min-max` of figures, to `decimals` decimals.
fn spread(v: &[f64], decimals: usize) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(0.0, f64::max);
    format!("{lo:.decimals$}-{hi:.decimals$}")
}

/// The sum of the `periods` column of a sweep's runs.csv.
fn periods_in(runs_csv: &Path) -> Result<f64> {
    let mut reader = csv::Reader::from_path(runs_csv)
        .with_context(|| format!("reading {}", runs_csv.display()))?;
    let k = reader
        .headers()?
        .iter()
        .position(|c| c == "periods")
        .context("runs.csv has no periods column")?;
    let mut periods = 0.0;
    for record in reader.records() {
        let record = record?;
        periods += record[k]
            .parse::<f64>()
            .with_context(|| format!("{}: periods = {:?}", runs_csv.display(), &record[k]))?;
    }
    Ok(periods)
}

/// The Python of the working directory's venv (`.venv/bin/python`), if it exists.
pub fn default_python() -> Option<std::path::PathBuf> {
    let p = Path::new(".venv/bin/python").to_path_buf();
    p.exists().then_some(p)
}
