//! PRNN-ABC on a Cortex-M4F: the law and the analytic cart-pole in closed loop, both in f64, for
//! the cases of `prnn_abc::sil`, with every sample printed through semihosting as C99 hex floats.
//! Built for `thumbv7em-none-eabihf` and run in QEMU's `mps2-an386` (see firmware/README.md;
//! the test compares every line with the same loop on the host, bit for bit).
//!
//! Then it runs each case again without printing, and the plant alone on the forces that loop
//! applied (with the measurement and the disturbance the loop takes from it each period, so that
//! the difference of the two counts is the law's), and prints the SysTick counts of both and the
//! stack that the silent loop used (the part of a painted region below the entry frame that it
//! overwrote). SysTick counts the core
//! clock; under QEMU's `-icount shift=0` the virtual clock advances 1 ns per instruction, so the
//! counts become instruction counts (the test converts them with the board's 25 MHz clock).
//!
//! Lines: `case NAME` and the samples, per case; at the end, per case, `ticks NAME LOOP_TICKS
//! PLANT_TICKS PERIODS stack BYTES` and `replay NAME X1 X2 XC VC` (the replayed plant's final
//! state, hex floats), and `calibration INSTRUCTIONS TICKS` of a loop of known length.
#![no_std]
#![no_main]

use core::fmt::{self, Write};
use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use prnn_abc::sil::{self, Case, Line};

/// The value stack painting fills the free stack with.
const PAINT: u32 = 0xA5A5_5A5A;
/// How far below the current stack pointer the stack is painted, in bytes.
const PAINT_BYTES: usize = 16 * 1024;

/// Fills the `PAINT_BYTES` below the current stack pointer with [`PAINT`].
#[inline(never)]
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let bottom = sp - PAINT_BYTES;
    let mut p = bottom;
    while p < sp - 64 {
        // SAFETY: the words below the stack pointer are free stack (the RAM region is 4 MiB,
        // the firmware uses a few KiB), and nothing else runs.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    sp
}

/// The bytes of the painted region that were overwritten since [`paint_stack`].
fn stack_used(sp: usize) -> usize {
    let bottom = sp - PAINT_BYTES;
    let mut p = bottom;
    // SAFETY: as in `paint_stack`: reads of free stack.
    while p < sp && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    sp - p
}

/// SysTick ticks since the last call: it counts down from 2^24 - 1 and wraps, and the calls come
/// far more often than once per 2^24 ticks (one control period is some thousands).
struct Ticks {
    last: u32,
}

impl Ticks {
    fn start() -> Ticks {
        Ticks {
            last: SYST::get_current(),
        }
    }

    fn lap(&mut self) -> u64 {
        let now = SYST::get_current();
        let elapsed = self.last.wrapping_sub(now) & 0x00ff_ffff;
        self.last = now;
        u64::from(elapsed)
    }
}

/// Iterations of the calibration loop, two instructions each (`subs`, `bne`).
const CALIBRATION_ITERATIONS: u32 = 1_000_000;
/// The instructions the calibration loop executes.
const CALIBRATION_INSTRUCTIONS: u32 = 2 * CALIBRATION_ITERATIONS;

/// SysTick ticks of a loop of [`CALIBRATION_INSTRUCTIONS`] instructions: under `-icount` their
/// ratio converts ticks into instructions without trusting the board's clock frequency.
fn calibrate() -> u64 {
    let mut ticks = Ticks::start();
    // SAFETY: a register countdown; no memory, no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {0}, {0}, #1",
            "bne 2b",
            inout(reg) CALIBRATION_ITERATIONS => _,
            options(nomem, nostack),
        );
    }
    ticks.lap()
}

/// Ends the QEMU run (semihosting's exit) with a failure.
fn fail() -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// Sends one formatted line to the host.
fn say(out: &mut hio::HostStream, args: fmt::Arguments<'_>) {
    let mut line = Line::new();
    if line.write_fmt(args).is_err() || out.write_all(line.as_bytes()).is_err() {
        fail();
    }
}

#[entry]
fn main() -> ! {
    let Ok(mut out) = hio::hstdout() else { fail() };
    for case in Case::ALL {
        say(&mut out, format_args!("case {}\n", case.name()));
        let mut failed = false;
        sil::run(case, |record| {
            let mut line = Line::new();
            failed |= sil::write_record(&mut line, record).is_err();
            failed |= out.write_all(line.as_bytes()).is_err();
        });
        if failed {
            fail();
        }
    }

    let Some(mut peripherals) = cortex_m::Peripherals::take() else {
        fail()
    };
    let syst = &mut peripherals.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00ff_ffff);
    syst.clear_current();
    syst.enable_counter();
    // The forces of a case's closed loop, which the plant's loop replays. In this frame, above the
    // region painted for the loops' stack; not part of the law's needs.
    let mut forces = [0.0f64; sil::STEPS as usize];
    for case in Case::ALL {
        let mut k = 0;
        sil::run(case, |record| {
            if let Some(force) = forces.get_mut(k) {
                *force = record.outputs.u;
            }
            k += 1;
        });
        let sp = paint_stack();
        let mut ticks = Ticks::start();
        let mut loop_ticks = 0;
        let mut periods = 0u64;
        sil::run(case, |_| {
            loop_ticks += ticks.lap();
            periods += 1;
        });
        let used = stack_used(sp);
        // The plant's part of each period, as `prnn_abc::sim::run_closed_loop` does it: the
        // measurement, the disturbance, the force and the step. The plant follows the closed
        // loop's trajectory exactly: the same forces from the same state.
        let (_, mut plant) = sil::setup(case);
        let mut ticks = Ticks::start();
        let mut plant_ticks = 0;
        for (k, &force) in forces.iter().enumerate() {
            use prnn_abc::Plant;
            let t = k as f64 * sil::STEP;
            core::hint::black_box((plant.x1(), plant.x2(), plant.x2_dot(), plant.state()));
            plant.set_force(force);
            plant.set_disturbance(sil::disturbance(case, t));
            plant.step(sil::STEP);
            plant_ticks += ticks.lap();
        }
        say(
            &mut out,
            format_args!(
                "ticks {} {loop_ticks} {plant_ticks} {periods} stack {used}\n",
                case.name()
            ),
        );
        // Where the replay ended, for the test to compare with the closed loop's last sample.
        let end = prnn_abc::Plant::state(&plant);
        say(
            &mut out,
            format_args!(
                "replay {} {} {} {} {}\n",
                case.name(),
                sil::HexFloat(end.x1),
                sil::HexFloat(end.x2),
                sil::HexFloat(end.xc),
                sil::HexFloat(end.vc)
            ),
        );
    }
    say(
        &mut out,
        format_args!("calibration {CALIBRATION_INSTRUCTIONS} {}\n", calibrate()),
    );
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    if let Ok(mut out) = hio::hstderr() {
        let _ = writeln!(out, "panic: {info}");
    }
    fail()
}
