//! The generic bodies of the 34 FMI 2.0 co-simulation functions. [`crate::export_fmi2!`]
//! generates one `#[no_mangle]` wrapper per function that calls the function of the same name
//! here with the unit type, e.g. `fmi2DoStep` -> [`do_step::<U>`].
//!
//! Every function runs its body in `catch_unwind`: a panic (in the unit or here) is logged and
//! becomes fmi2Fatal (NULL for fmi2Instantiate), and the instance goes to the fatal state.
//!
//! # Safety
//! All functions are `unsafe`: the pointers must be what the FMI 2.0 standard says they are
//! (an `fmi2Component` returned by [`instantiate`] and not yet freed, arrays of `nvr` elements,
//! NUL-terminated strings). Null pointers and wrong value references are rejected; a dangling
//! or foreign `fmi2Component` is detected only if its first word is not the instance tag.
//!
//! One file per group of functions: `instantiate` (platform, version, logging, instantiate,
//! free), `modes` (experiment, mode changes), `values` (Get / Set), `stepping` (DoStep, the
//! unsupported calls, status), `fmu_state` (FMU states); this one holds what they share (the
//! failure kinds, the instance check and `with_instance`'s state-machine and panic guard).
// The module doc above is the safety contract of every function here.
#![allow(clippy::missing_safety_doc)]

mod fmu_state;
mod instantiate;
mod modes;
mod stepping;
mod values;

pub use fmu_state::{
    de_serialize_fmu_state, free_fmu_state, get_fmu_state, serialize_fmu_state,
    serialized_fmu_state_size, set_fmu_state,
};
pub use instantiate::{
    free_instance, get_types_platform, get_version, instantiate, resource_path, set_debug_logging,
};
pub use modes::{
    enter_initialization_mode, exit_initialization_mode, reset, setup_experiment, terminate,
};
pub use stepping::{
    cancel_step, do_step, get_boolean_status, get_directional_derivative, get_integer_status,
    get_real_output_derivatives, get_real_status, get_status, get_string_status,
    set_real_input_derivatives, time_tolerance, MAX_INTERNAL_STEPS,
};
pub use values::{
    get_boolean, get_integer, get_real, get_string, set_boolean, set_integer, set_real, set_string,
};

use crate::ffi::*;
use crate::instance::{Instance, MachineState, INSTANCE_MAGIC};
use crate::log::{Level, Log};
use crate::unit::Unit;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Why a call failed.
enum Fail {
    /// Rejected by the shell's checks before anything changed: fmi2Error, state unchanged.
    Reject(String),
    /// The unit reported an error while changing its state: fmi2Error, state -> error.
    Unit(String),
}

type Outcome = Result<fmi2Status, Fail>;

fn reject<T>(msg: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Reject(msg.into()))
}

/// Text of a panic payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".to_string()
    }
}

/// The instance behind `c`, if `c` is non-null and carries the instance tag.
unsafe fn instance_ptr<U: Unit>(c: fmi2Component) -> Option<*mut Instance<U>> {
    if c.is_null() || !(c as usize).is_multiple_of(std::mem::align_of::<Instance<U>>()) {
        return None;
    }
    let p = c as *mut Instance<U>;
    // SAFETY: `magic` is the first field of a repr(C) struct; reading it from a pointer the
    // master got from fmi2Instantiate is sound, a foreign pointer is the documented limit.
    (unsafe { std::ptr::read(p as *const u64) } == INSTANCE_MAGIC).then_some(p)
}

/// Run `body` on the instance behind `c` if the state machine allows `func` now.
unsafe fn with_instance<U: Unit>(
    c: fmi2Component,
    func: &str,
    mask: crate::instance::Mask,
    body: impl FnOnce(&mut Instance<U>) -> Outcome,
) -> fmi2Status {
    let Some(p) = (unsafe { instance_ptr::<U>(c) }) else {
        // Nothing to log to: the logger lives in the instance.
        return fmi2Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: checked above; FMI forbids concurrent calls on one instance.
        let inst = unsafe { &mut *p };
        if inst.state.bit() & mask == 0 {
            let msg = format!(
                "{func}: not allowed in state {:?} (instance {:?})",
                inst.state, inst.name
            );
            inst.error(msg);
            return fmi2Error;
        }
        match body(inst) {
            Ok(s) => s,
            Err(Fail::Reject(m)) => {
                inst.error(format!("{func}: {m}"));
                fmi2Error
            }
            Err(Fail::Unit(m)) => {
                inst.error(format!("{func}: {m}"));
                inst.state = MachineState::Error;
                fmi2Error
            }
        }
    }));
    match r {
        Ok(s) => s,
        Err(payload) => {
            let text = panic_text(&*payload);
            // The logger itself may be what panicked: guard again.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                // SAFETY: as above; the borrow of the panicking closure has ended.
                let inst = unsafe { &mut *p };
                inst.state = MachineState::Fatal;
                let msg = format!("{func}: panic: {text}; the instance is unusable (fatal)");
                inst.log.log(Level::Fatal, "logStatusFatal", &msg);
                inst.last_error = Some(msg);
            }));
            fmi2Fatal
        }
    }
}

/// The log of a live instance (for tests and tools linking the unit directly).
///
/// # Safety
/// `c` must be NULL or a live component of unit type `U`.
pub unsafe fn instance_log<U: Unit>(c: fmi2Component) -> Option<Log> {
    unsafe { instance_ptr::<U>(c).map(|p| (*p).log.clone()) }
}

/// The instance behind a component, for tests and tools linking the unit directly (reads the
/// state machine, the last error, the unit).
///
/// # Safety
/// `c` must be NULL or a live component of unit type `U`, not used concurrently.
pub unsafe fn instance<'a, U: Unit>(c: fmi2Component) -> Option<&'a Instance<U>> {
    unsafe { instance_ptr::<U>(c).map(|p| &*p) }
}
