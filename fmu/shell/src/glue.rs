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
// The module doc above is the safety contract of every function here.
#![allow(clippy::missing_safety_doc)]

use crate::ffi::*;
use crate::instance::{
    allowed, CLogger, Instance, MachineState, Run, Snapshot, INSTANCE_MAGIC, SNAPSHOT_MAGIC,
};
use crate::log::{Level, Log, CATEGORIES};
use crate::unit::Unit;
use crate::vars::{BaseType, Causality, VarSpec, Variability, VrMap};
use std::collections::HashSet;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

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

// ---------------------------------------------------------------- platform, version, logging

/// fmi2GetTypesPlatform: "default".
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// fmi2GetVersion: "2.0".
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// fmi2SetDebugLogging. `n_categories == 0` switches all categories; otherwise each listed
/// category (validated against [`CATEGORIES`]) is switched on or off.
pub unsafe fn set_debug_logging<U: Unit>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n_categories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2SetDebugLogging", allowed::ALIVE, |inst| {
            let on = logging_on != fmi2False;
            let all: Vec<&str> = CATEGORIES.iter().map(|c| c.0).collect();
            // The effective set of enabled categories.
            let mut set: HashSet<String> = if !inst.log.debug {
                HashSet::new()
            } else if inst.log.enabled.is_empty() {
                all.iter().map(|s| s.to_string()).collect()
            } else {
                inst.log.enabled.iter().cloned().collect()
            };
            if n_categories == 0 {
                set = if on {
                    all.iter().map(|s| s.to_string()).collect()
                } else {
                    HashSet::new()
                };
            } else {
                if categories.is_null() {
                    return reject(format!(
                        "categories is NULL with nCategories = {n_categories}"
                    ));
                }
                let cats = std::slice::from_raw_parts(categories, n_categories);
                let mut names = Vec::with_capacity(n_categories);
                for (i, &p) in cats.iter().enumerate() {
                    if p.is_null() {
                        return reject(format!("category {i} is NULL"));
                    }
                    let name = CStr::from_ptr(p).to_string_lossy().into_owned();
                    if !all.contains(&name.as_str()) {
                        return reject(format!(
                            "unknown log category {name:?} (known: {})",
                            all.join(", ")
                        ));
                    }
                    names.push(name);
                }
                for n in names {
                    if on {
                        set.insert(n);
                    } else {
                        set.remove(&n);
                        // "logAll" would switch the category back on.
                        set.remove("logAll");
                    }
                }
            }
            inst.log.debug = !set.is_empty();
            inst.log.enabled = if set.len() == all.len() {
                Vec::new()
            } else {
                // Keep the standard order (deterministic).
                all.iter()
                    .filter(|c| set.contains(**c))
                    .map(|c| c.to_string())
                    .collect()
            };
            Ok(fmi2OK)
        })
    }
}

// ---------------------------------------------------------------- instantiate, free

/// `fmuResourceLocation` (a `file:` URI: `file:///path`, `file://localhost/path`, `file:/path`,
/// percent-encoded) as a path.
pub fn resource_path(uri: &str) -> Result<PathBuf, String> {
    let rest = if let Some(r) = uri.strip_prefix("file://") {
        if r.starts_with('/') {
            r
        } else if let Some(r) = r.strip_prefix("localhost/") {
            &uri[uri.len() - r.len() - 1..]
        } else {
            return Err(format!(
                "resource URI {uri:?}: only local file URIs are supported"
            ));
        }
    } else if let Some(r) = uri.strip_prefix("file:") {
        if !r.starts_with('/') {
            return Err(format!(
                "resource URI {uri:?}: expected file:/absolute/path"
            ));
        }
        r
    } else {
        return Err(format!("resource URI {uri:?} is not a file: URI"));
    };
    // Windows: file:///C:/dir -> C:/dir.
    let rest = if cfg!(windows) && rest.len() > 2 && rest.as_bytes()[2] == b':' {
        &rest[1..]
    } else {
        rest
    };
    let b = rest.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("resource URI {uri:?}: bad percent escape at byte {i}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        Ok(PathBuf::from(std::ffi::OsString::from_vec(out)))
    }
    #[cfg(not(unix))]
    {
        String::from_utf8(out)
            .map(PathBuf::from)
            .map_err(|_| format!("resource URI {uri:?} is not UTF-8 after decoding"))
    }
}

unsafe fn opt_str<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        // SAFETY: the caller passes a NUL-terminated string (FMI).
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

/// fmi2Instantiate. NULL (after a logged line where a logger exists) when: `functions` or its
/// logger is NULL, the instance name is empty, `fmuType` is not co-simulation, the GUID differs
/// from `U::guid`, the resource URI is not a local file URI, the variable table is invalid, or
/// the unit fails to build.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate<U: Unit>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    // SAFETY: non-null, points to the master's struct for the duration of the call; copied.
    let f = unsafe { *functions };
    let Some(logger) = f.logger else {
        return std::ptr::null_mut();
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let name = unsafe { opt_str(instance_name) }.unwrap_or("");
        let log = CLogger::new(logger, f.componentEnvironment, name).into_log(logging_on != 0);
        let fail = |msg: String| {
            log.error(&format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        if name.is_empty() {
            return fail("instanceName is NULL, empty or not UTF-8".into());
        }
        if fmu_type != fmi2CoSimulation {
            return fail(format!(
                "fmuType {} requested; {} is a co-simulation FMU only (fmi2CoSimulation = 1)",
                fmu_type.0,
                U::MODEL_IDENTIFIER
            ));
        }
        let Some(guid) = (unsafe { opt_str(fmu_guid) }) else {
            return fail("fmuGUID is NULL or not UTF-8".into());
        };
        let resources = match unsafe { opt_str(fmu_resource_location) } {
            None | Some("") => None,
            Some(uri) => match resource_path(uri) {
                Ok(p) => Some(p),
                Err(e) => return fail(e),
            },
        };
        let unit = match U::instantiate(resources.as_deref(), &log) {
            Ok(u) => u,
            Err(e) => return fail(format!("{}: {e}", U::MODEL_IDENTIFIER)),
        };
        if let Err(e) = unit.variables().validate() {
            return fail(format!("invalid variable table: {e}"));
        }
        let own = unit.guid();
        if own != guid {
            return fail(format!(
                "GUID mismatch: the master passed {guid}, this binary of {} has {own} \
                 (modelDescription.xml and binary are from different builds or scenes)",
                U::MODEL_IDENTIFIER
            ));
        }
        let vr = unit.variables().vr_map();
        let inst = Box::new(Instance::<U> {
            magic: INSTANCE_MAGIC,
            unit,
            log,
            name: name.to_string(),
            env: f.componentEnvironment,
            state: MachineState::Instantiated,
            last_error: None,
            guid: own,
            vr,
            strings: Vec::new(),
            bools: Vec::new(),
            runs: Vec::new(),
            snapshots: HashSet::new(),
            serialized: None,
            stop_time: None,
        });
        Box::into_raw(inst) as fmi2Component
    }));
    match r {
        Ok(c) => c,
        Err(payload) => {
            let text = panic_text(&*payload);
            let _ = catch_unwind(AssertUnwindSafe(|| {
                let name = unsafe { opt_str(instance_name) }.unwrap_or("");
                CLogger::new(logger, f.componentEnvironment, name).call(
                    Level::Fatal,
                    "logStatusFatal",
                    &format!("fmi2Instantiate: panic: {text}"),
                )
            }));
            std::ptr::null_mut()
        }
    }
}

/// fmi2FreeInstance: allowed in every state (fatal included, so memory can be released); frees
/// the FMU states this instance still owns. NULL or an unknown pointer is ignored.
pub unsafe fn free_instance<U: Unit>(c: fmi2Component) {
    let Some(p) = (unsafe { instance_ptr::<U>(c) }) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a live instance made by `instantiate` (Box::into_raw).
        let mut inst = unsafe { Box::from_raw(p) };
        inst.magic = 0;
        for s in inst.snapshots.drain() {
            drop(unsafe { Box::from_raw(s as *mut Snapshot<U::State>) });
        }
        drop(inst);
    }));
}

// ---------------------------------------------------------------- experiment and modes

/// fmi2SetupExperiment (state instantiated).
pub unsafe fn setup_experiment<U: Unit>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2SetupExperiment",
            allowed::SETUP_EXPERIMENT,
            |inst| {
                if !start_time.is_finite() {
                    return reject(format!("startTime {start_time} is not finite"));
                }
                let stop = (stop_time_defined != fmi2False).then_some(stop_time);
                if let Some(s) = stop {
                    if s.is_nan() || s < start_time {
                        return reject(format!("stopTime {s} is before startTime {start_time}"));
                    }
                }
                inst.unit
                    .setup_experiment(start_time, stop)
                    .map_err(Fail::Unit)?;
                inst.stop_time = stop;
                Ok(fmi2OK)
            },
        )
    }
}

/// fmi2EnterInitializationMode: instantiated -> initializationMode.
pub unsafe fn enter_initialization_mode<U: Unit>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2EnterInitializationMode",
            allowed::ENTER_INIT,
            |inst| {
                inst.unit
                    .enter_initialization(&inst.log)
                    .map_err(Fail::Unit)?;
                inst.state = MachineState::InitializationMode;
                Ok(fmi2OK)
            },
        )
    }
}

/// fmi2ExitInitializationMode: initializationMode -> stepComplete.
pub unsafe fn exit_initialization_mode<U: Unit>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2ExitInitializationMode",
            allowed::EXIT_INIT,
            |inst| {
                inst.unit
                    .exit_initialization(&inst.log)
                    .map_err(Fail::Unit)?;
                inst.state = MachineState::StepComplete;
                Ok(fmi2OK)
            },
        )
    }
}

/// fmi2Terminate: stepComplete/stepFailed -> terminated.
pub unsafe fn terminate<U: Unit>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2Terminate", allowed::TERMINATE, |inst| {
            inst.unit.terminate(&inst.log).map_err(Fail::Unit)?;
            inst.state = MachineState::Terminated;
            Ok(fmi2OK)
        })
    }
}

/// fmi2Reset: any state but fatal -> instantiated.
pub unsafe fn reset<U: Unit>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2Reset", allowed::ALIVE, |inst| {
            inst.unit.reset(&inst.log).map_err(Fail::Unit)?;
            inst.state = MachineState::Instantiated;
            inst.stop_time = None;
            inst.last_error = None;
            Ok(fmi2OK)
        })
    }
}

// ---------------------------------------------------------------- Get / Set

/// Split the value references of one call into runs of consecutive elements of one variable.
fn plan(vr: &VrMap, base: BaseType, vrs: &[u32], runs: &mut Vec<Run>) -> Result<(), Fail> {
    runs.clear();
    let mut i = 0;
    while i < vrs.len() {
        let Some(b) = vr.block(base, vrs[i]) else {
            return reject(format!(
                "value reference {} (argument {i}) is not a {base:?} variable (valid: 0..{})",
                vrs[i],
                vr.count(base)
            ));
        };
        let end = b.first + b.len; // exclusive, fits: the table was validated
        let mut j = i + 1;
        while j < vrs.len() && vrs[j] < end && vrs[j].checked_sub(1) == Some(vrs[j - 1]) {
            j += 1;
        }
        runs.push(Run {
            var: b.var,
            start: (vrs[i] - b.first) as usize,
            from: i,
            to: j,
        });
        i = j;
    }
    Ok(())
}

/// Refuse an `nvr` larger than the number of value references of `base` before the arrays are
/// touched: such an nvr is a master bug (or a garbage count), and building a slice of it would
/// read past the master's arrays.
fn check_nvr(vr: &VrMap, base: BaseType, nvr: usize) -> Result<(), Fail> {
    let n = vr.count(base) as usize;
    if nvr > n {
        return reject(format!(
            "nvr = {nvr} is larger than the number of {base:?} variables ({n}): refused"
        ));
    }
    Ok(())
}

/// Whether `v` may be set in `state` (FMI 2.0 section 4.2.4 and the causality/variability
/// rules): inputs in instantiated/initializationMode/stepComplete; fixed parameters in
/// instantiated/initializationMode; tunable parameters also in stepComplete; outputs, locals,
/// calculated parameters and constants never.
fn check_settable(v: &VarSpec, state: MachineState) -> Result<(), Fail> {
    use MachineState as S;
    let ok = match (v.causality, v.variability) {
        (_, Variability::Constant) => false,
        (Causality::Input, _) => matches!(
            state,
            S::Instantiated | S::InitializationMode | S::StepComplete
        ),
        (Causality::Parameter, Variability::Tunable) => {
            matches!(
                state,
                S::Instantiated | S::InitializationMode | S::StepComplete
            )
        }
        (Causality::Parameter, _) => matches!(state, S::Instantiated | S::InitializationMode),
        _ => false,
    };
    if ok {
        Ok(())
    } else {
        reject(format!(
            "variable {:?} ({:?}, {:?}) cannot be set in state {state:?}",
            v.name, v.causality, v.variability
        ))
    }
}

fn elements(v: &VarSpec, r: &Run) -> String {
    let n = r.to - r.from;
    if v.len == 1 {
        format!("{:?}", v.name)
    } else {
        format!("{:?} elements {}..{}", v.name, r.start, r.start + n)
    }
}

/// Common part of the getters: null checks, value-reference plan.
unsafe fn get_values<U: Unit, T>(
    c: fmi2Component,
    func: &str,
    base: BaseType,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    mut read: impl FnMut(&mut Instance<U>, &Run, &mut [T]) -> Result<(), String>,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, func, allowed::GET, |inst| {
            if nvr == 0 {
                return Ok(fmi2OK);
            }
            if vr.is_null() || value.is_null() {
                return reject(format!("vr or value is NULL with nvr = {nvr}"));
            }
            check_nvr(&inst.vr, base, nvr)?;
            let vrs = std::slice::from_raw_parts(vr, nvr);
            let out = std::slice::from_raw_parts_mut(value, nvr);
            let mut runs = std::mem::take(&mut inst.runs);
            let res = plan(&inst.vr, base, vrs, &mut runs).and_then(|_| {
                for r in &runs {
                    read(inst, r, &mut out[r.from..r.to]).map_err(|e| {
                        let v = &inst.unit.variables().vars[r.var];
                        Fail::Reject(format!("{}: {e}", elements(v, r)))
                    })?;
                }
                Ok(fmi2OK)
            });
            inst.runs = runs;
            res
        })
    }
}

/// Common part of the setters: null checks, plan, settable checks on every variable BEFORE
/// the first write (a rejected call changes nothing).
unsafe fn set_values<U: Unit, T>(
    c: fmi2Component,
    func: &str,
    base: BaseType,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    mut write: impl FnMut(&mut Instance<U>, &Run, &[T]) -> Result<(), Fail>,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, func, allowed::SET, |inst| {
            if nvr == 0 {
                return Ok(fmi2OK);
            }
            if vr.is_null() || value.is_null() {
                return reject(format!("vr or value is NULL with nvr = {nvr}"));
            }
            check_nvr(&inst.vr, base, nvr)?;
            let vrs = std::slice::from_raw_parts(vr, nvr);
            let vals = std::slice::from_raw_parts(value, nvr);
            let mut runs = std::mem::take(&mut inst.runs);
            let res = plan(&inst.vr, base, vrs, &mut runs).and_then(|_| {
                for r in &runs {
                    check_settable(&inst.unit.variables().vars[r.var], inst.state)?;
                }
                for r in &runs {
                    write(inst, r, &vals[r.from..r.to]).map_err(|e| match e {
                        Fail::Unit(m) => {
                            let v = &inst.unit.variables().vars[r.var];
                            Fail::Unit(format!("{}: {m}", elements(v, r)))
                        }
                        other => other,
                    })?;
                }
                Ok(fmi2OK)
            });
            inst.runs = runs;
            res
        })
    }
}

/// fmi2GetReal: one `U::get_real` per run of consecutive value references of one variable,
/// writing straight into the master's array.
pub unsafe fn get_real<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        get_values::<U, f64>(
            c,
            "fmi2GetReal",
            BaseType::Real,
            vr,
            nvr,
            value,
            |i, r, out| i.unit.get_real(r.var, r.start, out),
        )
    }
}

/// fmi2GetInteger.
pub unsafe fn get_integer<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        get_values::<U, i32>(
            c,
            "fmi2GetInteger",
            BaseType::Integer,
            vr,
            nvr,
            value,
            |i, r, out| i.unit.get_integer(r.var, r.start, out),
        )
    }
}

/// fmi2GetBoolean (via a reused bool buffer).
pub unsafe fn get_boolean<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        get_values::<U, fmi2Boolean>(
            c,
            "fmi2GetBoolean",
            BaseType::Boolean,
            vr,
            nvr,
            value,
            |i, r, out| {
                let mut buf = std::mem::take(&mut i.bools);
                buf.clear();
                buf.resize(out.len(), false);
                let res = i.unit.get_boolean(r.var, r.start, &mut buf);
                for (o, &b) in out.iter_mut().zip(&buf) {
                    *o = if b { fmi2True } else { fmi2False };
                }
                i.bools = buf;
                res
            },
        )
    }
}

/// fmi2GetString: the returned pointers stay valid until the next fmi2GetString on this
/// instance (or fmi2FreeInstance).
pub unsafe fn get_string<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetString", allowed::GET, |inst| {
            if nvr == 0 {
                return Ok(fmi2OK);
            }
            if vr.is_null() || value.is_null() {
                return reject(format!("vr or value is NULL with nvr = {nvr}"));
            }
            check_nvr(&inst.vr, BaseType::String, nvr)?;
            let vrs = std::slice::from_raw_parts(vr, nvr);
            let out = std::slice::from_raw_parts_mut(value, nvr);
            inst.strings.clear();
            for (i, &r) in vrs.iter().enumerate() {
                let Some((var, _)) = inst.vr.lookup(BaseType::String, r) else {
                    return reject(format!(
                        "value reference {r} (argument {i}) is not a String variable (valid: 0..{})",
                        inst.vr.count(BaseType::String)
                    ));
                };
                let name = &inst.unit.variables().vars[var].name;
                let s = inst
                    .unit
                    .get_string(var)
                    .map_err(|e| Fail::Reject(format!("{name:?}: {e}")))?;
                let cs = CString::new(s)
                    .map_err(|_| Fail::Reject(format!("{name:?}: value contains a NUL byte")))?;
                // The CString's heap buffer does not move when `strings` grows.
                out[i] = cs.as_ptr();
                inst.strings.push(cs);
            }
            Ok(fmi2OK)
        })
    }
}

/// fmi2SetReal: one `U::set_real` per run.
pub unsafe fn set_real<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        set_values::<U, f64>(
            c,
            "fmi2SetReal",
            BaseType::Real,
            vr,
            nvr,
            value,
            |i, r, v| i.unit.set_real(r.var, r.start, v).map_err(Fail::Unit),
        )
    }
}

/// fmi2SetInteger.
pub unsafe fn set_integer<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        set_values::<U, i32>(
            c,
            "fmi2SetInteger",
            BaseType::Integer,
            vr,
            nvr,
            value,
            |i, r, v| i.unit.set_integer(r.var, r.start, v).map_err(Fail::Unit),
        )
    }
}

/// fmi2SetBoolean (non-zero is true).
pub unsafe fn set_boolean<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        set_values::<U, fmi2Boolean>(
            c,
            "fmi2SetBoolean",
            BaseType::Boolean,
            vr,
            nvr,
            value,
            |i, r, v| {
                let mut buf = std::mem::take(&mut i.bools);
                buf.clear();
                buf.extend(v.iter().map(|&b| b != fmi2False));
                let res = i.unit.set_boolean(r.var, r.start, &buf);
                i.bools = buf;
                res.map_err(Fail::Unit)
            },
        )
    }
}

/// fmi2SetString (each value must be non-NULL UTF-8).
pub unsafe fn set_string<U: Unit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        // Check every string before the first write (an absurd nvr is refused below first).
        let bound = instance_ptr::<U>(c).map(|p| (*p).vr.count(BaseType::String) as usize);
        if nvr > 0 && !value.is_null() && bound.is_some_and(|b| nvr <= b) {
            for (i, &p) in std::slice::from_raw_parts(value, nvr).iter().enumerate() {
                let bad = if p.is_null() {
                    Some("NULL")
                } else if CStr::from_ptr(p).to_str().is_err() {
                    Some("not UTF-8")
                } else {
                    None
                };
                if let Some(why) = bad {
                    return with_instance::<U>(c, "fmi2SetString", allowed::SET, |_| {
                        reject(format!("value {i} is {why}"))
                    });
                }
            }
        }
        set_values::<U, fmi2String>(
            c,
            "fmi2SetString",
            BaseType::String,
            vr,
            nvr,
            value,
            |i, r, v| {
                let s = CStr::from_ptr(v[0]).to_str().unwrap_or_default();
                i.unit.set_string(r.var, s).map_err(Fail::Unit)
            },
        )
    }
}

// ---------------------------------------------------------------- stepping

/// Most internal steps one fmi2DoStep may take ([`Unit::internal_step`]); a larger step is
/// refused before anything runs.
pub const MAX_INTERNAL_STEPS: u64 = 1_000_000;

/// Relative tolerance of the communication-point check: the master's time and the unit's
/// accumulate the same steps in different order, so they may differ by a few ulps per step.
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0) + 1e-12
}

/// fmi2DoStep (state stepComplete): checks `current` against `U::time()` within
/// [`time_tolerance`], `h > 0` finite; then `U::do_step(current, h)`. A unit error leaves the
/// unit as before the call (trait contract) and puts the instance in the error state, from
/// which fmi2SetFMUstate or fmi2Reset resume.
pub unsafe fn do_step<U: Unit>(
    c: fmi2Component,
    current: fmi2Real,
    h: fmi2Real,
    no_set_prior: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2DoStep", allowed::DO_STEP, |inst| {
            if !(h > 0.0 && h.is_finite()) {
                return reject(format!("communicationStepSize {h} must be > 0 and finite"));
            }
            if !current.is_finite() {
                return reject(format!("currentCommunicationPoint {current} is not finite"));
            }
            let t = inst.unit.time();
            if (current - t).abs() > time_tolerance(current) {
                return reject(format!(
                    "currentCommunicationPoint {current} differs from the unit time {t} \
                     (by {:.3e} s, tolerance {:.3e} s)",
                    current - t,
                    time_tolerance(current)
                ));
            }
            // FMI 2.0 §4.2.3 / §2.1.6: with stopTimeDefined the slave is not asked to compute
            // past stopTime.
            if let Some(stop) = inst.stop_time {
                if current + h > stop + time_tolerance(stop) {
                    return reject(format!(
                        "the step {current:e} + {h:e} s ends at {:e} s, past the stopTime \
                         {stop:e} s defined in fmi2SetupExperiment",
                        current + h
                    ));
                }
            }
            // A step needing an absurd number of internal steps is refused at once instead of
            // running (practically) forever.
            if let Some(dt) = inst.unit.internal_step() {
                let n = h / dt;
                if n.is_nan() || n > MAX_INTERNAL_STEPS as f64 {
                    return reject(format!(
                        "communicationStepSize {h:e} s needs {n:.3e} internal steps of {dt:e} s, \
                         more than the limit {MAX_INTERNAL_STEPS}: take smaller steps"
                    ));
                }
            }
            inst.unit.set_no_set_prior(no_set_prior != fmi2False);
            inst.unit
                .do_step(current, h, &inst.log)
                .map_err(|e| Fail::Unit(format!("step {current} + {h} failed: {e}")))?;
            Ok(fmi2OK)
        })
    }
}

fn unsupported(what: &str) -> Outcome {
    reject(format!("not supported: {what}"))
}

/// fmi2CancelStep: steps are synchronous, there is never one to cancel: fmi2Error.
pub unsafe fn cancel_step<U: Unit>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2CancelStep", allowed::ALIVE, |_| {
            unsupported("steps are synchronous (fmi2DoStep never returns fmi2Pending)")
        })
    }
}

/// fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false).
#[allow(clippy::too_many_arguments)]
pub unsafe fn get_directional_derivative<U: Unit>(
    c: fmi2Component,
    _unknown: *const fmi2ValueReference,
    _n_unknown: usize,
    _known: *const fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const fmi2Real,
    _dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2GetDirectionalDerivative",
            allowed::DIRECTIONAL_DERIVATIVE,
            |_| unsupported("directional derivatives (providesDirectionalDerivative=false)"),
        )
    }
}

/// fmi2SetRealInputDerivatives: not provided (canInterpolateInputs=false).
pub unsafe fn set_real_input_derivatives<U: Unit>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2SetRealInputDerivatives",
            allowed::SET_INPUT_DERIVATIVES,
            |_| unsupported("input derivatives (canInterpolateInputs=false)"),
        )
    }
}

/// fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0).
pub unsafe fn get_real_output_derivatives<U: Unit>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(
            c,
            "fmi2GetRealOutputDerivatives",
            allowed::GET_OUTPUT_DERIVATIVES,
            |_| unsupported("output derivatives (maxOutputDerivativeOrder=0)"),
        )
    }
}

/// fmi2GetStatus: only meaningful after fmi2Pending, which never happens: fmi2Error.
pub unsafe fn get_status<U: Unit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetStatus", allowed::STATUS, |_| {
            unsupported(&format!(
                "status kind {} (steps are synchronous, nothing is pending)",
                kind.0
            ))
        })
    }
}

/// fmi2GetRealStatus: `fmi2LastSuccessfulTime` gives `U::time()`; other kinds fmi2Error.
pub unsafe fn get_real_status<U: Unit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetRealStatus", allowed::STATUS, |inst| {
            if kind != fmi2LastSuccessfulTime {
                return unsupported(&format!(
                    "Real status kind {} (only fmi2LastSuccessfulTime)",
                    kind.0
                ));
            }
            if value.is_null() {
                return reject("value is NULL");
            }
            *value = inst.unit.time();
            Ok(fmi2OK)
        })
    }
}

/// fmi2GetIntegerStatus: no Integer status kind exists in FMI 2.0: fmi2Error.
pub unsafe fn get_integer_status<U: Unit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetIntegerStatus", allowed::STATUS, |_| {
            unsupported(&format!(
                "Integer status kind {} (FMI 2.0 defines none)",
                kind.0
            ))
        })
    }
}

/// fmi2GetBooleanStatus: `fmi2Terminated` gives false (the unit never asks to stop); others
/// fmi2Error.
pub unsafe fn get_boolean_status<U: Unit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetBooleanStatus", allowed::STATUS, |_| {
            if kind != fmi2Terminated {
                return unsupported(&format!(
                    "Boolean status kind {} (only fmi2Terminated)",
                    kind.0
                ));
            }
            if value.is_null() {
                return reject("value is NULL");
            }
            *value = fmi2False;
            Ok(fmi2OK)
        })
    }
}

/// fmi2GetStringStatus: `fmi2PendingStatus` only exists for pending steps: fmi2Error.
pub unsafe fn get_string_status<U: Unit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetStringStatus", allowed::STATUS, |_| {
            unsupported(&format!(
                "String status kind {} (nothing is ever pending)",
                kind.0
            ))
        })
    }
}

// ---------------------------------------------------------------- FMU state

/// The snapshot behind `s` if it is one of this instance's live states.
fn snapshot<'a, U: Unit>(
    inst: &Instance<U>,
    s: fmi2FMUstate,
) -> Result<&'a mut Snapshot<U::State>, Fail> {
    if s.is_null() {
        return reject("FMU state is NULL");
    }
    if !inst.snapshots.contains(&(s as usize)) {
        return reject(format!(
            "{s:p} is not a live FMU state of this instance (foreign, freed or made by another instance)"
        ));
    }
    // SAFETY: registered, so made by Box::into_raw here and not yet freed.
    let snap = unsafe { &mut *(s as *mut Snapshot<U::State>) };
    if snap.magic != SNAPSHOT_MAGIC {
        return reject(format!("{s:p} has a bad tag (memory corrupted?)"));
    }
    Ok(snap)
}

/// Store `machine` + `state` into `*slot`: a new snapshot when `*slot` is NULL, else overwrite
/// the (registered) one it points to.
unsafe fn store<U: Unit>(
    inst: &mut Instance<U>,
    slot: *mut fmi2FMUstate,
    machine: MachineState,
    state: U::State,
) -> Outcome {
    unsafe {
        if slot.is_null() {
            return reject("FMUstate (the pointer to the state) is NULL");
        }
        if (*slot).is_null() {
            let b = Box::new(Snapshot {
                magic: SNAPSHOT_MAGIC,
                machine,
                state,
            });
            let p = Box::into_raw(b);
            inst.snapshots.insert(p as usize);
            *slot = p as fmi2FMUstate;
        } else {
            let snap = snapshot::<U>(inst, *slot)?;
            snap.machine = machine;
            snap.state = state;
            if inst
                .serialized
                .as_ref()
                .is_some_and(|(a, _)| *a == *slot as usize)
            {
                inst.serialized = None;
            }
        }
        Ok(fmi2OK)
    }
}

/// fmi2GetFMUstate: the complete unit state plus the state-machine state.
pub unsafe fn get_fmu_state<U: Unit>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2GetFMUstate", allowed::ALIVE, |inst| {
            let s = inst.unit.save_state();
            let m = inst.state;
            store(inst, state, m, s)
        })
    }
}

/// fmi2SetFMUstate: restores the unit state AND the state-machine state it was taken in (so
/// after a failed step, i.e. in the error state, restoring a stepComplete state resumes).
pub unsafe fn set_fmu_state<U: Unit>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2SetFMUstate", allowed::ALIVE, |inst| {
            let snap = snapshot::<U>(inst, state)?;
            inst.unit.restore_state(&snap.state).map_err(Fail::Unit)?;
            inst.state = snap.machine;
            Ok(fmi2OK)
        })
    }
}

/// fmi2FreeFMUstate: NULL (or a NULL `*state`) is ignored; `*state` is set to NULL.
pub unsafe fn free_fmu_state<U: Unit>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2FreeFMUstate", allowed::ALIVE, |inst| {
            if state.is_null() || (*state).is_null() {
                return Ok(fmi2OK);
            }
            snapshot::<U>(inst, *state)?;
            let addr = *state as usize;
            inst.snapshots.remove(&addr);
            if inst.serialized.as_ref().is_some_and(|(a, _)| *a == addr) {
                inst.serialized = None;
            }
            drop(Box::from_raw(*state as *mut Snapshot<U::State>));
            *state = std::ptr::null_mut();
            Ok(fmi2OK)
        })
    }
}

fn encode<U: Unit>(inst: &Instance<U>, snap: &Snapshot<U::State>) -> Result<Vec<u8>, Fail> {
    crate::state::encode(
        U::MODEL_IDENTIFIER,
        &inst.guid,
        snap.machine as u8,
        &snap.state,
    )
    .map_err(Fail::Reject)
}

/// fmi2SerializedFMUstateSize (the bytes are kept for the following fmi2SerializeFMUstate).
pub unsafe fn serialized_fmu_state_size<U: Unit>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2SerializedFMUstateSize", allowed::ALIVE, |inst| {
            if size.is_null() {
                return reject("size is NULL");
            }
            let snap = snapshot::<U>(inst, state)?;
            let bytes = encode(inst, snap)?;
            *size = bytes.len();
            inst.serialized = Some((state as usize, bytes));
            Ok(fmi2OK)
        })
    }
}

/// fmi2SerializeFMUstate into `serialized_state` of `size` bytes (at least the size reported by
/// fmi2SerializedFMUstateSize). Format: see [`crate::state`].
pub unsafe fn serialize_fmu_state<U: Unit>(
    c: fmi2Component,
    state: fmi2FMUstate,
    serialized_state: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2SerializeFMUstate", allowed::ALIVE, |inst| {
            let snap = snapshot::<U>(inst, state)?;
            let bytes = match inst.serialized.take() {
                Some((a, b)) if a == state as usize => b,
                _ => encode(inst, snap)?,
            };
            if size < bytes.len() {
                let n = bytes.len();
                inst.serialized = Some((state as usize, bytes));
                return reject(format!("buffer of {size} bytes, the state needs {n}"));
            }
            if serialized_state.is_null() {
                return reject("serializedState is NULL");
            }
            std::ptr::copy_nonoverlapping(bytes.as_ptr(), serialized_state as *mut u8, bytes.len());
            Ok(fmi2OK)
        })
    }
}

/// fmi2DeSerializeFMUstate: checks magic, version, model identifier, GUID, length and checksum
/// before decoding; a new state (or the registered `*state`, overwritten).
pub unsafe fn de_serialize_fmu_state<U: Unit>(
    c: fmi2Component,
    serialized_state: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with_instance::<U>(c, "fmi2DeSerializeFMUstate", allowed::ALIVE, |inst| {
            if serialized_state.is_null() {
                return reject("serializedState is NULL");
            }
            let bytes = std::slice::from_raw_parts(serialized_state as *const u8, size);
            let (code, s) =
                crate::state::decode::<U::State>(bytes, U::MODEL_IDENTIFIER, &inst.guid)
                    .map_err(Fail::Reject)?;
            let Some(machine) = MachineState::from_code(code) else {
                return reject(format!("bad state-machine code {code}"));
            };
            store(inst, state, machine, s)
        })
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
