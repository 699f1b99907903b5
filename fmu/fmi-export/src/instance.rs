//! The version-independent instance of a [`CoSimModel`]: its life-cycle states, its logger, the
//! one guard that every exported function of both FMI versions goes through, and the checks of a
//! communication step.

use crate::handles::{kind, LookupError, REGISTRY};
pub use crate::lifecycle::State;
use crate::model::{CoSimModel, ModelError, LOG_CATEGORIES};
use crate::snapshot::Snapshot;
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The status of an FMI call; FMI 2.0 and 3.0 share the codes 0 to 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// All is well.
    Ok = 0,
    /// Something is not quite right, but the computation goes on.
    Warning = 1,
    /// The call was not carried out; the importer may retry differently.
    Discard = 2,
    /// The call failed; this layer leaves the instance as it was before the call.
    Error = 3,
    /// The instance is unusable.
    Fatal = 4,
}

/// What differs between FMI versions as far as the version-independent layer is concerned: how
/// to call the logger, the functions and their call-sequence table, and the state names.
pub trait Version: Sized + 'static {
    /// The version as written in a serialized state and a handle's kind: 2 or 3.
    const CODE: u8;
    /// The `fmiVersion` text, e.g. "2.0".
    const NAME: &'static str;
    /// The state an internal error (a caught panic) leaves the instance in: FMI 2.0's Error,
    /// FMI 3.0's Terminated (FMI 3.0 has no Error state).
    const FAILED: State;
    /// The importer's logger callback with its environment pointer.
    type Logger: Copy;
    /// The functions that take an instance.
    type Func: Copy;
    /// Sends one message (already free of printf directives) to the logger.
    fn log(logger: &Self::Logger, instance: &CStr, status: Status, category: &CStr, message: &CStr);
    /// The C name of a function, e.g. `fmi2DoStep`.
    fn func_name(func: Self::Func) -> &'static str;
    /// Whether the function may be called in `state` (one mask per function).
    fn allowed(func: Self::Func, state: State) -> bool;
    /// The standard's name of a state, e.g. `StepComplete` in FMI 2.0, `StepMode` in FMI 3.0.
    fn state_name(state: State) -> &'static str;
}

/// One instance of model `M` served through FMI version `V`.
pub struct Instance<M: CoSimModel, V: Version> {
    name: CString,
    logger: V::Logger,
    logging_at_instantiation: bool,
    categories_on: [bool; LOG_CATEGORIES.len()],
    /// This instance's handle (what the importer holds).
    pub handle: usize,
    /// Model, life-cycle state and time.
    pub current: Snapshot<M>,
    /// Handles of the FMU states this instance created and has not freed.
    pub saved_states: Vec<usize>,
    /// Table rows set since instantiation (or reset); tells a parameter error whom to blame.
    pub set_since_instantiation: Vec<bool>,
}

impl<M: CoSimModel, V: Version> Instance<M, V> {
    /// With the `fault-injection` feature (tests of the panic guard on a built library): panics
    /// when the instance is named `panic:<func>`, inside the guard of FMI function `func`.
    #[cfg(feature = "fault-injection")]
    fn inject_fault(&self, func: &str) {
        if self.name.to_bytes().strip_prefix(b"panic:") == Some(func.as_bytes()) {
            panic!("fault injected into {func}");
        }
    }

    const KIND: u64 = kind(M::INFO.model_identifier, V::CODE, 0);
    const STATE_KIND: u64 = kind(M::INFO.model_identifier, V::CODE, 1);

    /// The kind tag of this instance type in the registry.
    #[inline]
    pub fn kind() -> u64 {
        Self::KIND
    }

    /// The kind tag of this instance type's FMU states in the registry.
    #[inline]
    pub fn state_kind() -> u64 {
        Self::STATE_KIND
    }

    /// A fresh instance (state Instantiated), not yet registered.
    pub fn new(name: CString, logger: V::Logger, logging_on: bool) -> Self {
        Self {
            name,
            logger,
            logging_at_instantiation: logging_on,
            categories_on: [logging_on; LOG_CATEGORIES.len()],
            handle: 0,
            current: Snapshot::fresh(),
            saved_states: Vec::new(),
            set_since_instantiation: vec![false; M::variables().len()],
        }
    }

    /// Registers the boxed instance and returns its handle, or `None` if the registry is full.
    pub fn register(self: Box<Self>) -> Option<usize> {
        let ptr = Box::into_raw(self);
        match REGISTRY.insert(Self::kind(), 0, ptr.cast()) {
            Some(handle) => {
                // SAFETY: `ptr` is the box just leaked; nobody else has its handle yet.
                unsafe { (*ptr).handle = handle };
                Some(handle)
            }
            None => {
                // SAFETY: never registered, so still exclusively ours.
                drop(unsafe { Box::from_raw(ptr) });
                None
            }
        }
    }

    /// Back to the state right after instantiation.
    pub fn reset(&mut self) {
        self.current = Snapshot::fresh();
        self.categories_on = [self.logging_at_instantiation; LOG_CATEGORIES.len()];
        self.set_since_instantiation.fill(false);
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

    /// Whether messages of `category` (an index into [`LOG_CATEGORIES`]) are sent.
    pub fn logs(&self, status: Status, category: usize) -> bool {
        status >= Status::Error || self.categories_on[category]
    }

    /// Sends a message to the importer's logger. Errors are always sent; other categories only
    /// while debug logging is on for them.
    pub fn log(&self, status: Status, category: usize, message: &str) {
        if !self.logs(status, category) {
            return;
        }
        // The FMI 2.0 logger takes a printf format string: escape '%' so that no argument is
        // read. FMI 3.0 takes plain text, where "%%" would be wrong, so it unescapes.
        let text = message.replace('\0', " ");
        let text = if V::CODE == 2 {
            text.replace('%', "%%")
        } else {
            text
        };
        let Ok(text) = CString::new(text) else { return };
        let Ok(category) = CString::new(LOG_CATEGORIES[category].name) else {
            return;
        };
        V::log(&self.logger, &self.name, status, &category, &text);
    }

    /// Logs an error in category `logStatusError`.
    pub fn log_error(&self, message: &str) {
        self.log(Status::Error, 0, message);
    }

    /// The FMI version's name of the current state.
    pub fn state_name(&self) -> &'static str {
        V::state_name(self.current.state)
    }
}

/// The status of a call that succeeded, with the model's `warning` if it raised one: sent to
/// the logger in category `logStatusWarning` (while debug logging is on for it) and returned as
/// [`Status::Warning`].
#[inline]
pub fn warn<M: CoSimModel, V: Version>(inst: &Instance<M, V>, warning: Option<String>) -> Status {
    match warning {
        Some(message) => log_warning(inst, &message),
        None => Status::Ok,
    }
}

#[cold]
#[inline(never)]
fn log_warning<M: CoSimModel, V: Version>(inst: &Instance<M, V>, message: &str) -> Status {
    inst.log(Status::Warning, 1, message);
    Status::Warning
}

/// Logs a message through a logger that has no instance yet (instantiation errors).
pub fn log_without_instance<V: Version>(logger: &V::Logger, name: &str, message: &str) {
    let name = CString::new(name.replace('\0', " ")).unwrap_or_default();
    let text = if V::CODE == 2 {
        message.replace('%', "%%")
    } else {
        message.to_owned()
    };
    if let (Ok(text), Ok(category)) = (
        CString::new(text.replace('\0', " ")),
        CString::new(LOG_CATEGORIES[0].name),
    ) {
        V::log(logger, &name, Status::Error, &category, &text);
    }
}

/// Runs `body` on the instance behind `handle` for the FMI function `func`: rejects a null,
/// freed, foreign or busy handle (without dereferencing it), checks the call sequence, catches
/// panics and maps a [`ModelError`] to [`Status::Error`] with a message through the logger.
pub fn guard<M: CoSimModel, V: Version>(
    handle: usize,
    func: V::Func,
    body: impl FnOnce(&mut Instance<M, V>) -> Result<Status, ModelError>,
) -> Status {
    let lease = match REGISTRY.lease(handle, Instance::<M, V>::kind(), 0) {
        Ok(lease) => lease,
        Err(LookupError::Unknown | LookupError::Busy) => return Status::Error,
    };
    // SAFETY: the registry holds a live `Instance<M, V>` under this kind, and the lease gives
    // this call exclusive use of it until the lease is dropped.
    let instance = unsafe { &mut *lease.ptr().cast::<Instance<M, V>>() };
    let state = instance.current.state;
    if !V::allowed(func, state) {
        instance.log_error(&format!(
            "Illegal call sequence: {} is not allowed in state {}",
            V::func_name(func),
            V::state_name(state)
        ));
        return Status::Error;
    }
    if instance.logs(Status::Ok, 2) {
        instance.log(Status::Ok, 2, V::func_name(func));
    }
    let status = match catch_unwind(AssertUnwindSafe(|| {
        #[cfg(feature = "fault-injection")]
        instance.inject_fault(V::func_name(func));
        body(&mut *instance)
    })) {
        Ok(Ok(status)) => status,
        Ok(Err(e)) => {
            instance.log_error(&format!("{}: {e}", V::func_name(func)));
            Status::Error
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            instance.current.state = V::FAILED;
            instance.log_error(&format!("{}: internal error: {what}", V::func_name(func)));
            Status::Error
        }
    };
    drop(lease);
    status
}

/// Frees the instance behind `handle` and every FMU state it still owns, after the guard
/// accepted the call. A dead handle is ignored.
pub fn free_instance<M: CoSimModel, V: Version>(handle: usize) {
    let Ok(lease) = REGISTRY.lease(handle, Instance::<M, V>::kind(), 0) else {
        return;
    };
    let ptr = REGISTRY.remove(lease).cast::<Instance<M, V>>();
    // SAFETY: the handle is dead now, so this is the only reference to the boxed instance.
    let instance = unsafe { Box::from_raw(ptr) };
    for &state in &instance.saved_states {
        crate::snapshot::free_state::<M>(state, Instance::<M, V>::state_kind(), handle);
    }
}

/// Checks a communication step from `t` by `h` against the instance's time `now` and its stop
/// time: `h` finite and > 0, `t` equal to `now` (to 1e-9 relative), `t + h` not past the stop.
/// The checks inline into every step; the messages are out of line.
#[inline]
pub fn check_step(now: f64, stop: Option<f64>, t: f64, h: f64) -> Result<(), ModelError> {
    // h is finite and > 0 exactly when its bits, less one, are below those of the largest
    // finite double (zero wraps around, negative numbers have the sign bit, and the infinity and
    // NaNs are above): one comparison.
    if h.to_bits().wrapping_sub(1) >= f64::MAX.to_bits() {
        return Err(step_error(StepError::Size, now, t, h));
    }
    let tolerance = 1e-9 * now.abs().max(1.0);
    // Within the tolerance, which a NaN or infinite t is not (`now` is always finite).
    let within = matches!(
        (t - now).abs().partial_cmp(&tolerance),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    );
    if !within {
        return Err(step_error(StepError::Point, now, t, h));
    }
    if let Some(stop) = stop {
        if t + h > stop + 1e-9 * stop.abs().max(1.0) {
            return Err(step_error(StepError::Stop(stop), now, t, h));
        }
    }
    Ok(())
}

/// Which check of [`check_step`] failed.
#[derive(Clone, Copy)]
enum StepError {
    Size,
    Point,
    Stop(f64),
}

/// The message of a failed [`check_step`].
#[cold]
#[inline(never)]
fn step_error(which: StepError, now: f64, t: f64, h: f64) -> ModelError {
    ModelError(match which {
        StepError::Size => format!("communicationStepSize {h} must be finite and > 0"),
        StepError::Point => {
            format!("currentCommunicationPoint {t} is not the FMU's current time {now}")
        }
        StepError::Stop(stop) => format!("the step to {} would pass stopTime {stop}", t + h),
    })
}

/// Checks the experiment's start and stop time.
pub fn check_experiment(start: f64, stop: Option<f64>) -> Result<(), ModelError> {
    if !start.is_finite() {
        return Err(ModelError(format!("startTime {start} is not finite")));
    }
    if let Some(stop) = stop {
        if !(stop.is_finite() && stop >= start) {
            return Err(ModelError(format!(
                "stopTime {stop} must be finite and >= startTime {start}"
            )));
        }
    }
    Ok(())
}

/// A slice from a C array, rejecting a null pointer with a nonzero count.
///
/// # Safety
/// A non-null `ptr` must point to `n` valid elements.
#[inline]
pub unsafe fn c_slice<'a, T>(
    ptr: *const T,
    n: usize,
    what: &'static str,
) -> Result<&'a [T], ModelError> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        Err(null_array(what, n))
    } else {
        // SAFETY: non-null and, by the caller's contract, `n` elements long.
        Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
    }
}

/// The error of [`c_slice`] and [`c_slice_mut`], out of line so that they inline to two tests.
#[cold]
#[inline(never)]
fn null_array(what: &str, n: usize) -> ModelError {
    ModelError(format!("{what} is NULL but the count is {n}"))
}

/// A mutable slice from a C array, rejecting a null pointer with a nonzero count.
///
/// # Safety
/// A non-null `ptr` must point to `n` valid, writable elements.
#[inline]
pub unsafe fn c_slice_mut<'a, T>(
    ptr: *mut T,
    n: usize,
    what: &'static str,
) -> Result<&'a mut [T], ModelError> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        Err(null_array(what, n))
    } else {
        // SAFETY: non-null and, by the caller's contract, `n` writable elements.
        Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
    }
}

/// A `&str` from a C string, rejecting null and invalid UTF-8.
///
/// # Safety
/// A non-null `ptr` must point to a NUL-terminated string.
pub unsafe fn c_str<'a>(ptr: *const std::ffi::c_char, what: &str) -> Result<&'a str, ModelError> {
    if ptr.is_null() {
        return Err(ModelError(format!("{what} is NULL")));
    }
    // SAFETY: non-null and NUL-terminated by the caller's contract.
    unsafe { CStr::from_ptr(ptr) }
        .to_str()
        .map_err(|_| ModelError(format!("{what} is not valid UTF-8")))
}

#[cfg(test)]
mod tests {
    use super::check_step;

    #[test]
    fn a_step_size_is_accepted_exactly_when_finite_and_positive() {
        let tiny = f64::from_bits(1); // the smallest subnormal
        for h in [tiny, f64::MIN_POSITIVE, 1e-3, 1.0, f64::MAX] {
            assert!(check_step(0.0, None, 0.0, h).is_ok(), "h = {h:e}");
        }
        let negative_nan = f64::from_bits(f64::NAN.to_bits() | (1 << 63));
        for h in [
            0.0,
            -0.0,
            -tiny,
            -1e-3,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            negative_nan,
        ] {
            let e = check_step(0.0, None, 0.0, h).expect_err(&format!("h = {h:e}"));
            assert!(e.0.contains("communicationStepSize"), "{}", e.0);
        }
    }

    #[test]
    fn a_step_must_start_at_the_current_time_and_end_by_the_stop_time() {
        assert!(check_step(1.0, None, 1.0 + 5e-10, 1e-3).is_ok());
        for t in [
            1.0 + 2e-9,
            0.999,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let e = check_step(1.0, None, t, 1e-3).expect_err(&format!("t = {t}"));
            assert!(e.0.contains("currentCommunicationPoint"), "{}", e.0);
        }
        assert!(check_step(0.999, Some(1.0), 0.999, 1e-3).is_ok());
        let e = check_step(0.999, Some(1.0), 0.999, 2e-3).expect_err("past the stop");
        assert!(e.0.contains("stopTime"), "{}", e.0);
    }
}
