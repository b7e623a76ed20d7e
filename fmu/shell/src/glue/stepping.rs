//! fmi2DoStep (the time checks, the internal steps) and what the shell does not support:
//! cancelling, derivatives, the status queries.
//! Every function is `unsafe` with the safety contract of [`super`]'s module doc.

use super::{reject, with_instance, Fail, Outcome};
use crate::ffi::*;
use crate::instance::allowed;
use crate::unit::Unit;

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
