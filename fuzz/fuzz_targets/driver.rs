//! Drives the FMI 2.0 and FMI 3.0 functions of one FMU (the fuzz target that includes this
//! module names the model and exports its functions) with random, interleaved call sequences
//! and arguments over instances of both versions: value references, counts (and FMI 3.0
//! `nValues` that disagree with them), NULL arrays and output pointers, NaN/Inf/huge values,
//! Int64 enumeration values that do not fit an i32, step sizes, stale instance and state handles
//! (freed ones, handles of the other version, states passed as instances, garbage values),
//! truncated, corrupted, resealed (checksum recomputed) and other-version blobs for
//! deserialization, variable dependencies, and the functions the FMU does not provide.
//!
//! The functions are called through the C exports that `export_fmi2!` and `export_fmi3!` generate,
//! as an importer calls them. Invariants, checked after every call:
//! - every status is one of the standard's codes (0 to 4);
//! - a call on a handle that is not a live instance of that version returns Error and logs
//!   nothing (it must never reach an instance);
//! - an Error on a live instance with a logger logs a message through that instance's own logger
//!   (its environment pointer), and an OK call logs no error;
//! - a rejected setter, step, initialization call or state restore leaves the instance's
//!   serialized state bit-identical;
//! - an instantiation that fails with a logger logs why;
//! - a state deserialized from an unmodified blob serializes back to the same bytes.

use crate::{f2, f3, M};
use fmi_export::fmi2::types::*;
use fmi_export::fmi3::types::*;
use fmi_export::{Causality, CoSimModel};
use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

const ERROR: i32 = 3;

/// One message received by a logger callback.
#[derive(Debug, Clone, Copy)]
struct Msg {
    version: u8,
    env: usize,
    status: i32,
}

static LOG: Mutex<Vec<Msg>> = Mutex::new(Vec::new());

fn record(version: u8, env: *mut c_void, status: i32, category: *const c_char, message: &CStr) {
    assert!((0..=4).contains(&status), "logged status {status}");
    assert!(!category.is_null(), "NULL category");
    if status >= ERROR {
        assert!(!message.to_bytes().is_empty(), "an error message is empty");
    }
    LOG.lock().unwrap().push(Msg {
        version,
        env: env as usize,
        status,
    });
}

/// Receives the formatted FMI 2.0 messages from the shared C logger shim.
#[no_mangle]
pub unsafe extern "C" fn prnn_master_log_sink(
    env: *mut c_void,
    _instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    message: *const c_char,
) {
    assert!(!message.is_null());
    record(2, env, status, category, unsafe { CStr::from_ptr(message) });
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

/// The FMI 3.0 logger: plain text, no varargs.
unsafe extern "C" fn log3(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    assert!(!message.is_null());
    record(3, env, status, category, unsafe { CStr::from_ptr(message) });
}

fn log_len() -> usize {
    LOG.lock().unwrap().len()
}

fn log_since(start: usize) -> Vec<Msg> {
    LOG.lock().unwrap()[start..].to_vec()
}

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
    fn u64(&mut self) -> u64 {
        u64::from(self.u32()) | (u64::from(self.u32()) << 32)
    }
    fn one_in(&mut self, n: u8) -> bool {
        self.byte() % n == 0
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
            9 => f64::from_bits(self.u64()),
            _ => (f64::from(self.byte()) - 128.0) / 16.0,
        }
    }
    fn i32(&mut self) -> i32 {
        match self.byte() % 8 {
            0 => i32::MIN,
            1 => i32::MAX,
            2 => self.u32() as i32,
            _ => i32::from(self.byte() % 16) - 8,
        }
    }
    fn i64(&mut self) -> i64 {
        match self.byte() % 10 {
            0 => i64::MIN,
            1 => i64::MAX,
            // Values whose low 32 bits are an enumeration item.
            2 => (1 << 32) + i64::from(self.byte() % 4),
            3 => -(1 << 32) + i64::from(self.byte() % 4),
            4 => i64::from(i32::MAX) + 1,
            5 => self.u64() as i64,
            _ => i64::from(self.byte() % 8) - 2,
        }
    }
    fn vr(&mut self) -> u32 {
        match self.byte() % 8 {
            0 => self.u32(),
            _ => u32::from(self.byte() % 48),
        }
    }
    fn string(&mut self) -> &'static CStr {
        match self.byte() % 6 {
            0 => c"",
            1 => c"%s%n%s%d",
            2 => c"\xff\xfe",
            3 => c"logCalls",
            4 => c"logStatusError",
            _ => c"bogus",
        }
    }
}

/// A live instance created by the harness.
#[derive(Debug, Clone, Copy)]
struct Live {
    version: u8,
    handle: usize,
    /// The environment pointer its logger receives (a tag, never dereferenced).
    env: usize,
    /// Whether it has a logger at all (FMI 3.0 allows none, FMI 2.0 a NULL logger).
    logged: bool,
}

/// Where a state blob came from.
struct Blob {
    version: u8,
    bytes: Vec<u8>,
}

struct Harness {
    slots: [Option<Live>; 4],
    /// Freed instance handles of both versions.
    stale: Vec<usize>,
    /// State handles of both versions, live or freed, with the instance that made them.
    states: Vec<(usize, usize)>,
    blobs: Vec<Blob>,
    guid: CString,
    next_env: usize,
}

/// The time stored in a serialized state (see the layout in fmi-export's snapshot module).
fn blob_time(b: &[u8]) -> Option<f64> {
    let token = u32::from_le_bytes(b.get(13..17)?.try_into().ok()?) as usize;
    let at = 17 + token + 4 + 8 + 1 + 8;
    Some(f64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

fn reseal(b: &mut [u8]) {
    if b.len() >= 4 {
        let n = b.len() - 4;
        let crc = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// A pointer to `v`'s storage, or NULL.
fn ptr_or_null<T>(v: &mut [T], null: bool) -> *mut T {
    if null {
        std::ptr::null_mut()
    } else {
        v.as_mut_ptr()
    }
}

impl Harness {
    fn live(&self, version: u8, handle: usize) -> Option<Live> {
        self.slots
            .iter()
            .flatten()
            .find(|s| s.version == version && s.handle == handle)
            .copied()
    }

    fn any_handle(&self, d: &mut Bytes) -> usize {
        let states: Vec<usize> = self.states.iter().map(|s| s.0).collect();
        let live: Vec<usize> = self.slots.iter().flatten().map(|s| s.handle).collect();
        let pool: &[usize] = match d.byte() % 3 {
            0 => &self.stale,
            1 => &states,
            _ => &live,
        };
        if pool.is_empty() {
            (1 << 32) | 1
        } else {
            pool[d.byte() as usize % pool.len()]
        }
    }

    /// A garbage handle: random, or a real one with its generation or index changed.
    fn garbage(&self, d: &mut Bytes) -> usize {
        let h = self.any_handle(d);
        match d.byte() % 7 {
            0 => d.u64() as usize,
            1 => h ^ (1 << 32),
            2 => h.wrapping_add(2 << 32),
            3 => h.wrapping_add(1),
            4 => h.wrapping_sub(1),
            5 => (1 << 32) | usize::from(d.byte()),
            _ => usize::MAX,
        }
    }

    /// An instance handle for a call of FMI `version`, and the live instance it names, if any.
    fn instance(&self, d: &mut Bytes, version: u8) -> (usize, Option<Live>) {
        let h = match d.byte() % 16 {
            0 if !self.stale.is_empty() => self.stale[d.byte() as usize % self.stale.len()],
            1 => 0,
            2 => self.garbage(d),
            3 if !self.states.is_empty() => self.states[d.byte() as usize % self.states.len()].0,
            _ => self.slots[d.byte() as usize % 4].map_or(0, |s| s.handle),
        };
        (h, self.live(version, h))
    }

    /// A state handle: mostly one made by instance `owner`, else one seen before (any
    /// version, any instance, maybe freed), NULL or garbage.
    fn state(&self, d: &mut Bytes, owner: usize) -> usize {
        let own: Vec<usize> = self
            .states
            .iter()
            .filter(|s| s.1 == owner)
            .map(|s| s.0)
            .collect();
        match d.byte() % 8 {
            0 => 0,
            1 => self.garbage(d),
            2 => self.slots[d.byte() as usize % 4].map_or(0, |s| s.handle),
            3 if !self.states.is_empty() => self.states[d.byte() as usize % self.states.len()].0,
            _ if !own.is_empty() => own[d.byte() as usize % own.len()],
            _ => 0,
        }
    }

    /// Checks one call's status and the messages it logged.
    fn check(&self, version: u8, target: Option<Live>, start: usize, status: i32, what: &str) {
        assert!(
            (0..=4).contains(&status),
            "{what}: status {status} is not an FMI status"
        );
        let msgs = log_since(start);
        match target {
            None => {
                assert_eq!(status, ERROR, "{what} on a dead or foreign handle");
                assert!(
                    msgs.is_empty(),
                    "{what} on a dead or foreign handle logged {msgs:?}: it reached an instance"
                );
            }
            Some(t) => {
                for m in &msgs {
                    assert!(
                        m.version == version && m.env == t.env,
                        "{what}: message {m:?} went to another logger than the instance's {t:?}"
                    );
                }
                if status == ERROR && t.logged {
                    assert!(
                        msgs.iter().any(|m| m.status >= ERROR),
                        "{what}: fmi{version} Error without a message"
                    );
                }
                if status == 0 {
                    assert!(
                        msgs.iter().all(|m| m.status < ERROR),
                        "{what}: OK but an error was logged"
                    );
                }
            }
        }
    }

    /// Runs one call and checks it.
    fn call(&self, version: u8, target: Option<Live>, what: &str, f: impl FnOnce() -> i32) -> i32 {
        let start = log_len();
        let status = f();
        self.check(version, target, start, status, what);
        status
    }

    /// The live instance's serialized current state (None where the state cannot be saved).
    fn fingerprint(&self, t: Live) -> Option<Vec<u8>> {
        let c = t.handle as *mut c_void;
        let mut s: *mut c_void = std::ptr::null_mut();
        let mut size = 0usize;
        unsafe {
            let ok = if t.version == 2 {
                f2::fmi2GetFMUstate(c, &mut s) == 0
                    && f2::fmi2SerializedFMUstateSize(c, s, &mut size) == 0
            } else {
                f3::fmi3GetFMUState(c, &mut s) == 0
                    && f3::fmi3SerializedFMUStateSize(c, s, &mut size) == 0
            };
            let mut buf = vec![0u8; size];
            let ok = ok
                && if t.version == 2 {
                    f2::fmi2SerializeFMUstate(c, s, buf.as_mut_ptr().cast(), size) == 0
                } else {
                    f3::fmi3SerializeFMUState(c, s, buf.as_mut_ptr(), size) == 0
                };
            if !s.is_null() {
                let freed = if t.version == 2 {
                    f2::fmi2FreeFMUstate(c, &mut s)
                } else {
                    f3::fmi3FreeFMUState(c, &mut s)
                };
                assert_eq!(freed, 0, "freeing a state just made");
            }
            ok.then_some(buf)
        }
    }

    /// Runs a call that must change nothing when it fails, and checks that too.
    fn call_atomic(
        &self,
        version: u8,
        target: Option<Live>,
        what: &str,
        f: impl FnOnce() -> i32,
    ) -> i32 {
        let before = target.and_then(|t| self.fingerprint(t));
        let status = self.call(version, target, what, f);
        if status == ERROR {
            if let (Some(t), Some(before)) = (target, before) {
                let after = self.fingerprint(t);
                assert!(
                    after.as_ref() == Some(&before),
                    "{what}: a rejected call changed the instance"
                );
            }
        }
        status
    }

    fn free(&mut self, version: u8, h: usize, target: Option<Live>) {
        let start = log_len();
        unsafe {
            if version == 2 {
                f2::fmi2FreeInstance(h as *mut c_void);
            } else {
                f3::fmi3FreeInstance(h as *mut c_void);
            }
        }
        let msgs = log_since(start);
        match target {
            Some(t) => {
                for slot in &mut self.slots {
                    if slot.is_some_and(|s| s.handle == t.handle) {
                        *slot = None;
                    }
                }
                self.stale.push(h);
                assert!(
                    self.live_check_dead(version, h),
                    "freed instance still answers"
                );
            }
            None => assert!(msgs.is_empty(), "freeing a dead handle logged {msgs:?}"),
        }
    }

    /// Whether a freed handle is rejected (Error, nothing logged).
    fn live_check_dead(&self, version: u8, h: usize) -> bool {
        let start = log_len();
        let status = unsafe {
            if version == 2 {
                f2::fmi2Reset(h as *mut c_void)
            } else {
                f3::fmi3Reset(h as *mut c_void)
            }
        };
        status == ERROR && log_len() == start
    }

    fn fresh_env(&mut self) -> usize {
        self.next_env += 1;
        self.next_env << 4
    }

    fn store_blob(&mut self, d: &mut Bytes, version: u8, bytes: Vec<u8>) {
        let blob = Blob { version, bytes };
        if self.blobs.len() < 6 {
            self.blobs.push(blob);
        } else {
            let i = d.byte() as usize % self.blobs.len();
            self.blobs[i] = blob;
        }
    }

    /// A blob to deserialize, and whether it is an unmodified blob of `version`.
    fn blob(&self, d: &mut Bytes, version: u8) -> (Vec<u8>, bool) {
        let (mut b, mut pristine) = match self.blobs.len() {
            0 => (Vec::new(), false),
            n => {
                let blob = &self.blobs[d.byte() as usize % n];
                (blob.bytes.clone(), blob.version == version)
            }
        };
        if d.one_in(2) {
            return (b, pristine);
        }
        pristine = false;
        for _ in 0..d.byte() % 4 {
            match d.byte() % 6 {
                0 if b.len() > 12 => b[12] = if d.one_in(2) { 5 - b[12] } else { d.byte() },
                1 => b.truncate(d.u32() as usize % (b.len() + 1)),
                2 => b.extend((0..d.byte() % 8).map(|_| d.byte())),
                3 if b.len() > 17 => {
                    // Point into the model's own bytes (after the envelope) and flip one.
                    let i = 17 + d.u32() as usize % (b.len() - 17);
                    b[i] ^= d.byte() | 1;
                }
                _ if !b.is_empty() => {
                    let i = d.u32() as usize % b.len();
                    b[i] ^= d.byte() | 1;
                }
                _ => b.extend_from_slice(b"PRNNFMUS"),
            }
        }
        if d.one_in(2) {
            reseal(&mut b);
        }
        (b, pristine)
    }

    fn step(&mut self, d: &mut Bytes) {
        let op = d.byte();
        if op & 1 == 0 {
            self.step2(d, (op >> 1) % 16);
        } else {
            self.step3(d, (op >> 1) % 16);
        }
    }

    fn instantiate2(&mut self, d: &mut Bytes) {
        let slot = d.byte() as usize % 4;
        if self.slots[slot].is_some() {
            return;
        }
        let env = self.fresh_env();
        let name = match d.byte() % 8 {
            0 => std::ptr::null(),
            1 => d.string().as_ptr(),
            _ => c"fuzz2".as_ptr(),
        };
        let guid = match d.byte() % 16 {
            0 => std::ptr::null(),
            1 => d.string().as_ptr(),
            _ => self.guid.as_ptr(),
        };
        let ty = match d.byte() % 16 {
            0 => FMI2_MODEL_EXCHANGE,
            1 => d.u32() as i32,
            _ => FMI2_CO_SIMULATION,
        };
        let logged = !d.one_in(16);
        let callbacks = fmi2CallbackFunctions {
            logger: if logged {
                Some(prnn_master_logger)
            } else {
                None
            },
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: env as *mut c_void,
        };
        let null_callbacks = d.one_in(16);
        let cb: *const fmi2CallbackFunctions = if null_callbacks {
            std::ptr::null()
        } else {
            &callbacks
        };
        let logging_on = i32::from(d.byte() % 2);
        let start = log_len();
        let c = unsafe { f2::fmi2Instantiate(name, ty, guid, c"".as_ptr(), cb, 0, logging_on) };
        let msgs = log_since(start);
        if c.is_null() {
            if logged && !null_callbacks {
                assert!(
                    msgs.iter()
                        .any(|m| m.version == 2 && m.env == env && m.status >= ERROR),
                    "fmi2Instantiate failed without a message"
                );
            }
        } else {
            assert!(
                self.live(2, c as usize).is_none() && self.live(3, c as usize).is_none(),
                "a new instance got a live handle"
            );
            self.slots[slot] = Some(Live {
                version: 2,
                handle: c as usize,
                env,
                logged: logged && !null_callbacks,
            });
        }
    }

    fn instantiate3(&mut self, d: &mut Bytes) {
        let slot = d.byte() as usize % 4;
        if self.slots[slot].is_some() {
            return;
        }
        let env = self.fresh_env();
        let name = match d.byte() % 8 {
            0 => std::ptr::null(),
            1 => d.string().as_ptr(),
            _ => c"fuzz3".as_ptr(),
        };
        let token = match d.byte() % 16 {
            0 => std::ptr::null(),
            1 => d.string().as_ptr(),
            _ => self.guid.as_ptr(),
        };
        let logged = !d.one_in(16);
        let logger: fmi3LogMessageCallback = if logged { Some(log3) } else { None };
        let event_mode = if d.one_in(16) { d.byte() | 1 } else { 0 };
        let required = [d.vr(), d.vr()];
        let (req_ptr, n_req) = match d.byte() % 16 {
            0 => (std::ptr::null(), 0),
            1 => (required.as_ptr(), 2),
            2 => (std::ptr::null(), 1),
            _ => (std::ptr::null(), 0),
        };
        let logging_on = d.byte() % 2;
        let start = log_len();
        let which = d.byte() % 16;
        let c = unsafe {
            match which {
                0 => f3::fmi3InstantiateModelExchange(
                    name,
                    token,
                    std::ptr::null(),
                    0,
                    logging_on,
                    env as *mut c_void,
                    logger,
                ),
                1 => f3::fmi3InstantiateScheduledExecution(
                    name,
                    token,
                    std::ptr::null(),
                    0,
                    logging_on,
                    env as *mut c_void,
                    logger,
                    None,
                    None,
                    None,
                ),
                _ => f3::fmi3InstantiateCoSimulation(
                    name,
                    token,
                    c"file:///nonexistent".as_ptr(),
                    0,
                    logging_on,
                    event_mode,
                    0,
                    req_ptr,
                    n_req,
                    env as *mut c_void,
                    logger,
                    None,
                ),
            }
        };
        let msgs = log_since(start);
        if which < 2 {
            assert!(c.is_null(), "a not-provided interface instantiated");
        }
        if c.is_null() {
            if logged {
                assert!(
                    msgs.iter()
                        .any(|m| m.version == 3 && m.env == env && m.status >= ERROR),
                    "fmi3Instantiate* failed without a message"
                );
            }
        } else {
            assert!(
                self.live(2, c as usize).is_none() && self.live(3, c as usize).is_none(),
                "a new instance got a live handle"
            );
            self.slots[slot] = Some(Live {
                version: 3,
                handle: c as usize,
                env,
                logged,
            });
        }
    }

    fn step2(&mut self, d: &mut Bytes, op: u8) {
        if op == 0 {
            return self.instantiate2(d);
        }
        let (h, t) = self.instance(d, 2);
        let c = h as fmi2Component;
        match op {
            1 => self.free(2, h, t),
            2 => {
                let (start, stop, defined) = (d.f64(), d.f64(), i32::from(d.byte() % 2));
                self.call_atomic(2, t, "fmi2SetupExperiment", || unsafe {
                    f2::fmi2SetupExperiment(c, 0, 0.0, start, defined, stop)
                });
            }
            3 => {
                self.call_atomic(2, t, "fmi2EnterInitializationMode", || unsafe {
                    f2::fmi2EnterInitializationMode(c)
                });
            }
            4 => {
                self.call_atomic(2, t, "fmi2ExitInitializationMode", || unsafe {
                    f2::fmi2ExitInitializationMode(c)
                });
            }
            5 => {
                if d.one_in(2) {
                    self.call_atomic(2, t, "fmi2Terminate", || unsafe { f2::fmi2Terminate(c) });
                } else {
                    self.call(2, t, "fmi2Reset", || unsafe { f2::fmi2Reset(c) });
                }
            }
            6 | 7 => {
                let n = (d.byte() % 9) as usize;
                let vrs: Vec<u32> = (0..n).map(|_| d.vr()).collect();
                let mut reals: Vec<f64> = (0..n).map(|_| d.f64()).collect();
                let mut ints: Vec<i32> = (0..n).map(|_| d.i32()).collect();
                let mut strs: Vec<fmi2String> = vec![c"x".as_ptr(); n];
                let vp = if d.one_in(16) {
                    std::ptr::null()
                } else {
                    vrs.as_ptr()
                };
                let null_val = d.one_in(16);
                let rp = ptr_or_null(&mut reals, null_val);
                let ip = ptr_or_null(&mut ints, null_val);
                let sp = ptr_or_null(&mut strs, null_val);
                let which = d.byte() % 8;
                let what = [
                    "fmi2SetReal",
                    "fmi2GetReal",
                    "fmi2SetInteger",
                    "fmi2GetInteger",
                    "fmi2SetBoolean",
                    "fmi2GetBoolean",
                    "fmi2GetString",
                    "fmi2SetString",
                ][which as usize];
                let f = || unsafe {
                    match which {
                        0 => f2::fmi2SetReal(c, vp, n, rp),
                        1 => f2::fmi2GetReal(c, vp, n, rp),
                        2 => f2::fmi2SetInteger(c, vp, n, ip),
                        3 => f2::fmi2GetInteger(c, vp, n, ip),
                        4 => f2::fmi2SetBoolean(c, vp, n, ip),
                        5 => f2::fmi2GetBoolean(c, vp, n, ip),
                        6 => f2::fmi2GetString(c, vp, n, sp),
                        _ => f2::fmi2SetString(c, vp, n, sp),
                    }
                };
                if which % 2 == 0 && which != 6 {
                    self.call_atomic(2, t, what, f);
                } else {
                    self.call(2, t, what, f);
                }
            }
            8 | 9 => {
                let mut now = 0.0;
                unsafe { f2::fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut now) };
                let tc = if d.one_in(4) { d.f64() } else { now };
                let step = if d.one_in(4) {
                    d.f64()
                } else {
                    1e-3 * f64::from(d.byte() % 10)
                };
                let status = self.call_atomic(2, t, "fmi2DoStep", || unsafe {
                    f2::fmi2DoStep(c, tc, step, 1)
                });
                if status == 0 {
                    let mut after = f64::NAN;
                    unsafe { f2::fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut after) };
                    assert_eq!(after, tc + step, "fmi2DoStep: time after the step");
                }
            }
            10 => {
                let mut s = (if d.one_in(2) { 0 } else { self.state(d, h) }) as fmi2FMUstate;
                let was_null = s.is_null();
                let null_ptr = d.one_in(16);
                let sp: *mut fmi2FMUstate = if null_ptr {
                    std::ptr::null_mut()
                } else {
                    &mut s
                };
                let status = self.call(2, t, "fmi2GetFMUstate", || unsafe {
                    f2::fmi2GetFMUstate(c, sp)
                });
                if status == 0 && was_null {
                    assert!(!s.is_null(), "fmi2GetFMUstate: OK without a state");
                    self.states.push((s as usize, h));
                }
            }
            11 => {
                let mut s = self.state(d, h) as fmi2FMUstate;
                if d.one_in(2) {
                    self.call_atomic(2, t, "fmi2SetFMUstate", || unsafe {
                        f2::fmi2SetFMUstate(c, s)
                    });
                } else {
                    let sp: *mut fmi2FMUstate = if d.one_in(16) {
                        std::ptr::null_mut()
                    } else {
                        &mut s
                    };
                    let status = self.call(2, t, "fmi2FreeFMUstate", || unsafe {
                        f2::fmi2FreeFMUstate(c, sp)
                    });
                    if status == 0 && !sp.is_null() {
                        assert!(s.is_null(), "fmi2FreeFMUstate: OK but *state not NULL");
                    }
                }
            }
            12 if t.is_some() && d.one_in(2) => {
                if let Some(blob) = t.and_then(|t| self.fingerprint(t)) {
                    self.store_blob(d, 2, blob);
                }
            }
            12 => {
                let s = self.state(d, h) as fmi2FMUstate;
                let mut size = 0usize;
                let size_ptr: *mut usize = if d.one_in(16) {
                    std::ptr::null_mut()
                } else {
                    &mut size
                };
                self.call(2, t, "fmi2SerializedFMUstateSize", || unsafe {
                    f2::fmi2SerializedFMUstateSize(c, s, size_ptr)
                });
                let size = if d.one_in(4) {
                    size.saturating_sub(1 + d.byte() as usize)
                } else {
                    size
                };
                let mut buf = vec![0u8; size];
                let bp = ptr_or_null(&mut buf, d.one_in(16)).cast::<fmi2Byte>();
                let status = self.call(2, t, "fmi2SerializeFMUstate", || unsafe {
                    f2::fmi2SerializeFMUstate(c, s, bp, size)
                });
                if status == 0 {
                    self.store_blob(d, 2, buf);
                }
            }
            13 => {
                let (blob, pristine) = self.blob(d, 2);
                let mut s = (if d.one_in(4) { self.state(d, h) } else { 0 }) as fmi2FMUstate;
                let was_null = s.is_null();
                let sp: *mut fmi2FMUstate = if d.one_in(16) {
                    std::ptr::null_mut()
                } else {
                    &mut s
                };
                let (bp, n) = match d.byte() % 16 {
                    0 => (std::ptr::null(), blob.len().max(1)),
                    1 => (blob.as_ptr(), blob.len().saturating_sub(1)),
                    _ => (blob.as_ptr(), blob.len()),
                };
                let status = self.call(2, t, "fmi2DeSerializeFMUstate", || unsafe {
                    f2::fmi2DeSerializeFMUstate(c, bp.cast(), n, sp)
                });
                if status == 0 {
                    assert!(!s.is_null(), "fmi2DeSerializeFMUstate: OK without a state");
                    if was_null {
                        self.states.push((s as usize, h));
                    }
                    if pristine && n == blob.len() {
                        let mut size = 0;
                        let mut again = vec![0u8; blob.len()];
                        unsafe {
                            assert_eq!(f2::fmi2SerializedFMUstateSize(c, s, &mut size), 0);
                            assert_eq!(size, blob.len(), "round trip size");
                            assert_eq!(
                                f2::fmi2SerializeFMUstate(c, s, again.as_mut_ptr().cast(), size),
                                0
                            );
                        }
                        assert!(again == blob, "fmi2: a state does not round-trip");
                    }
                }
            }
            14 => {
                let n = (d.byte() % 3) as usize;
                let mut cats: Vec<fmi2String> = (0..n)
                    .map(|_| {
                        if d.one_in(8) {
                            std::ptr::null()
                        } else {
                            d.string().as_ptr()
                        }
                    })
                    .collect();
                let cp = ptr_or_null(&mut cats, d.one_in(16));
                let on = i32::from(d.byte() % 2);
                self.call(2, t, "fmi2SetDebugLogging", || unsafe {
                    f2::fmi2SetDebugLogging(c, on, n, cp)
                });
            }
            _ => self.misc2(d, c, t),
        }
    }

    /// Status queries and the functions that always fail.
    fn misc2(&mut self, d: &mut Bytes, c: fmi2Component, t: Option<Live>) {
        let mut r = 0.0;
        let mut i = 0;
        let mut s: fmi2Status = 0;
        let mut str_out: fmi2String = std::ptr::null();
        let mut buf = [0.0f64; 4];
        let kind = i32::from(d.byte() % 5);
        let rp: *mut f64 = if d.one_in(8) {
            std::ptr::null_mut()
        } else {
            &mut r
        };
        let which = d.byte() % 20;
        let status = self.call(2, t, "fmi2 misc", || unsafe {
            match which {
                0 => f2::fmi2GetRealStatus(c, kind, rp),
                1 => f2::fmi2GetBooleanStatus(c, kind, &mut i),
                2 => f2::fmi2GetIntegerStatus(c, kind, &mut i),
                3 => f2::fmi2GetStringStatus(c, kind, &mut str_out),
                4 => f2::fmi2GetStatus(c, kind, &mut s),
                5 => f2::fmi2CancelStep(c),
                6 => f2::fmi2GetDirectionalDerivative(
                    c,
                    std::ptr::null(),
                    1,
                    std::ptr::null(),
                    1,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                ),
                7 => f2::fmi2SetRealInputDerivatives(
                    c,
                    std::ptr::null(),
                    1,
                    std::ptr::null(),
                    std::ptr::null(),
                ),
                8 => f2::fmi2GetRealOutputDerivatives(
                    c,
                    std::ptr::null(),
                    1,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                ),
                9 => f2::fmi2EnterEventMode(c),
                10 => f2::fmi2NewDiscreteStates(c, std::ptr::null_mut()),
                11 => f2::fmi2EnterContinuousTimeMode(c),
                12 => f2::fmi2CompletedIntegratorStep(
                    c,
                    0,
                    std::ptr::null_mut(),
                    std::ptr::null_mut(),
                ),
                13 => f2::fmi2SetTime(c, 0.0),
                14 => f2::fmi2SetContinuousStates(c, buf.as_ptr(), 4),
                15 => f2::fmi2GetDerivatives(c, buf.as_mut_ptr(), 4),
                16 => f2::fmi2GetEventIndicators(c, buf.as_mut_ptr(), 4),
                17 => f2::fmi2GetContinuousStates(c, buf.as_mut_ptr(), 4),
                18 => f2::fmi2GetNominalsOfContinuousStates(c, buf.as_mut_ptr(), 4),
                _ => {
                    assert_eq!(CStr::from_ptr(f2::fmi2GetVersion()), c"2.0");
                    assert_eq!(CStr::from_ptr(f2::fmi2GetTypesPlatform()), c"default");
                    f2::fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut r)
                }
            }
        });
        if (2..=18).contains(&which) {
            assert_eq!(status, ERROR, "fmi2 function {which} never succeeds");
        }
    }

    fn step3(&mut self, d: &mut Bytes, op: u8) {
        if op == 0 {
            return self.instantiate3(d);
        }
        let (h, t) = self.instance(d, 3);
        let c = h as fmi3Instance;
        match op {
            1 => self.free(3, h, t),
            2 => {
                let (start, stop, defined) = (d.f64(), d.f64(), d.byte() % 2);
                let tol = d.f64();
                self.call_atomic(3, t, "fmi3EnterInitializationMode", || {
                    f3::fmi3EnterInitializationMode(c, d.byte() % 2, tol, start, defined, stop)
                });
            }
            3 => {
                self.call_atomic(3, t, "fmi3ExitInitializationMode", || {
                    f3::fmi3ExitInitializationMode(c)
                });
            }
            4 => {
                if d.one_in(2) {
                    self.call_atomic(3, t, "fmi3Terminate", || f3::fmi3Terminate(c));
                } else {
                    self.call(3, t, "fmi3Reset", || f3::fmi3Reset(c));
                }
            }
            5 | 6 => self.values3(d, c, t),
            7 | 8 => {
                let now = t
                    .and_then(|t| self.fingerprint(t))
                    .and_then(|b| blob_time(&b))
                    .unwrap_or(0.0);
                let tc = if d.one_in(4) { d.f64() } else { now };
                let step = if d.one_in(4) {
                    d.f64()
                } else {
                    1e-3 * f64::from(d.byte() % 10)
                };
                let mut out = [7u8; 3];
                let mut last = f64::NAN;
                let nulls = if d.one_in(4) { d.byte() } else { 0 };
                let p = |i: usize, out: &mut [u8; 3]| -> *mut u8 {
                    if nulls & (1 << i) != 0 {
                        std::ptr::null_mut()
                    } else {
                        &mut out[i]
                    }
                };
                let (p0, p1, p2) = (p(0, &mut out), p(1, &mut out), p(2, &mut out));
                let lp: *mut f64 = if nulls & 8 != 0 {
                    std::ptr::null_mut()
                } else {
                    &mut last
                };
                let status = self.call_atomic(3, t, "fmi3DoStep", || unsafe {
                    f3::fmi3DoStep(c, tc, step, d.byte() % 2, p0, p1, p2, lp)
                });
                if status == 0 {
                    assert_eq!(out, [0, 0, 0], "fmi3DoStep: flags after OK");
                    assert_eq!(last, tc + step, "fmi3DoStep: lastSuccessfulTime");
                }
            }
            9 => {
                let mut s = (if d.one_in(2) { 0 } else { self.state(d, h) }) as fmi3FMUState;
                let was_null = s.is_null();
                let sp: *mut fmi3FMUState = if d.one_in(16) {
                    std::ptr::null_mut()
                } else {
                    &mut s
                };
                let status = self.call(3, t, "fmi3GetFMUState", || unsafe {
                    f3::fmi3GetFMUState(c, sp)
                });
                if status == 0 && was_null {
                    assert!(!s.is_null(), "fmi3GetFMUState: OK without a state");
                    self.states.push((s as usize, h));
                }
            }
            10 => {
                let mut s = self.state(d, h) as fmi3FMUState;
                if d.one_in(2) {
                    self.call_atomic(3, t, "fmi3SetFMUState", || f3::fmi3SetFMUState(c, s));
                } else {
                    let sp: *mut fmi3FMUState = if d.one_in(16) {
                        std::ptr::null_mut()
                    } else {
                        &mut s
                    };
                    let status = self.call(3, t, "fmi3FreeFMUState", || unsafe {
                        f3::fmi3FreeFMUState(c, sp)
                    });
                    if status == 0 && !sp.is_null() {
                        assert!(s.is_null(), "fmi3FreeFMUState: OK but *state not NULL");
                    }
                }
            }
            11 if t.is_some() && d.one_in(2) => {
                if let Some(blob) = t.and_then(|t| self.fingerprint(t)) {
                    self.store_blob(d, 3, blob);
                }
            }
            11 => {
                let s = self.state(d, h) as fmi3FMUState;
                let mut size = 0usize;
                let size_ptr: *mut usize = if d.one_in(16) {
                    std::ptr::null_mut()
                } else {
                    &mut size
                };
                self.call(3, t, "fmi3SerializedFMUStateSize", || unsafe {
                    f3::fmi3SerializedFMUStateSize(c, s, size_ptr)
                });
                let size = if d.one_in(4) {
                    size.saturating_sub(1 + d.byte() as usize)
                } else {
                    size
                };
                let mut buf = vec![0u8; size];
                let bp = ptr_or_null(&mut buf, d.one_in(16));
                let status = self.call(3, t, "fmi3SerializeFMUState", || unsafe {
                    f3::fmi3SerializeFMUState(c, s, bp, size)
                });
                if status == 0 {
                    self.store_blob(d, 3, buf);
                }
            }
            12 => {
                let (blob, pristine) = self.blob(d, 3);
                let mut s = (if d.one_in(4) { self.state(d, h) } else { 0 }) as fmi3FMUState;
                let was_null = s.is_null();
                let sp: *mut fmi3FMUState = if d.one_in(16) {
                    std::ptr::null_mut()
                } else {
                    &mut s
                };
                let (bp, n) = match d.byte() % 16 {
                    0 => (std::ptr::null(), blob.len().max(1)),
                    1 => (blob.as_ptr(), blob.len().saturating_sub(1)),
                    _ => (blob.as_ptr(), blob.len()),
                };
                let status = self.call(3, t, "fmi3DeserializeFMUState", || unsafe {
                    f3::fmi3DeserializeFMUState(c, bp, n, sp)
                });
                if status == 0 {
                    assert!(!s.is_null(), "fmi3DeserializeFMUState: OK without a state");
                    if was_null {
                        self.states.push((s as usize, h));
                    }
                    if pristine && n == blob.len() {
                        let mut size = 0;
                        let mut again = vec![0u8; blob.len()];
                        unsafe {
                            assert_eq!(f3::fmi3SerializedFMUStateSize(c, s, &mut size), 0);
                            assert_eq!(size, blob.len(), "round trip size");
                            assert_eq!(
                                f3::fmi3SerializeFMUState(c, s, again.as_mut_ptr(), size),
                                0
                            );
                        }
                        assert!(again == blob, "fmi3: a state does not round-trip");
                    }
                }
            }
            13 => {
                let n = (d.byte() % 3) as usize;
                let mut cats: Vec<fmi3String> = (0..n)
                    .map(|_| {
                        if d.one_in(8) {
                            std::ptr::null()
                        } else {
                            d.string().as_ptr()
                        }
                    })
                    .collect();
                let cp = ptr_or_null(&mut cats, d.one_in(16));
                let on = d.byte() % 2;
                self.call(3, t, "fmi3SetDebugLogging", || unsafe {
                    f3::fmi3SetDebugLogging(c, on, n, cp)
                });
            }
            14 => self.dependencies3(d, c, t),
            _ => self.not_provided3(d, c, t),
        }
    }

    fn values3(&mut self, d: &mut Bytes, c: fmi3Instance, t: Option<Live>) {
        let n_vr = (d.byte() % 9) as usize;
        let n_values = if d.one_in(8) {
            (d.byte() % 9) as usize
        } else {
            n_vr
        };
        let vrs: Vec<u32> = (0..n_vr).map(|_| d.vr()).collect();
        let vp = if d.one_in(16) {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let null_val = d.one_in(16);
        // Exactly n_values long, so that AddressSanitizer sees any access past them.
        let mut f64s: Vec<f64> = (0..n_values).map(|_| d.f64()).collect();
        let mut i32s: Vec<i32> = (0..n_values).map(|_| d.i32()).collect();
        let mut i64s: Vec<i64> = (0..n_values).map(|_| d.i64()).collect();
        let mut bytes: Vec<u8> = (0..n_values).map(|_| d.byte()).collect();
        let mut strs: Vec<fmi3String> = vec![c"x".as_ptr(); n_values];
        let mut sizes: Vec<usize> = vec![1; n_values];
        let mut bins: Vec<fmi3Binary> = vec![bytes.as_ptr(); n_values];
        let fp = ptr_or_null(&mut f64s, null_val);
        let ip = ptr_or_null(&mut i32s, null_val);
        let lp = ptr_or_null(&mut i64s, null_val);
        let bp = ptr_or_null(&mut bytes, null_val);
        let sp = ptr_or_null(&mut strs, null_val);
        let zp = ptr_or_null(&mut sizes, null_val);
        let np = ptr_or_null(&mut bins, null_val);
        let which = d.byte() % 32;
        let setter = which % 2 == 1;
        let what = format!("fmi3 accessor {which}");
        let f = || unsafe {
            match which {
                0 => f3::fmi3GetFloat64(c, vp, n_vr, fp, n_values),
                1 => f3::fmi3SetFloat64(c, vp, n_vr, fp, n_values),
                2 => f3::fmi3GetInt32(c, vp, n_vr, ip, n_values),
                3 => f3::fmi3SetInt32(c, vp, n_vr, ip, n_values),
                4 | 6 => f3::fmi3GetInt64(c, vp, n_vr, lp, n_values),
                5 | 7 => f3::fmi3SetInt64(c, vp, n_vr, lp, n_values),
                8 => f3::fmi3GetFloat32(c, vp, n_vr, fp.cast(), n_values),
                9 => f3::fmi3SetFloat32(c, vp, n_vr, fp.cast(), n_values),
                10 => f3::fmi3GetInt8(c, vp, n_vr, bp.cast(), n_values),
                11 => f3::fmi3SetInt8(c, vp, n_vr, bp.cast(), n_values),
                12 => f3::fmi3GetUInt8(c, vp, n_vr, bp, n_values),
                13 => f3::fmi3SetUInt8(c, vp, n_vr, bp, n_values),
                14 => f3::fmi3GetInt16(c, vp, n_vr, ip.cast(), n_values),
                15 => f3::fmi3SetInt16(c, vp, n_vr, ip.cast(), n_values),
                16 => f3::fmi3GetUInt16(c, vp, n_vr, ip.cast(), n_values),
                17 => f3::fmi3SetUInt16(c, vp, n_vr, ip.cast(), n_values),
                18 => f3::fmi3GetUInt32(c, vp, n_vr, ip.cast(), n_values),
                19 => f3::fmi3SetUInt32(c, vp, n_vr, ip.cast(), n_values),
                20 => f3::fmi3GetUInt64(c, vp, n_vr, lp.cast(), n_values),
                21 => f3::fmi3SetUInt64(c, vp, n_vr, lp.cast(), n_values),
                22 => f3::fmi3GetBoolean(c, vp, n_vr, bp, n_values),
                23 => f3::fmi3SetBoolean(c, vp, n_vr, bp, n_values),
                24 => f3::fmi3GetString(c, vp, n_vr, sp, n_values),
                25 => f3::fmi3SetString(c, vp, n_vr, sp, n_values),
                26 => f3::fmi3GetBinary(c, vp, n_vr, zp, np, n_values),
                27 => f3::fmi3SetBinary(c, vp, n_vr, zp, np, n_values),
                28 => f3::fmi3GetClock(c, vp, n_vr, bp),
                29 => f3::fmi3SetClock(c, vp, n_vr, bp),
                30 => f3::fmi3GetFloat64(c, vp, n_vr, fp, n_values),
                _ => f3::fmi3SetFloat64(c, vp, n_vr, fp, n_values),
            }
        };
        let status = if setter {
            self.call_atomic(3, t, &what, f)
        } else {
            self.call(3, t, &what, f)
        };
        if status == 0 {
            if which < 8 || which >= 30 {
                assert_eq!(
                    n_vr, n_values,
                    "{what}: OK with nValues != nValueReferences"
                );
            }
            if which == 4 || which == 6 {
                for (&vr, &v) in vrs.iter().zip(&i64s) {
                    let var = M::variables().iter().find(|x| x.vr == vr);
                    assert!(var.is_some(), "{what}: OK for unknown vr {vr}");
                    assert!((0..16).contains(&v), "{what}: enumeration value {v}");
                }
            }
        }
    }

    fn dependencies3(&mut self, d: &mut Bytes, c: fmi3Instance, t: Option<Live>) {
        let vr = d.vr();
        let mut count = usize::MAX;
        let cp: *mut usize = if d.one_in(16) {
            std::ptr::null_mut()
        } else {
            &mut count
        };
        let status = self.call(3, t, "fmi3GetNumberOfVariableDependencies", || unsafe {
            f3::fmi3GetNumberOfVariableDependencies(c, vr, cp)
        });
        let known = status == 0;
        let base = if known { count } else { 0 };
        let n = match d.byte() % 8 {
            0 => base + 1,
            1 => base.saturating_sub(1),
            2 => usize::from(d.byte() % 8),
            _ => base,
        };
        let mut e1 = vec![usize::MAX; n];
        let mut ind = vec![u32::MAX; n];
        let mut e2 = vec![usize::MAX; n];
        let mut kinds = vec![-1; n];
        let nulls = if d.one_in(4) { d.byte() } else { 0 };
        let (p1, p2, p3, p4) = (
            ptr_or_null(&mut e1, nulls & 1 != 0),
            ptr_or_null(&mut ind, nulls & 2 != 0),
            ptr_or_null(&mut e2, nulls & 4 != 0),
            ptr_or_null(&mut kinds, nulls & 8 != 0),
        );
        let status = self.call(3, t, "fmi3GetVariableDependencies", || unsafe {
            f3::fmi3GetVariableDependencies(c, vr, p1, p2, p3, p4, n)
        });
        if status == 0 {
            if known {
                assert_eq!(
                    n, count,
                    "fmi3GetVariableDependencies: OK with a wrong count"
                );
            }
            for i in 0..n {
                assert_eq!((e1[i], e2[i], kinds[i]), (0, 0, FMI3_DEPENDENT));
                let var = M::variables().iter().find(|x| x.vr == ind[i]);
                assert!(
                    var.is_some_and(|v| matches!(
                        v.causality,
                        Causality::Input | Causality::Parameter
                    )),
                    "dependency {} of {vr} is neither an input nor a parameter",
                    ind[i]
                );
            }
        }
    }

    fn not_provided3(&mut self, d: &mut Bytes, c: fmi3Instance, t: Option<Live>) {
        let n = usize::from(d.byte() % 4);
        let vrs = [d.vr(); 4];
        let mut f = [0.0f64; 4];
        let mut u = [0u64; 4];
        let mut q = [0i32; 4];
        let mut b = [0u8; 6];
        let mut z = 0usize;
        let null = d.one_in(2);
        let vp = if null { std::ptr::null() } else { vrs.as_ptr() };
        let fp = ptr_or_null(&mut f, null);
        let up = ptr_or_null(&mut u, null);
        let qp = ptr_or_null(&mut q, null);
        let bp = ptr_or_null(&mut b, null);
        let which = d.byte() % 33;
        let status = self.call(3, t, "fmi3 not provided", || unsafe {
            match which {
                0 => f3::fmi3EnterEventMode(c),
                1 => f3::fmi3GetDirectionalDerivative(c, vp, n, vp, n, fp, n, fp, n),
                2 => f3::fmi3GetAdjointDerivative(c, vp, n, vp, n, fp, n, fp, n),
                3 => f3::fmi3EnterConfigurationMode(c),
                4 => f3::fmi3ExitConfigurationMode(c),
                5 => f3::fmi3GetIntervalDecimal(c, vp, n, fp, qp),
                6 => f3::fmi3GetIntervalFraction(c, vp, n, up, up, qp),
                7 => f3::fmi3GetShiftDecimal(c, vp, n, fp),
                8 => f3::fmi3GetShiftFraction(c, vp, n, up, up),
                9 => f3::fmi3SetIntervalDecimal(c, vp, n, fp),
                10 => f3::fmi3SetIntervalFraction(c, vp, n, up, up),
                11 => f3::fmi3SetShiftDecimal(c, vp, n, fp),
                12 => f3::fmi3SetShiftFraction(c, vp, n, up, up),
                13 => f3::fmi3EvaluateDiscreteStates(c),
                14 => f3::fmi3UpdateDiscreteStates(
                    c,
                    bp,
                    bp.wrapping_add(1),
                    bp.wrapping_add(2),
                    bp.wrapping_add(3),
                    bp.wrapping_add(4),
                    fp,
                ),
                15 => f3::fmi3EnterContinuousTimeMode(c),
                16 => f3::fmi3CompletedIntegratorStep(c, 0, bp, bp.wrapping_add(1)),
                17 => f3::fmi3SetTime(c, d.f64()),
                18 => f3::fmi3SetContinuousStates(c, fp, n),
                19 => f3::fmi3GetContinuousStateDerivatives(c, fp, n),
                20 => f3::fmi3GetEventIndicators(c, fp, n),
                21 => f3::fmi3GetContinuousStates(c, fp, n),
                22 => f3::fmi3GetNominalsOfContinuousStates(c, fp, n),
                23 => f3::fmi3GetNumberOfEventIndicators(c, &mut z),
                24 => f3::fmi3GetNumberOfContinuousStates(c, &mut z),
                25 => f3::fmi3EnterStepMode(c),
                26 => f3::fmi3GetOutputDerivatives(c, vp, n, qp, fp, n),
                27 => f3::fmi3ActivateModelPartition(c, vrs[0], d.f64()),
                _ => {
                    assert_eq!(CStr::from_ptr(f3::fmi3GetVersion()), c"3.0");
                    f3::fmi3EnterEventMode(c)
                }
            }
        });
        assert_eq!(
            status, ERROR,
            "fmi3 not-provided function {which} did not fail"
        );
    }
}

/// One fuzz input: up to 256 calls decoded from `data`, then every live instance freed.
pub fn run(data: &[u8]) {
    let mut h = Harness {
        slots: [None; 4],
        stale: Vec::new(),
        states: Vec::new(),
        blobs: Vec::new(),
        guid: CString::new(M::guid()).unwrap(),
        next_env: 0,
    };
    LOG.lock().unwrap().clear();
    let mut d = Bytes(data);
    let mut calls = 0;
    while !d.0.is_empty() && calls < 256 {
        h.step(&mut d);
        calls += 1;
    }
    for s in h.slots.into_iter().flatten() {
        unsafe {
            if s.version == 2 {
                f2::fmi2FreeInstance(s.handle as *mut c_void);
            } else {
                f3::fmi3FreeInstance(s.handle as *mut c_void);
            }
        }
    }
}
