//! Logging through the master's fmi2CallbackLogger, with the standard categories and
//! fmi2SetDebugLogging honoured. Units get a `&Log` in every call that may report.

use std::sync::Arc;

/// Severity of a message (maps onto fmi2Status for the logger callback).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

/// The standard FMI 2.0 log categories (declared in every model description).
pub const CATEGORIES: [(&str, &str); 10] = [
    ("logEvents", "Log events"),
    ("logSingularLinearSystems", "Log singular linear systems"),
    ("logNonlinearSystems", "Log nonlinear systems"),
    ("logDynamicsSelection", "Log dynamics selection"),
    ("logStatusWarning", "Log messages with fmi2Warning"),
    ("logStatusDiscard", "Log messages with fmi2Discard"),
    ("logStatusError", "Log messages with fmi2Error"),
    ("logStatusFatal", "Log messages with fmi2Fatal"),
    ("logStatusPending", "Log messages with fmi2Pending"),
    ("logAll", "Log all messages"),
];

/// Where messages go: the C callback (set up by the shell) or a Rust function.
pub type Sink = Arc<dyn Fn(Level, &str, &str) + Send + Sync>;

/// A logger for one instance. Messages of categories that are switched off are dropped; errors
/// and fatal messages are always passed on (a master must be able to see why a call failed).
#[derive(Clone)]
pub struct Log {
    sink: Option<Sink>,
    /// Debug logging on (fmi2SetDebugLogging loggingOn).
    pub debug: bool,
    /// Enabled categories; empty with `debug` on means all.
    pub enabled: Vec<String>,
}

impl std::fmt::Debug for Log {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Log")
            .field("debug", &self.debug)
            .field("enabled", &self.enabled)
            .finish()
    }
}

impl Log {
    /// A logger that drops everything.
    pub fn silent() -> Log {
        Log {
            sink: None,
            debug: false,
            enabled: Vec::new(),
        }
    }
    /// A logger that calls `sink(level, category, message)`; debug logging on.
    pub fn to_fn(sink: Sink) -> Log {
        Log {
            sink: Some(sink),
            debug: true,
            enabled: Vec::new(),
        }
    }
    /// Whether a message of `category` is passed on.
    pub fn is_enabled(&self, category: &str) -> bool {
        if matches!(category, "logStatusError" | "logStatusFatal") {
            return true;
        }
        self.debug
            && (self.enabled.is_empty()
                || self.enabled.iter().any(|c| c == category || c == "logAll"))
    }
    /// Log `message` under `category` at `level`.
    pub fn log(&self, level: Level, category: &str, message: &str) {
        if let Some(sink) = &self.sink {
            if self.is_enabled(category) {
                sink(level, category, message);
            }
        }
    }
    /// An event (category logEvents).
    pub fn event(&self, message: &str) {
        self.log(Level::Ok, "logEvents", message);
    }
    /// A warning (category logStatusWarning).
    pub fn warning(&self, message: &str) {
        self.log(Level::Warning, "logStatusWarning", message);
    }
    /// An error (category logStatusError); always passed on.
    pub fn error(&self, message: &str) {
        self.log(Level::Error, "logStatusError", message);
    }
}
