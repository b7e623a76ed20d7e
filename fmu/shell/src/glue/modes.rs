//! The experiment and the mode changes: fmi2SetupExperiment, fmi2EnterInitializationMode,
//! fmi2ExitInitializationMode, fmi2Terminate, fmi2Reset.
//! Every function is `unsafe` with the safety contract of [`super`]'s module doc.

use super::{reject, with_instance, Fail};
use crate::ffi::*;
use crate::instance::{allowed, MachineState};
use crate::unit::Unit;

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
