//! The FMU's messages: the log sink of an instance, the FMI 3.0 logger and the variadic FMI 2.0
//! logger of `logger.c`, which formats the message and hands it to the sink.

use fmi_export::fmi2::types::*;
use fmi_export::fmi3::types as t3;
use std::ffi::{c_char, c_void, CStr};
use std::sync::Mutex;

/// A message the FMU sent to the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// The instance name.
    pub instance: String,
    /// The fmi2Status of the message.
    pub status: fmi2Status,
    /// The log category.
    pub category: String,
    /// The formatted text.
    pub message: String,
}

/// Where an instance's messages go: kept for error reports and passed on to stderr: warnings
/// always, every message when `echo` is set. An error message is not printed when it arrives:
/// the failed call's error carries it, so it appears once.
#[derive(Debug, Default)]
pub struct LogSink {
    /// The instance's name (FMI 3.0 loggers are not told it).
    pub(crate) instance: String,
    pub(crate) messages: Mutex<Vec<LogMessage>>,
    /// Print every message to stderr as it arrives, not only warnings and errors.
    pub echo: bool,
}

impl LogSink {
    /// All messages received so far.
    pub fn messages(&self) -> Vec<LogMessage> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

fn text(ptr: *const c_char) -> String {
    if ptr.is_null() {
        String::new()
    } else {
        // SAFETY: the FMU passes NUL-terminated strings.
        unsafe { CStr::from_ptr(ptr) }
            .to_string_lossy()
            .into_owned()
    }
}

/// Receives the formatted messages from the C shim `prnn_master_logger`.
///
/// # Safety
/// `env` is the `LogSink` this importer registered as component environment.
#[no_mangle]
pub unsafe extern "C" fn prnn_master_log_sink(
    env: *mut c_void,
    instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: see the function's contract.
    let sink = unsafe { &*(env as *const LogSink) };
    sink.receive(LogMessage {
        instance: text(instance),
        status,
        category: text(category),
        message: text(message),
    });
}

/// The FMI 3.0 logger: plain text, no format directives.
///
/// # Safety
/// `env` is the `LogSink` this importer registered as instance environment.
pub(crate) unsafe extern "C" fn log_message3(
    env: *mut c_void,
    status: t3::fmi3Status,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: see the function's contract.
    let sink = unsafe { &*(env as *const LogSink) };
    sink.receive(LogMessage {
        instance: sink.instance.clone(),
        status,
        category: text(category),
        message: text(message),
    });
}

impl LogSink {
    fn receive(&self, msg: LogMessage) {
        let status = msg.status;
        let sink = self;
        if sink.echo || status == FMI2_WARNING || status == FMI2_DISCARD {
            eprintln!(
                "[{}] {} {}: {}",
                msg.instance,
                status_name(status),
                msg.category,
                msg.message
            );
        }
        if let Ok(mut m) = sink.messages.lock() {
            m.push(msg);
        }
    }
}

extern "C" {
    pub(crate) fn prnn_master_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// The name of an fmi2Status value.
pub fn status_name(status: fmi2Status) -> &'static str {
    match status {
        FMI2_OK => "OK",
        FMI2_WARNING => "Warning",
        FMI2_DISCARD => "Discard",
        FMI2_ERROR => "Error",
        FMI2_FATAL => "Fatal",
        FMI2_PENDING => "Pending",
        _ => "unknown status",
    }
}
