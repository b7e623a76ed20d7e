//! One FMU instance: the unit, its logger, the FMI 2.0 state machine and the scratch buffers
//! the C functions need.

use crate::ffi::*;
use crate::log::{Level, Log};
use crate::unit::Unit;
use crate::vars::VrMap;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::ffi::{c_char, CString};
use std::sync::Arc;

/// The FMI 2.0 co-simulation states (stepInProgress never occurs: steps are synchronous).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum MachineState {
    Instantiated = 1,
    InitializationMode = 2,
    StepComplete = 3,
    StepFailed = 4,
    StepCanceled = 5,
    Terminated = 6,
    Error = 7,
    Fatal = 8,
}

impl MachineState {
    /// Bit of this state in a [`Mask`].
    pub const fn bit(self) -> Mask {
        1 << (self as u8)
    }
    /// Inverse of `self as u8`.
    pub fn from_code(code: u8) -> Option<MachineState> {
        use MachineState::*;
        [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            StepCanceled,
            Terminated,
            Error,
            Fatal,
        ]
        .into_iter()
        .find(|s| *s as u8 == code)
    }
}

/// A set of [`MachineState`]s.
pub type Mask = u16;

/// Allowed states per function, after the FMI 2.0 co-simulation state table (section 4.2.4;
/// the same masks as the modelica Reference-FMUs).
pub mod allowed {
    use super::{MachineState as S, Mask};
    pub const INSTANTIATED: Mask = S::Instantiated.bit();
    pub const INIT: Mask = S::InitializationMode.bit();
    pub const STEP_COMPLETE: Mask = S::StepComplete.bit();
    pub const STEP_FAILED: Mask = S::StepFailed.bit();
    pub const STEP_CANCELED: Mask = S::StepCanceled.bit();
    pub const TERMINATED: Mask = S::Terminated.bit();
    pub const ERROR: Mask = S::Error.bit();
    pub const FATAL: Mask = S::Fatal.bit();

    /// Every state but fatal: SetDebugLogging, Reset, the FMU-state functions.
    pub const ALIVE: Mask =
        INSTANTIATED | INIT | STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR;
    /// fmi2FreeInstance: also fatal, so that a master can release the memory.
    pub const FREE_INSTANCE: Mask = ALIVE | FATAL;
    pub const SETUP_EXPERIMENT: Mask = INSTANTIATED;
    pub const ENTER_INIT: Mask = INSTANTIATED;
    pub const EXIT_INIT: Mask = INIT;
    pub const TERMINATE: Mask = STEP_COMPLETE | STEP_FAILED;
    pub const GET: Mask = INIT | STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR;
    pub const SET: Mask = INSTANTIATED | INIT | STEP_COMPLETE;
    pub const DIRECTIONAL_DERIVATIVE: Mask = GET;
    pub const SET_INPUT_DERIVATIVES: Mask = SET;
    pub const GET_OUTPUT_DERIVATIVES: Mask =
        STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR;
    pub const DO_STEP: Mask = STEP_COMPLETE;
    /// CancelStep is only allowed in stepInProgress, which never occurs.
    pub const CANCEL_STEP: Mask = 0;
    pub const STATUS: Mask = STEP_COMPLETE | STEP_FAILED | TERMINATED;
}

/// Tag in the first word of every [`Instance`], checked before an `fmi2Component` is used.
pub(crate) const INSTANCE_MAGIC: u64 = 0x4842_4649_4e53_5431; // "HBFINST1"
/// Tag in the first word of every saved FMU state.
pub(crate) const SNAPSHOT_MAGIC: u64 = 0x4842_4653_4e41_5031; // "HBFSNAP1"

/// A saved FMU state (what an `fmi2FMUstate` points to): the unit state and the state-machine
/// state it was taken in.
#[repr(C)]
pub(crate) struct Snapshot<S> {
    pub magic: u64,
    pub machine: MachineState,
    pub state: S,
}

/// An element run of one Get/Set call: values `from..to` of the call go to elements
/// `start..start + (to - from)` of variable `var`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Run {
    pub var: usize,
    pub start: usize,
    pub from: usize,
    pub to: usize,
}

/// One FMU instance behind an `fmi2Component`.
#[repr(C)]
pub struct Instance<U: Unit> {
    /// [`INSTANCE_MAGIC`] while alive (first field: checked before anything else is read).
    pub(crate) magic: u64,
    pub(crate) unit: U,
    pub(crate) log: Log,
    pub(crate) name: String,
    pub(crate) env: fmi2ComponentEnvironment,
    pub(crate) state: MachineState,
    /// The last error message (also logged).
    pub(crate) last_error: Option<String>,
    pub(crate) guid: String,
    pub(crate) vr: VrMap,
    /// Strings returned by the last fmi2GetString.
    pub(crate) strings: Vec<CString>,
    pub(crate) bools: Vec<bool>,
    pub(crate) runs: Vec<Run>,
    /// Addresses of the live FMU states made by this instance: a pointer not in here is
    /// rejected without being dereferenced.
    pub(crate) snapshots: HashSet<usize>,
    /// Last fmi2SerializedFMUstateSize result (state address, bytes), reused by
    /// fmi2SerializeFMUstate so a large state is encoded once.
    pub(crate) serialized: Option<(usize, Vec<u8>)>,
    /// The stopTime given to fmi2SetupExperiment (stopTimeDefined): no step may end past it.
    pub(crate) stop_time: Option<f64>,
}

impl<U: Unit> Instance<U> {
    /// The unit.
    pub fn unit(&self) -> &U {
        &self.unit
    }
    /// Current state-machine state.
    pub fn machine_state(&self) -> MachineState {
        self.state
    }
    /// The last error message, if any.
    pub fn last_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }
    /// Instance name given to fmi2Instantiate.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The master's component environment.
    pub fn environment(&self) -> fmi2ComponentEnvironment {
        self.env
    }
    /// Log an error and remember it as the last error.
    pub(crate) fn error(&mut self, msg: String) {
        self.log.error(&msg);
        self.last_error = Some(msg);
    }
}

/// The C logger with what it needs, callable from any thread (the standard makes the master
/// responsible for the environment pointer).
pub(crate) struct CLogger {
    logger: unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
    env: fmi2ComponentEnvironment,
    name: CString,
}

// SAFETY: the pointers are only passed back to the master's logger, which FMI requires to accept
// them from the thread that calls the FMU.
unsafe impl Send for CLogger {}
unsafe impl Sync for CLogger {}

/// `text` as a C string, interior NULs replaced.
pub(crate) fn c_text(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

pub(crate) fn level_status(level: Level) -> fmi2Status {
    match level {
        Level::Ok => fmi2OK,
        Level::Warning => fmi2Warning,
        Level::Discard => fmi2Discard,
        Level::Error => fmi2Error,
        Level::Fatal => fmi2Fatal,
    }
}

impl CLogger {
    pub(crate) fn new(
        logger: unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            fmi2String,
            fmi2Status,
            fmi2String,
            fmi2String,
            ...
        ),
        env: fmi2ComponentEnvironment,
        name: &str,
    ) -> CLogger {
        CLogger {
            logger,
            env,
            name: c_text(name),
        }
    }
    /// Call the logger with format "%s", so a '%' in `message` is printed, not interpreted.
    pub(crate) fn call(&self, level: Level, category: &str, message: &str) {
        let cat = c_text(category);
        let msg = c_text(message);
        const FMT: &std::ffi::CStr = c"%s";
        // SAFETY: all strings are NUL-terminated and outlive the call; the logger is the
        // master's, called as the standard specifies.
        unsafe {
            (self.logger)(
                self.env,
                self.name.as_ptr(),
                level_status(level),
                cat.as_ptr(),
                FMT.as_ptr(),
                msg.as_ptr() as *const c_char,
            )
        }
    }
    /// A [`Log`] writing to this logger.
    pub(crate) fn into_log(self, debug: bool) -> Log {
        let me = Arc::new(self);
        let mut log = Log::to_fn(Arc::new(move |l, c, m| me.call(l, c, m)));
        log.debug = debug;
        log
    }
}
