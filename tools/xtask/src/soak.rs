//! The soak test: a very long closed loop through the FMI functions of PrnnAbc (in process) with
//! the analytic plant, a bounded persistently exciting reference, a sine disturbance and a wrong
//! initial model, checking at every period that the outputs are finite and the force bounded,
//! and every million periods that the estimates are physical and the covariance bounded.

use anyhow::{bail, ensure, Result};
use fmi_export::fmi2::api::*;
use fmi_export::fmi2::types::*;
use fmi_export::CoSimModel;
use indicatif::{ProgressBar, ProgressStyle};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::CString;

/// What a soak run found.
#[derive(Debug, Clone, Copy, Default)]
pub struct SoakReport {
    /// Control periods run.
    pub periods: u64,
    /// Simulated time in s.
    pub simulated_seconds: f64,
    /// Largest |x1| in rad.
    pub max_abs_x1: f64,
    /// Largest |u| in N.
    pub max_abs_u: f64,
    /// Smallest and largest theta2_hat seen at the checkpoints, in 1/m.
    pub theta2_range: (f64, f64),
    /// Smallest and largest theta3_hat seen at the checkpoints, in 1/(kg m).
    pub theta3_range: (f64, f64),
    /// Largest covariance trace seen at the checkpoints.
    pub max_covariance_trace: f64,
    /// Wall-clock time in s.
    pub wall_seconds: f64,
}

/// Runs `periods` control periods of 1 ms.
pub fn soak(periods: u64) -> Result<SoakReport> {
    let h = 1e-3;
    let functions = fmi2CallbackFunctions::silent();
    let guid = CString::new(M::guid())?;
    let var = |n: &str| {
        M::variable_by_name(n)
            .map(|v| v.vr)
            .expect("a table variable")
    };
    let inputs = [
        var("x1"),
        var("x2"),
        var("x1d"),
        var("x1d_dot"),
        var("x1d_ddot"),
    ];
    let outputs = [
        var("u"),
        var("theta2_hat"),
        var("theta3_hat"),
        var("phi"),
        var("V"),
    ];
    let (u_min, u_max) = (-10.0, 10.0);
    let mut plant = AnalyticPlant::new(
        ModelParams::default(),
        CartPoleState {
            x1: 0.1,
            ..CartPoleState::default()
        },
        1,
    );
    let started = std::time::Instant::now();
    let mut report = SoakReport {
        theta2_range: (f64::INFINITY, f64::NEG_INFINITY),
        theta3_range: (f64::INFINITY, f64::NEG_INFINITY),
        ..SoakReport::default()
    };
    // SAFETY: the calls follow the FMI 2.0 calling sequence with valid pointers.
    unsafe {
        let c = fmi2Instantiate::<M>(
            c"soak".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            c"".as_ptr(),
            &functions,
            0,
            0,
        );
        ensure!(!c.is_null(), "fmi2Instantiate failed");
        let ok = |s: fmi2Status, what: &str| {
            if s == FMI2_OK {
                Ok(())
            } else {
                bail!("{what} returned {s}")
            }
        };
        ok(
            fmi2SetupExperiment::<M>(c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2SetupExperiment",
        )?;
        ok(
            fmi2EnterInitializationMode::<M>(c),
            "fmi2EnterInitializationMode",
        )?;
        // A model 1.3 times too heavy and long, adapted by the default estimator (informed).
        let model = [var("m_c"), var("m"), var("l")];
        ok(
            fmi2SetReal::<M>(c, model.as_ptr(), 3, [1.3, 0.13, 0.65].as_ptr()),
            "fmi2SetReal",
        )?;
        ok(
            fmi2SetReal::<M>(c, inputs.as_ptr(), 1, [0.1].as_ptr()),
            "fmi2SetReal",
        )?;
        ok(
            fmi2ExitInitializationMode::<M>(c),
            "fmi2ExitInitializationMode",
        )?;
        let bar = ProgressBar::new(periods);
        bar.set_style(ProgressStyle::with_template(
            "{bar:40} {pos}/{len} periods {per_sec} eta {eta}",
        )?);
        let mut y = [0.0; 5];
        for k in 0..periods {
            let t = k as f64 * h;
            // Bounded and persistently exciting: three incommensurate sines, 0.1 rad at most.
            let w = [0.7, 1.9, 4.3];
            let a = [0.05, 0.03, 0.02];
            let mut r = [0.0; 3];
            for i in 0..3 {
                r[0] += a[i] * (w[i] * t).sin();
                r[1] += a[i] * w[i] * (w[i] * t).cos();
                r[2] -= a[i] * w[i] * w[i] * (w[i] * t).sin();
            }
            let x = [plant.x1(), plant.x2(), r[0], r[1], r[2]];
            ok(
                fmi2SetReal::<M>(c, inputs.as_ptr(), 5, x.as_ptr()),
                "fmi2SetReal",
            )?;
            ok(
                fmi2GetReal::<M>(c, outputs.as_ptr(), 5, y.as_mut_ptr()),
                "fmi2GetReal",
            )?;
            ensure!(
                y.iter().all(|v| v.is_finite()),
                "non-finite output {y:?} at period {k}"
            );
            ensure!(
                (u_min..=u_max).contains(&y[0]),
                "u = {} outside the bound at period {k}",
                y[0]
            );
            report.max_abs_u = report.max_abs_u.max(y[0].abs());
            report.max_abs_x1 = report.max_abs_x1.max(plant.x1().abs());
            ensure!(
                plant.x1().abs() < 1.0,
                "the pole fell (x1 = {}) at period {k}",
                plant.x1()
            );
            plant.set_force(y[0]);
            plant.set_disturbance(0.1 * (2.0 * t).sin());
            plant.step(h);
            ok(fmi2DoStep::<M>(c, t, h, 1), "fmi2DoStep")?;
            if k % 1_000_000 == 0 || k + 1 == periods {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                ok(fmi2GetFMUstate::<M>(c, &mut state), "fmi2GetFMUstate")?;
                let mut size = 0;
                ok(fmi2SerializedFMUstateSize::<M>(c, state, &mut size), "size")?;
                let mut buf = vec![0u8; size];
                ok(
                    fmi2SerializeFMUstate::<M>(c, state, buf.as_mut_ptr().cast(), size),
                    "serialize",
                )?;
                ok(fmi2FreeFMUstate::<M>(c, &mut state), "fmi2FreeFMUstate")?;
                let snapshot = fmi_export::snapshot::deserialize::<M>(&buf, 2)
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                let ctrl = snapshot.model.controller.expect("initialized");
                let th = ctrl.rls.theta;
                let trace = ctrl.rls.cov.trace();
                ensure!(
                    th.iter().all(|v| v.is_finite() && *v > 0.0),
                    "non-physical estimates {th:?}"
                );
                // The covariance's trace never exceeds its initial one (p0 for each adapted
                // parameter: the bound of the estimator's covariance).
                let fresh = prnn_abc::rls::Rls::new(ctrl.params.rls, ctrl.params.model.theta());
                let initial = fresh.cov.trace();
                ensure!(
                    trace.is_finite() && trace <= initial * (1.0 + 1e-12),
                    "covariance trace {trace} above its initial {initial}"
                );
                // In the informed mode the identification filter's covariance never exceeds its
                // initial trace either: the parameters' block only shrinks and the jump test
                // raises d_i's variance to p0 at most. (The other modes do not run that filter.)
                if ctrl.params.rls.mode == prnn_abc::rls::RlsMode::Informed {
                    let ident = ctrl.rls.ident.cov.trace();
                    let initial = fresh.ident.cov.trace();
                    ensure!(
                        ident.is_finite() && ident <= initial * (1.0 + 1e-12),
                        "identification covariance trace {ident} above its initial {initial}"
                    );
                }
                report.theta2_range = (
                    report.theta2_range.0.min(th[1]),
                    report.theta2_range.1.max(th[1]),
                );
                report.theta3_range = (
                    report.theta3_range.0.min(th[2]),
                    report.theta3_range.1.max(th[2]),
                );
                report.max_covariance_trace = report.max_covariance_trace.max(trace);
                bar.set_position(k);
            }
        }
        bar.finish_and_clear();
        fmi2FreeInstance::<M>(c);
    }
    report.periods = periods;
    report.simulated_seconds = periods as f64 * h;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}
