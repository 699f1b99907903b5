//! Criterion benchmark of one control period (1 ms): the controller core against the same period
//! through the FMI 2.0 and FMI 3.0 functions in process (the five inputs in one set call, `u` in
//! one get call, one step). `cargo xtask bench` prints the same figures with ratios, and adds the
//! packaged shared library through the importer. A second group times the core's period with
//! each adapting estimator.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fmi_export::fmi2::api as f2;
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::api as f3;
use fmi_export::CoSimModel;
use prnn_abc::backstepping::Reference;
use prnn_abc::rls::RlsMode;
use prnn_abc::{Controller, ControllerParams, Inputs};
use prnn_abc_fmu::PrnnAbcModel as M;
use std::ffi::CString;

/// The inputs of period `k`: a slow oscillation around upright and a sine reference.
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

fn values_at(k: u64) -> [f64; 5] {
    let i = inputs_at(k);
    let r = i.reference;
    [i.x1, i.x2, r.x1d, r.x1d_dot, r.x1d_ddot]
}

const IN_VRS: [u32; 5] = [0, 1, 3, 4, 5];

fn period(c: &mut Criterion) {
    let mut group = c.benchmark_group("control period");

    let mut ctrl = Controller::new(ControllerParams::default()).unwrap();
    ctrl.initialize(&inputs_at(0));
    let mut k = 0u64;
    group.bench_function("controller core", |b| {
        b.iter(|| {
            let i = inputs_at(k);
            black_box(ctrl.outputs(&i).u);
            ctrl.step(&i, 1e-3);
            k += 1;
        })
    });

    let guid = CString::new(M::guid()).unwrap();
    let functions = fmi2CallbackFunctions::silent();
    // SAFETY: the FMI calling sequence with valid pointers.
    let c2 = unsafe {
        f2::fmi2Instantiate::<M>(
            c"bench".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &functions,
            0,
            0,
        )
    };
    f2::fmi2SetupExperiment::<M>(c2, 0, 0.0, 0.0, 0, 0.0);
    f2::fmi2EnterInitializationMode::<M>(c2);
    f2::fmi2ExitInitializationMode::<M>(c2);
    let mut k = 0u64;
    let mut u = 0.0;
    group.bench_function("FMI 2.0 in process", |b| {
        b.iter(|| {
            let x = values_at(k);
            // SAFETY: valid arrays of the given lengths.
            unsafe {
                f2::fmi2SetReal::<M>(c2, IN_VRS.as_ptr(), 5, x.as_ptr());
                f2::fmi2GetReal::<M>(c2, [10u32].as_ptr(), 1, &mut u);
            }
            f2::fmi2DoStep::<M>(c2, k as f64 * 1e-3, 1e-3, 1);
            black_box(u);
            k += 1;
        })
    });
    f2::fmi2FreeInstance::<M>(c2);

    // SAFETY: the FMI calling sequence with valid pointers.
    let c3 = unsafe {
        f3::fmi3InstantiateCoSimulation::<M>(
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
        )
    };
    f3::fmi3EnterInitializationMode::<M>(c3, 0, 0.0, 0.0, 0, 0.0);
    f3::fmi3ExitInitializationMode::<M>(c3);
    let mut k = 0u64;
    let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
    group.bench_function("FMI 3.0 in process", |b| {
        b.iter(|| {
            let x = values_at(k);
            // SAFETY: valid arrays of the given lengths and valid output pointers.
            unsafe {
                f3::fmi3SetFloat64::<M>(c3, IN_VRS.as_ptr(), 5, x.as_ptr(), 5);
                f3::fmi3GetFloat64::<M>(c3, [10u32].as_ptr(), 1, &mut u, 1);
                f3::fmi3DoStep::<M>(
                    c3,
                    k as f64 * 1e-3,
                    1e-3,
                    1,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                );
            }
            black_box(u);
            k += 1;
        })
    });
    f3::fmi3FreeInstance::<M>(c3);
    group.finish();
}

/// The controller core's period with each estimator that adapts the parameters, the
/// informed default against the disturbance RLS it replaced (the same inputs).
fn estimators(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller core by estimator");
    for (name, mode) in [
        ("rls_mode 3 (disturbance)", RlsMode::Disturbance),
        ("rls_mode 4 (disturbance only)", RlsMode::DisturbanceOnly),
        ("rls_mode 5 (informed, the default)", RlsMode::Informed),
    ] {
        let mut params = ControllerParams::default();
        params.rls.mode = mode;
        let mut ctrl = Controller::new(params).unwrap();
        ctrl.initialize(&inputs_at(0));
        let mut k = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                let i = inputs_at(k);
                black_box(ctrl.outputs(&i).u);
                ctrl.step(&i, 1e-3);
                k += 1;
            })
        });
    }
    group.finish();
}

criterion_group!(benches, period, estimators);
criterion_main!(benches);
