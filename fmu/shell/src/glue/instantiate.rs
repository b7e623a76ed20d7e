//! fmi2GetTypesPlatform, fmi2GetVersion, fmi2SetDebugLogging, and an instance's life:
//! fmi2Instantiate (the resource location as a path, the logger) and fmi2FreeInstance.
//! Every function is `unsafe` with the safety contract of [`super`]'s module doc.

use super::{instance_ptr, panic_text, reject, with_instance};
use crate::ffi::*;
use crate::instance::{allowed, CLogger, Instance, MachineState, Snapshot, INSTANCE_MAGIC};
use crate::log::{Level, CATEGORIES};
use crate::unit::Unit;
use std::collections::HashSet;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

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
