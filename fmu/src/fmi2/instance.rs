//! An FMI 2.0 instance of a [`CoSimModel`], its logger, and the one guard that every exported
//! function goes through.

use super::machine::{Func, State};
use super::types::*;
use crate::cosim::{CoSimModel, ModelError, LOG_CATEGORIES};
use std::collections::HashSet;
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, PoisonError};

/// Addresses of the live instances of this library, so that a stale or foreign pointer is
/// rejected instead of dereferenced.
static LIVE_INSTANCES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);

fn with_live<R>(f: impl FnOnce(&mut HashSet<usize>) -> R) -> R {
    let mut guard = LIVE_INSTANCES
        .lock()
        .unwrap_or_else(PoisonError::into_inner);
    f(guard.get_or_insert_with(HashSet::new))
}

/// A saved FMU state: everything needed to continue bit-identically.
#[derive(Debug, Clone)]
pub struct Snapshot<M> {
    /// The model.
    pub model: M,
    /// The state-machine state.
    pub state: State,
    /// Experiment start time in s.
    pub start_time: f64,
    /// Experiment stop time in s, if defined.
    pub stop_time: Option<f64>,
    /// Current communication point in s.
    pub time: f64,
}

/// One instance.
pub struct Instance<M: CoSimModel> {
    name: CString,
    logger: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    logging_at_instantiation: bool,
    categories_on: [bool; LOG_CATEGORIES.len()],
    /// Model, state machine and time.
    pub current: Snapshot<M>,
    /// Addresses of the FMU states this instance handed out and has not freed.
    pub saved_states: HashSet<usize>,
}

impl<M: CoSimModel> Instance<M> {
    /// A fresh instance (state Instantiated).
    pub fn new(
        name: CString,
        logger: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        logging_on: bool,
    ) -> Self {
        Self {
            name,
            logger,
            environment,
            logging_at_instantiation: logging_on,
            categories_on: [logging_on; LOG_CATEGORIES.len()],
            current: Self::fresh_snapshot(),
            saved_states: HashSet::new(),
        }
    }

    /// The model state right after instantiation.
    pub fn fresh_snapshot() -> Snapshot<M> {
        Snapshot {
            model: M::new(),
            state: State::Instantiated,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
        }
    }

    /// Back to the state right after instantiation (`fmi2Reset`).
    pub fn reset(&mut self) {
        self.current = Self::fresh_snapshot();
        self.categories_on = [self.logging_at_instantiation; LOG_CATEGORIES.len()];
    }

    /// Turns debug logging on or off for the named categories (all when `categories` is empty);
    /// an unknown name changes nothing and is an error.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), ModelError> {
        let mut enabled = self.categories_on;
        if categories.is_empty() {
            enabled = [on; LOG_CATEGORIES.len()];
        }
        for name in categories {
            let i = LOG_CATEGORIES
                .iter()
                .position(|c| c.name == *name)
                .ok_or_else(|| ModelError(format!("unknown log category \"{name}\"")))?;
            enabled[i] = on;
        }
        self.categories_on = enabled;
        Ok(())
    }

    /// Sends a message to the importer's logger. Errors are always sent; other categories only
    /// while debug logging is on for them (`fmi2Instantiate`'s `loggingOn`, then
    /// `fmi2SetDebugLogging`).
    pub fn log(&self, status: fmi2Status, category: usize, message: &str) {
        let always = status >= FMI2_ERROR;
        if !always && !self.categories_on[category] {
            return;
        }
        let Some(logger) = self.logger else { return };
        // The message is a printf format string: escape '%' so that no argument is read.
        let text = message.replace('%', "%%").replace('\0', " ");
        let Ok(text) = CString::new(text) else { return };
        let category = CString::new(LOG_CATEGORIES[category].name).unwrap_or_default();
        // SAFETY: the logger was supplied by the importer for this purpose; all strings are
        // NUL-terminated and live for the duration of the call.
        unsafe {
            logger(
                self.environment,
                self.name.as_ptr(),
                status,
                category.as_ptr(),
                text.as_ptr(),
            )
        };
    }

    /// Logs an error in category `logStatusError`.
    pub fn log_error(&self, message: &str) {
        self.log(FMI2_ERROR, 0, message);
    }

    /// Registers this boxed instance as live and returns its address as an `fmi2Component`.
    pub fn into_component(self: Box<Self>) -> fmi2Component {
        let ptr = Box::into_raw(self);
        with_live(|live| live.insert(ptr as usize));
        ptr.cast()
    }

    /// Unregisters and drops the instance behind `c`, with every FMU state it still owns.
    ///
    /// # Safety
    /// `c` must have been returned by [`Instance::into_component`] of the same `M`.
    pub unsafe fn free(c: fmi2Component) {
        if with_live(|live| live.remove(&(c as usize))) {
            // SAFETY: the address was live, so it is a Box<Self> that nobody else frees.
            let instance = unsafe { Box::from_raw(c.cast::<Self>()) };
            for s in &instance.saved_states {
                // SAFETY: every registered state is a Box<Snapshot<M>> owned by this instance.
                drop(unsafe { Box::from_raw(*s as *mut Snapshot<M>) });
            }
        }
    }
}

/// Runs `body` on the instance behind `c` for the FMI function `func`: rejects a null or unknown
/// instance, checks the call sequence, catches panics and maps a [`ModelError`] to `fmi2Error`
/// with a message through the logger.
///
/// # Safety
/// `c` must be null or a pointer returned by `fmi2Instantiate` of this model; pointers that the
/// body dereferences must be valid as the FMI standard requires.
pub unsafe fn guard<M: CoSimModel>(
    c: fmi2Component,
    func: Func,
    body: impl FnOnce(&mut Instance<M>) -> Result<fmi2Status, ModelError>,
) -> fmi2Status {
    if c.is_null() || !with_live(|live| live.contains(&(c as usize))) {
        return FMI2_ERROR;
    }
    // SAFETY: `c` is a live instance of this library (checked above).
    let instance = unsafe { &mut *c.cast::<Instance<M>>() };
    let state = instance.current.state;
    if !func.allowed_in(state) {
        instance.log_error(&format!(
            "Illegal call sequence: {} is not allowed in state {:?}",
            func.name(),
            state
        ));
        return FMI2_ERROR;
    }
    instance.log(FMI2_OK, 2, func.name());
    match catch_unwind(AssertUnwindSafe(|| body(&mut *instance))) {
        Ok(Ok(status)) => status,
        Ok(Err(e)) => {
            instance.log_error(&format!("{}: {e}", func.name()));
            FMI2_ERROR
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            instance.current.state = State::Error;
            instance.log_error(&format!("{}: internal error: {what}", func.name()));
            FMI2_ERROR
        }
    }
}

/// A slice from a C array, rejecting a null pointer with a nonzero count.
///
/// # Safety
/// A non-null `ptr` must point to `n` valid elements.
pub unsafe fn c_slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], ModelError> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        Err(ModelError(format!("{what} is NULL but the count is {n}")))
    } else {
        // SAFETY: non-null and, by the caller's contract, `n` elements long.
        Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
    }
}

/// A mutable slice from a C array, rejecting a null pointer with a nonzero count.
///
/// # Safety
/// A non-null `ptr` must point to `n` valid, writable elements.
pub unsafe fn c_slice_mut<'a, T>(
    ptr: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], ModelError> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        Err(ModelError(format!("{what} is NULL but the count is {n}")))
    } else {
        // SAFETY: non-null and, by the caller's contract, `n` writable elements.
        Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
    }
}

/// A `&str` from a C string, rejecting null and invalid UTF-8.
///
/// # Safety
/// A non-null `ptr` must point to a NUL-terminated string.
pub unsafe fn c_str<'a>(ptr: fmi2String, what: &str) -> Result<&'a str, ModelError> {
    if ptr.is_null() {
        return Err(ModelError(format!("{what} is NULL")));
    }
    // SAFETY: non-null and NUL-terminated by the caller's contract.
    unsafe { CStr::from_ptr(ptr) }
        .to_str()
        .map_err(|_| ModelError(format!("{what} is not valid UTF-8")))
}
