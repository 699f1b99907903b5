//! Criterion benchmarks of the master (`cargo bench -p xtask`): one closed-loop run of 1 s
//! (1,000 periods of 1 ms) on the analytic plant for PRNN-ABC through the packaged FMU and for
//! each baseline. Divide by 1,000 for the cost of a period.

use criterion::{criterion_group, criterion_main, Criterion};
use prnn_cosim::baselines::ControllerKind;
use prnn_cosim::import::Fmu;
use prnn_cosim::master::evaluate::evaluate;
use prnn_cosim::studies::sweep::Sweep;
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let fmu = Fmu::load(&xtask::package::build_fmu(false).expect("packaging the FMU")).unwrap();
    for kind in [
        ControllerKind::PrnnAbc,
        ControllerKind::ExactQp,
        ControllerKind::Lqr,
        ControllerKind::Mpc,
    ] {
        for substeps in [1, 4] {
            let sweep = Sweep::parse(&format!(
                "[parameters]\ncontroller = \"{}\"\nx1 = 0.2\nstop_time = 1.0\nanalytic_substeps = {substeps}\n",
                kind.name()
            ))
            .unwrap();
            let (kind, plant, scenario) = sweep.scenario(0).unwrap();
            c.bench_function(
                &format!("1 s run, {}, RK4 x {substeps}", kind.name()),
                |b| {
                    b.iter(|| {
                        black_box(
                            evaluate(kind, Some(&fmu), &scenario, plant, true, &mut |_| {})
                                .unwrap(),
                        )
                    })
                },
            );
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = runs
}
criterion_main!(benches);
