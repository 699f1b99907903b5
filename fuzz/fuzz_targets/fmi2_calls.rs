//! Drives the FMI 2.0 functions of PrnnAbc with random call sequences and arguments: value
//! references, counts, NULL arrays, NaN/Inf/huge values, step sizes, stale instance and state
//! pointers, and truncated, corrupted or foreign blobs for deserialization. Every call must
//! return; every fmi2Error on a live instance must come with a logged message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use prnn_abc::cosim::CoSimModel;
use prnn_abc::fmi2::api::*;
use prnn_abc::fmi2::types::*;
use prnn_abc::prnn_fmu::PrnnAbcModel as M;
use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::atomic::{AtomicUsize, Ordering};

static ERROR_MESSAGES: AtomicUsize = AtomicUsize::new(0);

/// Receives the formatted messages from the shared C logger shim.
#[no_mangle]
pub unsafe extern "C" fn prnn_master_log_sink(
    _env: *mut c_void,
    _instance: *const c_char,
    status: fmi2Status,
    _category: *const c_char,
    message: *const c_char,
) {
    assert!(!message.is_null());
    let text = unsafe { CStr::from_ptr(message) };
    if status >= FMI2_ERROR {
        assert!(!text.to_bytes().is_empty(), "an error message is empty");
        ERROR_MESSAGES.fetch_add(1, Ordering::Relaxed);
    }
}

extern "C" {
    fn prnn_master_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }
    fn byte(&mut self) -> u8 {
        self.u8().unwrap_or(0)
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
    fn f64(&mut self) -> f64 {
        match self.byte() % 12 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => f64::MAX,
            4 => -f64::MAX,
            5 => f64::MIN_POSITIVE,
            6 => 0.0,
            7 => -0.0,
            8 => 1e-3,
            9 => f64::from_bits(u64::from(self.u32()) << 32 | u64::from(self.u32())),
            _ => (f64::from(self.byte()) - 128.0) / 16.0,
        }
    }
    fn vr(&mut self) -> u32 {
        match self.byte() % 8 {
            0 => self.u32(),
            _ => u32::from(self.byte() % 48),
        }
    }
}

struct Harness {
    callbacks: Box<fmi2CallbackFunctions>,
    slots: [fmi2Component; 3],
    stale: Vec<fmi2Component>,
    states: Vec<fmi2FMUstate>,
    blob: Vec<u8>,
    guid: CString,
}

impl Harness {
    fn component(&mut self, d: &mut Bytes) -> (fmi2Component, bool) {
        match d.byte() % 8 {
            0 if !self.stale.is_empty() => {
                let i = d.byte() as usize % self.stale.len();
                (self.stale[i], false)
            }
            1 => (std::ptr::null_mut(), false),
            _ => {
                let c = self.slots[d.byte() as usize % 3];
                (c, !c.is_null())
            }
        }
    }

    /// Runs one call; an error on a live instance must have logged a message.
    fn check(&self, live: bool, call: impl FnOnce() -> fmi2Status) {
        let before = ERROR_MESSAGES.load(Ordering::Relaxed);
        let status = call();
        assert!(
            (FMI2_OK..=FMI2_PENDING).contains(&status),
            "status {status}"
        );
        if live && status == FMI2_ERROR {
            assert!(
                ERROR_MESSAGES.load(Ordering::Relaxed) > before,
                "fmi2Error without a message"
            );
        }
    }

    fn step(&mut self, d: &mut Bytes) {
        let op = d.byte() % 20;
        match op {
            0 => {
                let slot = d.byte() as usize % 3;
                if !self.slots[slot].is_null() {
                    return;
                }
                let name = c"fuzz";
                let wrong = c"{not-the-guid}";
                let guid = if d.byte() % 8 == 0 {
                    wrong.as_ptr()
                } else {
                    self.guid.as_ptr()
                };
                let ty = if d.byte() % 8 == 0 {
                    FMI2_MODEL_EXCHANGE
                } else {
                    FMI2_CO_SIMULATION
                };
                let cb: *const fmi2CallbackFunctions = if d.byte() % 16 == 0 {
                    std::ptr::null()
                } else {
                    &*self.callbacks
                };
                let name_ptr = match d.byte() % 16 {
                    0 => std::ptr::null(),
                    1 => c"".as_ptr(),
                    _ => name.as_ptr(),
                };
                let c = unsafe {
                    fmi2Instantiate::<M>(
                        name_ptr,
                        ty,
                        guid,
                        c"".as_ptr(),
                        cb,
                        0,
                        i32::from(d.byte() % 2),
                    )
                };
                self.slots[slot] = c;
            }
            1 => {
                let slot = d.byte() as usize % 3;
                let c = std::mem::replace(&mut self.slots[slot], std::ptr::null_mut());
                if !c.is_null() {
                    unsafe { fmi2FreeInstance::<M>(c) };
                    self.stale.push(c);
                }
            }
            2 => {
                let (c, live) = self.component(d);
                let (start, stop, defined) = (d.f64(), d.f64(), i32::from(d.byte() % 2));
                self.check(live, || unsafe {
                    fmi2SetupExperiment::<M>(c, 0, 0.0, start, defined, stop)
                });
            }
            3 => {
                let (c, live) = self.component(d);
                self.check(live, || unsafe { fmi2EnterInitializationMode::<M>(c) });
            }
            4 => {
                let (c, live) = self.component(d);
                self.check(live, || unsafe { fmi2ExitInitializationMode::<M>(c) });
            }
            5 => {
                let (c, live) = self.component(d);
                if d.byte() % 2 == 0 {
                    self.check(live, || unsafe { fmi2Terminate::<M>(c) });
                } else {
                    self.check(live, || unsafe { fmi2Reset::<M>(c) });
                }
            }
            6 | 7 | 8 => {
                let (c, live) = self.component(d);
                let n = (d.byte() % 9) as usize;
                let vrs: Vec<u32> = (0..n).map(|_| d.vr()).collect();
                let mut reals: Vec<f64> = (0..n).map(|_| d.f64()).collect();
                let mut ints: Vec<i32> = (0..n).map(|_| i32::from(d.byte()) - 8).collect();
                let null_vr = d.byte() % 16 == 0;
                let null_val = d.byte() % 16 == 0;
                let vp = if null_vr {
                    std::ptr::null()
                } else {
                    vrs.as_ptr()
                };
                let which = d.byte() % 8;
                self.check(live, || unsafe {
                    let rp = if null_val {
                        std::ptr::null_mut()
                    } else {
                        reals.as_mut_ptr()
                    };
                    let ip = if null_val {
                        std::ptr::null_mut()
                    } else {
                        ints.as_mut_ptr()
                    };
                    match which {
                        0 => fmi2SetReal::<M>(c, vp, n, rp),
                        1 => fmi2GetReal::<M>(c, vp, n, rp),
                        2 => fmi2SetInteger::<M>(c, vp, n, ip),
                        3 => fmi2GetInteger::<M>(c, vp, n, ip),
                        4 => fmi2SetBoolean::<M>(c, vp, n, ip),
                        5 => fmi2GetBoolean::<M>(c, vp, n, ip),
                        6 => {
                            let mut strs: Vec<fmi2String> = vec![std::ptr::null(); n];
                            fmi2GetString::<M>(c, vp, n, strs.as_mut_ptr())
                        }
                        _ => {
                            let strs: Vec<fmi2String> = vec![c"x".as_ptr(); n];
                            fmi2SetString::<M>(c, vp, n, strs.as_ptr())
                        }
                    }
                });
            }
            9 | 10 => {
                let (c, live) = self.component(d);
                let mut now = 0.0;
                unsafe { fmi2GetRealStatus::<M>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut now) };
                let t = if d.byte() % 4 == 0 { d.f64() } else { now };
                let h = if d.byte() % 4 == 0 {
                    d.f64()
                } else {
                    1e-3 * f64::from(d.byte() % 10)
                };
                self.check(live, || unsafe { fmi2DoStep::<M>(c, t, h, 1) });
            }
            11 => {
                let (c, live) = self.component(d);
                let mut s: fmi2FMUstate = if d.byte() % 2 == 0 || self.states.is_empty() {
                    std::ptr::null_mut()
                } else {
                    self.states[d.byte() as usize % self.states.len()]
                };
                let was_null = s.is_null();
                self.check(live, || unsafe { fmi2GetFMUstate::<M>(c, &mut s) });
                if was_null && !s.is_null() {
                    self.states.push(s);
                }
            }
            12 | 13 if !self.states.is_empty() => {
                let (c, live) = self.component(d);
                let i = d.byte() as usize % self.states.len();
                let mut s = self.states[i];
                if op == 12 {
                    self.check(live, || unsafe { fmi2SetFMUstate::<M>(c, s) });
                } else {
                    self.check(live, || unsafe { fmi2FreeFMUstate::<M>(c, &mut s) });
                    if s.is_null() {
                        // Freed: keep the stale pointer around to pass it again later.
                    }
                }
            }
            14 if !self.states.is_empty() => {
                let (c, live) = self.component(d);
                let s = self.states[d.byte() as usize % self.states.len()];
                let mut size = 0usize;
                self.check(live, || unsafe {
                    fmi2SerializedFMUstateSize::<M>(c, s, &mut size)
                });
                let size = if d.byte() % 4 == 0 {
                    size.saturating_sub(1 + d.byte() as usize)
                } else {
                    size
                };
                let mut buf = vec![0u8; size];
                let mut ok = FMI2_ERROR;
                self.check(live, || {
                    ok = unsafe { fmi2SerializeFMUstate::<M>(c, s, buf.as_mut_ptr().cast(), size) };
                    ok
                });
                if ok == FMI2_OK {
                    self.blob = buf;
                }
            }
            15 => {
                let (c, live) = self.component(d);
                let mut blob = self.blob.clone();
                for _ in 0..d.byte() % 4 {
                    if !blob.is_empty() {
                        let i = d.u32() as usize % blob.len();
                        blob[i] ^= d.byte() | 1;
                    }
                }
                if d.byte() % 4 == 0 {
                    let keep = d.u32() as usize % (blob.len() + 1);
                    blob.truncate(keep);
                }
                let mut s: fmi2FMUstate = std::ptr::null_mut();
                self.check(live, || unsafe {
                    fmi2DeSerializeFMUstate::<M>(c, blob.as_ptr().cast(), blob.len(), &mut s)
                });
                if !s.is_null() {
                    self.states.push(s);
                }
            }
            16 => {
                let (c, live) = self.component(d);
                let names = [
                    c"logCalls".as_ptr(),
                    c"logStatusError".as_ptr(),
                    c"bogus".as_ptr(),
                    std::ptr::null(),
                ];
                let n = (d.byte() % 3) as usize;
                let cats: Vec<fmi2String> = (0..n).map(|_| names[d.byte() as usize % 4]).collect();
                let on = i32::from(d.byte() % 2);
                self.check(live, || unsafe {
                    fmi2SetDebugLogging::<M>(c, on, n, cats.as_ptr())
                });
            }
            _ => {
                let (c, live) = self.component(d);
                let mut r = 0.0;
                let mut i = 0;
                let mut s: fmi2Status = 0;
                let which = d.byte() % 8;
                self.check(live, || unsafe {
                    match which {
                        0 => fmi2GetRealStatus::<M>(c, i32::from(d.byte() % 5), &mut r),
                        1 => fmi2GetBooleanStatus::<M>(c, i32::from(d.byte() % 5), &mut i),
                        2 => fmi2GetIntegerStatus::<M>(c, 0, &mut i),
                        3 => fmi2GetStatus::<M>(c, 0, &mut s),
                        4 => fmi2CancelStep::<M>(c),
                        5 => fmi2GetDirectionalDerivative::<M>(
                            c,
                            std::ptr::null(),
                            0,
                            std::ptr::null(),
                            0,
                            std::ptr::null(),
                            std::ptr::null_mut(),
                        ),
                        6 => fmi2SetRealInputDerivatives::<M>(
                            c,
                            std::ptr::null(),
                            0,
                            std::ptr::null(),
                            std::ptr::null(),
                        ),
                        _ => fmi2GetRealOutputDerivatives::<M>(
                            c,
                            std::ptr::null(),
                            0,
                            std::ptr::null(),
                            std::ptr::null_mut(),
                        ),
                    }
                });
            }
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut h = Harness {
        callbacks: Box::new(fmi2CallbackFunctions {
            logger: Some(prnn_master_logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        }),
        slots: [std::ptr::null_mut(); 3],
        stale: Vec::new(),
        states: Vec::new(),
        blob: Vec::new(),
        guid: CString::new(M::guid()).unwrap(),
    };
    let mut d = Bytes(data);
    let mut calls = 0;
    while !d.0.is_empty() && calls < 256 {
        h.step(&mut d);
        calls += 1;
    }
    for c in h.slots {
        if !c.is_null() {
            unsafe { fmi2FreeInstance::<M>(c) };
        }
    }
});
