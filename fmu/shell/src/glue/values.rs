//! fmi2Get/Set Real, Integer, Boolean, String: the value references of a call checked and cut
//! into runs of consecutive elements of one variable, one unit call per run.
//! Every function is `unsafe` with the safety contract of [`super`]'s module doc.

use super::{instance_ptr, reject, with_instance, Fail};
use crate::ffi::*;
use crate::instance::{allowed, Instance, MachineState, Run};
use crate::unit::Unit;
use crate::vars::{BaseType, Causality, VarSpec, Variability, VrMap};
use std::ffi::{CStr, CString};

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
