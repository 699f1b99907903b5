//! A test harness shared by the FMUs' tests (the plants', and PrnnAbc's input and output
//! batches): drives any model through the FMI 2.0 or the FMI 3.0 functions of the generic layer
//! (in process), with FMU states.

use fmi_export::fmi2::api as f2;
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::api as f3;
use fmi_export::fmi3::types::*;
use fmi_export::{Causality, CoSimModel, VarType};
use std::ffi::CString;
use std::marker::PhantomData;

/// Value reference of a variable by name.
pub fn vr<M: CoSimModel>(name: &str) -> u32 {
    M::variable_by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

/// The outputs' value references, in table order.
pub fn outputs<M: CoSimModel>() -> Vec<u32> {
    M::variables()
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.vr)
        .collect()
}

/// What the tests need of an FMU instance, for both versions. Setters return whether the
/// status was OK.
pub trait Fmi {
    /// Sets Reals.
    fn set(&mut self, vrs: &[u32], values: &[f64]) -> bool;
    /// Sets one Integer or Enumeration by name.
    fn set_int(&mut self, name: &str, value: i32) -> bool;
    /// Gets Reals (asserting OK).
    fn get(&mut self, vrs: &[u32]) -> Vec<f64>;
    /// Exits initialization mode.
    fn exit_init(&mut self) -> bool;
    /// One step.
    fn step(&mut self, t: f64, h: f64) -> bool;
    /// Saves the FMU state.
    fn get_state(&mut self) -> *mut std::ffi::c_void;
    /// Restores an FMU state.
    fn set_state(&mut self, s: *mut std::ffi::c_void) -> bool;
    /// Serializes an FMU state.
    fn serialize(&mut self, s: *mut std::ffi::c_void) -> Vec<u8>;
    /// Deserializes a blob into a new FMU state.
    fn deserialize(&mut self, bytes: &[u8]) -> Option<*mut std::ffi::c_void>;
    /// Resets the instance and enters initialization mode again (as after instantiation).
    fn reset(&mut self) -> bool;
}

/// An FMI 2.0 instance of `M` in initialization mode.
pub struct V2<M>(pub fmi2Component, PhantomData<M>);
/// An FMI 3.0 instance of `M` in initialization mode.
pub struct V3<M>(pub fmi3Instance, PhantomData<M>);

impl<M: CoSimModel> Default for V2<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: CoSimModel> V2<M> {
    /// Instantiates and enters initialization mode.
    pub fn new() -> Self {
        let guid = CString::new(M::guid()).unwrap();
        let functions = fmi2CallbackFunctions::silent();
        // SAFETY: valid strings and callbacks.
        let c = unsafe {
            f2::fmi2Instantiate::<M>(
                c"v2".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                &functions,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        assert_eq!(
            f2::fmi2SetupExperiment::<M>(c, 0, 0.0, 0.0, 0, 0.0),
            FMI2_OK
        );
        assert_eq!(f2::fmi2EnterInitializationMode::<M>(c), FMI2_OK);
        Self(c, PhantomData)
    }
}

impl<M: CoSimModel> Fmi for V2<M> {
    fn set(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        // SAFETY: arrays of the given length.
        unsafe { f2::fmi2SetReal::<M>(self.0, vrs.as_ptr(), vrs.len(), values.as_ptr()) == FMI2_OK }
    }
    fn set_int(&mut self, name: &str, value: i32) -> bool {
        let r = vr::<M>(name);
        // SAFETY: one-element arrays.
        unsafe { f2::fmi2SetInteger::<M>(self.0, &r, 1, &value) == FMI2_OK }
    }
    fn get(&mut self, vrs: &[u32]) -> Vec<f64> {
        let mut v = vec![0.0; vrs.len()];
        // SAFETY: arrays of the given length.
        let s = unsafe { f2::fmi2GetReal::<M>(self.0, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        assert_eq!(s, FMI2_OK);
        v
    }
    fn exit_init(&mut self) -> bool {
        f2::fmi2ExitInitializationMode::<M>(self.0) == FMI2_OK
    }
    fn step(&mut self, t: f64, h: f64) -> bool {
        f2::fmi2DoStep::<M>(self.0, t, h, 1) == FMI2_OK
    }
    fn get_state(&mut self) -> *mut std::ffi::c_void {
        let mut s = std::ptr::null_mut();
        // SAFETY: valid output pointer.
        assert_eq!(unsafe { f2::fmi2GetFMUstate::<M>(self.0, &mut s) }, FMI2_OK);
        s
    }
    fn set_state(&mut self, s: *mut std::ffi::c_void) -> bool {
        f2::fmi2SetFMUstate::<M>(self.0, s) == FMI2_OK
    }
    // The state is an opaque handle that the layer looks up in its registry, never a pointer
    // it dereferences.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    fn serialize(&mut self, s: *mut std::ffi::c_void) -> Vec<u8> {
        let mut n = 0usize;
        // SAFETY: valid pointers and sizes.
        unsafe {
            assert_eq!(
                f2::fmi2SerializedFMUstateSize::<M>(self.0, s, &mut n),
                FMI2_OK
            );
            let mut buf = vec![0u8; n];
            assert_eq!(
                f2::fmi2SerializeFMUstate::<M>(self.0, s, buf.as_mut_ptr().cast(), n),
                FMI2_OK
            );
            buf
        }
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Option<*mut std::ffi::c_void> {
        let mut s = std::ptr::null_mut();
        // SAFETY: valid buffer and output pointer.
        let st = unsafe {
            f2::fmi2DeSerializeFMUstate::<M>(self.0, bytes.as_ptr().cast(), bytes.len(), &mut s)
        };
        (st == FMI2_OK).then_some(s)
    }
    fn reset(&mut self) -> bool {
        f2::fmi2Reset::<M>(self.0) == FMI2_OK
            && f2::fmi2SetupExperiment::<M>(self.0, 0, 0.0, 0.0, 0, 0.0) == FMI2_OK
            && f2::fmi2EnterInitializationMode::<M>(self.0) == FMI2_OK
    }
}

impl<M: CoSimModel> Default for V3<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: CoSimModel> V3<M> {
    /// Instantiates and enters initialization mode.
    pub fn new() -> Self {
        let fmu = Self::instantiated();
        assert_eq!(
            f3::fmi3EnterInitializationMode::<M>(fmu.0, 0, 0.0, 0.0, 0, 0.0),
            FMI3_OK
        );
        fmu
    }

    /// Instantiates, and stays in the Instantiated state.
    pub fn instantiated() -> Self {
        let token = CString::new(M::guid()).unwrap();
        // SAFETY: valid strings; NULL resource path, callbacks and intermediate variables.
        let c = unsafe {
            f3::fmi3InstantiateCoSimulation::<M>(
                c"v3".as_ptr(),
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
            )
        };
        assert!(!c.is_null());
        Self(c, PhantomData)
    }
}

impl<M: CoSimModel> Fmi for V3<M> {
    fn set(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        // SAFETY: arrays of the given length.
        unsafe {
            f3::fmi3SetFloat64::<M>(
                self.0,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            ) == FMI3_OK
        }
    }
    fn set_int(&mut self, name: &str, value: i32) -> bool {
        let var = M::variable_by_name(name).unwrap();
        // SAFETY: one-element arrays.
        unsafe {
            match var.var_type {
                VarType::Enumeration(_) => {
                    f3::fmi3SetInt64::<M>(self.0, &var.vr, 1, &i64::from(value), 1) == FMI3_OK
                }
                _ => f3::fmi3SetInt32::<M>(self.0, &var.vr, 1, &value, 1) == FMI3_OK,
            }
        }
    }
    fn get(&mut self, vrs: &[u32]) -> Vec<f64> {
        let mut v = vec![0.0; vrs.len()];
        // SAFETY: arrays of the given length.
        let s = unsafe {
            f3::fmi3GetFloat64::<M>(self.0, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), v.len())
        };
        assert_eq!(s, FMI3_OK);
        v
    }
    fn exit_init(&mut self) -> bool {
        f3::fmi3ExitInitializationMode::<M>(self.0) == FMI3_OK
    }
    fn step(&mut self, t: f64, h: f64) -> bool {
        let (mut event, mut terminate, mut early, mut last) = (1u8, 1u8, 1u8, 0.0);
        // SAFETY: valid output pointers.
        let s = unsafe {
            f3::fmi3DoStep::<M>(
                self.0,
                t,
                h,
                1,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        s == FMI3_OK
    }
    fn get_state(&mut self) -> *mut std::ffi::c_void {
        let mut s = std::ptr::null_mut();
        // SAFETY: valid output pointer.
        assert_eq!(unsafe { f3::fmi3GetFMUState::<M>(self.0, &mut s) }, FMI3_OK);
        s
    }
    fn set_state(&mut self, s: *mut std::ffi::c_void) -> bool {
        f3::fmi3SetFMUState::<M>(self.0, s) == FMI3_OK
    }
    // The state is an opaque handle that the layer looks up in its registry, never a pointer
    // it dereferences.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    fn serialize(&mut self, s: *mut std::ffi::c_void) -> Vec<u8> {
        let mut n = 0usize;
        // SAFETY: valid pointers and sizes.
        unsafe {
            assert_eq!(
                f3::fmi3SerializedFMUStateSize::<M>(self.0, s, &mut n),
                FMI3_OK
            );
            let mut buf = vec![0u8; n];
            assert_eq!(
                f3::fmi3SerializeFMUState::<M>(self.0, s, buf.as_mut_ptr().cast(), n),
                FMI3_OK
            );
            buf
        }
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Option<*mut std::ffi::c_void> {
        let mut s = std::ptr::null_mut();
        // SAFETY: valid buffer and output pointer.
        let st = unsafe {
            f3::fmi3DeserializeFMUState::<M>(self.0, bytes.as_ptr().cast(), bytes.len(), &mut s)
        };
        (st == FMI3_OK).then_some(s)
    }
    fn reset(&mut self) -> bool {
        f3::fmi3Reset::<M>(self.0) == FMI3_OK
            && f3::fmi3EnterInitializationMode::<M>(self.0, 0, 0.0, 0.0, 0, 0.0) == FMI3_OK
    }
}

/// The inputs of step k: a force and a disturbance that change every step.
pub fn inputs_at(t: f64) -> (f64, f64) {
    (2.0 * (5.0 * t).sin(), 0.3 * (3.0 * t).cos())
}

/// The step sizes: 1 ms with a 2.5 ms step every 7th (variable step size).
pub fn step_size(k: usize) -> f64 {
    if k % 7 == 6 {
        2.5e-3
    } else {
        1e-3
    }
}

/// Runs `fmu` (initialized) from step `k0` at time `t0` for `n` steps; returns the outputs at
/// every communication point (after setting that point's inputs), bitwise, and the end time.
pub fn run<M: CoSimModel>(fmu: &mut impl Fmi, k0: usize, t0: f64, n: usize) -> (Vec<u64>, f64) {
    let outs = outputs::<M>();
    let (u, d) = (vr::<M>("u"), vr::<M>("d"));
    let mut t = t0;
    let mut trace = Vec::new();
    for k in k0..k0 + n {
        let (uk, dk) = inputs_at(t);
        assert!(fmu.set(&[u, d], &[uk, dk]));
        trace.extend(fmu.get(&outs).iter().map(|v| v.to_bits()));
        let h = step_size(k);
        assert!(fmu.step(t, h), "step at t = {t} failed");
        t += h;
    }
    trace.extend(fmu.get(&outs).iter().map(|v| v.to_bits()));
    (trace, t)
}

/// Runs `fmu` (initialized) 700 steps, saves and serializes its state, runs 200 more; restoring
/// the state and running again, and deserializing the blob into `fresh` (in initialization mode)
/// and running there, must give the same readings bit for bit.
pub fn state_round_trips<M: CoSimModel>(mut fmu: impl Fmi, mut fresh: impl Fmi) {
    let (_, t1) = run::<M>(&mut fmu, 0, 0.0, 700);
    let saved = fmu.get_state();
    let blob = fmu.serialize(saved);
    let (first, t2) = run::<M>(&mut fmu, 700, t1, 900);
    assert!(fmu.set_state(saved));
    let (again, t2b) = run::<M>(&mut fmu, 700, t1, 900);
    assert_eq!(t2.to_bits(), t2b.to_bits());
    assert!(
        first == again,
        "restoring the FMU state did not continue bit-identically"
    );
    let state = fresh.deserialize(&blob).expect("the blob deserializes");
    assert!(fresh.set_state(state));
    let (there, _) = run::<M>(&mut fresh, 700, t1, 900);
    assert!(
        first == there,
        "the deserialized state did not continue bit-identically"
    );
}

/// Sets every Real and Integer parameter of `M` to its declared min and max (accepted) and just
/// beyond (rejected, as NaN is), in both versions; returns how many parameters were checked.
/// Enumerations are the caller's to check (their items, not a range).
pub fn check_declared_ranges<M: CoSimModel>() -> usize {
    let mut checked = 0;
    for var in M::variables()
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        if let VarType::Enumeration(_) = var.var_type {
            continue;
        }
        let (lo, hi) = (var.min.expect("a min"), var.max.expect("a max"));
        for fmu in [&mut V2::<M>::new() as &mut dyn Fmi, &mut V3::<M>::new()] {
            match var.var_type {
                VarType::Real => {
                    assert!(fmu.set(&[var.vr], &[lo]) && fmu.set(&[var.vr], &[hi]));
                    assert!(!fmu.set(&[var.vr], &[lo.next_down()]), "{}", var.name);
                    assert!(!fmu.set(&[var.vr], &[hi.next_up()]), "{}", var.name);
                    assert!(!fmu.set(&[var.vr], &[f64::NAN]), "{}", var.name);
                }
                _ => {
                    assert!(fmu.set_int(var.name, lo as i32) && fmu.set_int(var.name, hi as i32));
                    assert!(!fmu.set_int(var.name, lo as i32 - 1), "{}", var.name);
                    assert!(!fmu.set_int(var.name, hi as i32 + 1), "{}", var.name);
                }
            }
        }
        checked += 1;
    }
    checked
}

/// The readings (`x1, x2, x2_dot, x, v` and `u_applied`, the force held over the last step, as
/// bits) of `plant` driven directly over `steps` steps with the inputs of [`inputs_at`] and the
/// step sizes of [`step_size`], at every point.
pub fn drive_directly(plant: &mut dyn prnn_abc::plant::Plant, steps: usize) -> Vec<u64> {
    let read = |p: &dyn prnn_abc::plant::Plant, u_applied: f64| {
        [
            p.x1(),
            p.x2(),
            p.x2_dot(),
            p.cart_position(),
            p.cart_velocity(),
            u_applied,
        ]
        .map(f64::to_bits)
    };
    let mut trace = Vec::new();
    let mut t = 0.0;
    let mut u_applied = 0.0;
    for k in 0..steps {
        trace.extend(read(plant, u_applied));
        let (u, d) = inputs_at(t);
        plant.set_force(u);
        plant.set_disturbance(d);
        let h = step_size(k);
        plant.step(h);
        u_applied = u;
        t += h;
    }
    trace.extend(read(plant, u_applied));
    trace
}

/// The outputs of the initialized instances `v2` and `v3` of model `M` over `steps` steps equal
/// `direct` (the plant driven directly, [`drive_directly`]) bit for bit, and are the plant's
/// five readings and `u_applied`.
pub fn assert_outputs_are_the_plant<M: CoSimModel>(
    mut v2: impl Fmi,
    mut v3: impl Fmi,
    direct: &[u64],
    steps: usize,
) {
    assert_eq!(
        outputs::<M>(),
        ["x1", "x2", "x2_dot", "x", "v", "u_applied"]
            .map(vr::<M>)
            .to_vec()
    );
    let (a, _) = run::<M>(&mut v2, 0, 0.0, steps);
    let (b, _) = run::<M>(&mut v3, 0, 0.0, steps);
    assert_eq!(a.len(), direct.len());
    assert!(
        a == direct,
        "FMI 2.0 differs from the plant driven directly"
    );
    assert!(
        b == direct,
        "FMI 3.0 differs from the plant driven directly"
    );
}

/// The output `u_applied` of `fresh` (an instance of plant `M` in initialization mode): 0 before
/// the first step, also after `u` is set; after every step exactly the `u` held over it (the last
/// value set before the step, bit for bit), whatever `u` is set to after the step; a restored FMU
/// state brings back its value; a reset sets it to 0 again.
pub fn assert_u_applied_is_the_force_of_the_last_step<M: CoSimModel>(mut fresh: impl Fmi) {
    let (u, applied) = (vr::<M>("u"), vr::<M>("u_applied"));
    let bits = |fmu: &mut dyn Fmi| fmu.get(&[applied])[0].to_bits();
    assert_eq!(
        bits(&mut fresh),
        0f64.to_bits(),
        "u_applied before initialization"
    );
    assert!(fresh.set(&[u], &[3.5]));
    assert_eq!(
        bits(&mut fresh),
        0f64.to_bits(),
        "setting u changed u_applied"
    );
    assert!(fresh.exit_init());
    let mut fmu = fresh;
    assert_eq!(
        bits(&mut fmu),
        0f64.to_bits(),
        "u_applied before the first step"
    );
    let mut held = 0.0f64;
    let mut t = 0.0;
    let mut saved = None;
    for k in 0..40 {
        // Two values set at this point: the second is the one held over the step.
        let (a, _) = inputs_at(t + 0.37);
        let (b, _) = inputs_at(t);
        for value in [a - 1.0, b] {
            assert!(fmu.set(&[u], &[value]));
            assert_eq!(
                bits(&mut fmu),
                held.to_bits(),
                "setting u changed u_applied"
            );
        }
        if k == 20 {
            saved = Some((fmu.get_state(), held));
        }
        let h = step_size(k);
        assert!(fmu.step(t, h));
        t += h;
        held = b;
        assert_eq!(
            bits(&mut fmu),
            held.to_bits(),
            "u_applied is not the u held over the step"
        );
    }
    let (state, at_save) = saved.expect("saved at step 20");
    assert_ne!(at_save.to_bits(), held.to_bits());
    assert!(fmu.set_state(state));
    assert_eq!(
        bits(&mut fmu),
        at_save.to_bits(),
        "u_applied of the restored state"
    );
    assert!(fmu.reset());
    assert_eq!(bits(&mut fmu), 0f64.to_bits(), "u_applied after a reset");
}
