//! The controller core allocates nothing per step: a counting global allocator sees no
//! allocation during thousands of closed-loop steps in every estimator mode.

use prnn_abc::backstepping::Reference;
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::{AnalyticPlant, Plant};
use prnn_abc::rls::RlsMode;
use prnn_abc::{Controller, ControllerParams, Inputs};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations made by this thread: the test harness's own thread allocates meanwhile.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_and_analytic_plant_steps_allocate_nothing() {
    for mode in [
        RlsMode::Off,
        RlsMode::Paper,
        RlsMode::Robust,
        RlsMode::Disturbance,
        RlsMode::DisturbanceOnly,
        RlsMode::Informed,
    ] {
        let mut params = ControllerParams::default();
        params.rls.mode = mode;
        params.model.m_c = 1.3;
        let mut c = Controller::new(params).unwrap();
        let x0 = CartPoleState {
            x1: 0.3,
            ..CartPoleState::default()
        };
        let mut plant = AnalyticPlant::new(ModelParams::default(), x0, 4);
        let before = allocations();
        for k in 0..5000 {
            let t = k as f64 * 1e-3;
            let inputs = Inputs {
                x1: plant.x1(),
                x2: plant.x2(),
                x2_dot: plant.x2_dot(),
                reference: Reference {
                    x1d: 0.05 * t.sin(),
                    x1d_dot: 0.05 * t.cos(),
                    x1d_ddot: -0.05 * t.sin(),
                },
            };
            if k == 0 {
                c.initialize(&inputs);
            }
            let out = c.outputs(&inputs);
            plant.set_force(out.u);
            plant.step(1e-3);
            c.step(&inputs, 1e-3);
        }
        assert_eq!(allocations(), before, "{mode:?}");
    }
}
