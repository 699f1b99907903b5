//! Runs N instantiate / initialize / step / save-restore-serialize / free cycles through the FMI
//! 2.0 and the FMI 3.0 functions of each FMU (PrnnAbc, CartPole, CartPoleRapier; one cycle of
//! each model and version per cycle) and prints the resident memory after every tenth of them,
//! for leak checks:
//!
//! ```sh
//! cargo build --release -p prnn-abc-fmu --example lifecycle
//! target/release/examples/lifecycle 10000 --check-flat   # fails if memory grows by > 256 KiB
//! valgrind --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=1 \
//!     target/release/examples/lifecycle 10000
//! ```
//!
//! (Under valgrind the resident memory grows by valgrind's own free-list quarantine; check
//! flatness natively.)

use cart_pole_fmu::CartPoleModel;
use cart_pole_rapier_fmu::CartPoleRapierModel;
use fmi_export::fmi2::api::*;
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use fmi_export::{Causality, CoSimModel, VarType};
use prnn_abc_fmu::PrnnAbcModel;
use std::ffi::CString;

/// The value references of the model's first Real input and first Real output.
fn io<M: CoSimModel>() -> (u32, u32) {
    let first = |c: Causality| {
        M::variables()
            .iter()
            .find(|v| v.causality == c && v.var_type == VarType::Real)
            .expect("a Real variable of that causality")
            .vr
    };
    (first(Causality::Input), first(Causality::Output))
}

fn resident_kib() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * 4)
}

fn main() {
    let cycles: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let mut rss = Vec::new();
    for cycle in 0..cycles {
        fmi2_cycle::<PrnnAbcModel>();
        fmi3_cycle::<PrnnAbcModel>();
        fmi2_cycle::<CartPoleModel>();
        fmi3_cycle::<CartPoleModel>();
        fmi2_cycle::<CartPoleRapierModel>();
        fmi3_cycle::<CartPoleRapierModel>();
        if (cycle + 1) % (cycles / 10).max(1) == 0 {
            rss.push(resident_kib());
        }
    }
    println!("cycles: {cycles}");
    println!("resident memory after each tenth (KiB): {rss:?}");
    if let (Some(first), Some(last)) = (rss.first(), rss.last()) {
        let growth = *last as i64 - *first as i64;
        println!("growth from the first tenth to the end: {growth} KiB");
        if std::env::args().any(|a| a == "--check-flat") && growth > 256 {
            eprintln!("resident memory grew by {growth} KiB (limit 256 KiB)");
            std::process::exit(1);
        }
    }
}

/// One FMI 2.0 cycle of model `M`: instantiate, initialize, step, save / serialize /
/// deserialize / restore, a rejected step, a state left for fmi2FreeInstance to free.
fn fmi2_cycle<M: CoSimModel>() {
    let (input, output) = io::<M>();
    let functions = fmi2CallbackFunctions::silent();
    let guid = CString::new(M::guid()).unwrap();
    // SAFETY: the FMI 2.0 calling sequence with valid pointers.
    unsafe {
        let c = fmi2Instantiate::<M>(
            c"leak".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            c"".as_ptr(),
            &functions,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode::<M>(c), FMI2_OK);
        assert_eq!(
            fmi2SetReal::<M>(c, [input].as_ptr(), 1, [0.2].as_ptr()),
            FMI2_OK
        );
        assert_eq!(fmi2ExitInitializationMode::<M>(c), FMI2_OK);
        let mut u = 0.0;
        for k in 0..10 {
            assert_eq!(fmi2GetReal::<M>(c, [output].as_ptr(), 1, &mut u), FMI2_OK);
            assert_eq!(fmi2DoStep::<M>(c, k as f64 * 1e-3, 1e-3, 1), FMI2_OK);
        }
        // Save, serialize, deserialize, restore; a rejected call and a leaked state too:
        // FreeInstance must free the states the importer forgot.
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate::<M>(c, &mut state), FMI2_OK);
        let mut size = 0;
        assert_eq!(
            fmi2SerializedFMUstateSize::<M>(c, state, &mut size),
            FMI2_OK
        );
        let mut buf = vec![0u8; size];
        assert_eq!(
            fmi2SerializeFMUstate::<M>(c, state, buf.as_mut_ptr().cast(), size),
            FMI2_OK
        );
        let mut copy: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate::<M>(c, buf.as_ptr().cast(), size, &mut copy),
            FMI2_OK
        );
        assert_eq!(fmi2SetFMUstate::<M>(c, copy), FMI2_OK);
        assert_eq!(fmi2DoStep::<M>(c, 0.5, 1e-3, 1), FMI2_ERROR);
        assert_eq!(fmi2FreeFMUstate::<M>(c, &mut state), FMI2_OK);
        fmi2FreeInstance::<M>(c);
    }
}

/// One FMI 3.0 cycle of model `M`: instantiate, initialize, step, save / serialize / deserialize / restore,
/// a rejected step, a state left for fmi3FreeInstance to free.
fn fmi3_cycle<M: CoSimModel>() {
    let token = CString::new(M::guid()).unwrap();
    let (input, output) = io::<M>();
    // SAFETY: the FMI 3.0 calling sequence with valid pointers.
    unsafe {
        let c = f3::fmi3InstantiateCoSimulation::<M>(
            c"leak3".as_ptr(),
            token.as_ptr(),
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
        assert!(!c.is_null());
        assert_eq!(
            f3::fmi3EnterInitializationMode::<M>(c, 0, 0.0, 0.0, 0, 0.0),
            FMI3_OK
        );
        assert_eq!(f3::fmi3SetFloat64::<M>(c, &input, 1, &0.2, 1), FMI3_OK);
        assert_eq!(f3::fmi3ExitInitializationMode::<M>(c), FMI3_OK);
        let (mut u, mut flag, mut last) = (0.0, 0u8, 0.0);
        for k in 0..10 {
            assert_eq!(f3::fmi3GetFloat64::<M>(c, &output, 1, &mut u, 1), FMI3_OK);
            let t = k as f64 * 1e-3;
            let (e, x, r) = (
                &mut flag as *mut u8,
                &mut flag as *mut u8,
                &mut flag as *mut u8,
            );
            assert_eq!(
                f3::fmi3DoStep::<M>(c, t, 1e-3, 1, e, x, r, &mut last),
                FMI3_OK
            );
        }
        let mut state: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(f3::fmi3GetFMUState::<M>(c, &mut state), FMI3_OK);
        let mut size = 0;
        assert_eq!(
            f3::fmi3SerializedFMUStateSize::<M>(c, state, &mut size),
            FMI3_OK
        );
        let mut buf = vec![0u8; size];
        assert_eq!(
            f3::fmi3SerializeFMUState::<M>(c, state, buf.as_mut_ptr(), size),
            FMI3_OK
        );
        let mut copy: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(
            f3::fmi3DeserializeFMUState::<M>(c, buf.as_ptr(), size, &mut copy),
            FMI3_OK
        );
        assert_eq!(f3::fmi3SetFMUState::<M>(c, copy), FMI3_OK);
        let (e, x, r) = (
            &mut flag as *mut u8,
            &mut flag as *mut u8,
            &mut flag as *mut u8,
        );
        assert_eq!(
            f3::fmi3DoStep::<M>(c, 0.5, 1e-3, 1, e, x, r, &mut last),
            FMI3_ERROR
        );
        assert_eq!(f3::fmi3FreeFMUState::<M>(c, &mut state), FMI3_OK);
        f3::fmi3FreeInstance::<M>(c);
    }
}
