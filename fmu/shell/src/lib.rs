//! The generic FMI 2.0 co-simulation shell, written once for every hotbed unit (after the
//! modelica Reference-FMUs, whose `fmi2Functions.c` is shared by all their models).
//!
//! A unit implements [`Unit`]; `fmi2_shell::export_fmi2!(MyUnit);` at the top level of its
//! cdylib crate generates the 34 `fmi2*` C functions (25 common + 9 co-simulation), each a thin
//! `#[no_mangle]` wrapper around the generic function of the same name in [`glue`], and one
//! export that is not FMI, `hotbedShareStopFlag` (a host's stop flag, see [`stop`]).
//! [`VarTable`] generates the value references and `modelDescription.xml`
//! ([`VarTable::model_description`], [`model_description_xml`]).
//!
//! # Variables, value references, GUID
//! Value references are numbered per base type (Real, Integer, Boolean, String), from 0,
//! consecutively in table order; a block of `len` elements takes `len` consecutive references
//! ([`VarTable::vr_map`]). fmi2Get/Set* split the references of a call into runs of
//! consecutive elements of one variable and make one unit call per run (a whole field block
//! in one `get_real`, written straight into the master's array). Block elements are named
//! `name[k]`, `k` the 0-based cell index ([`NamingConvention::Flat`], the default) or 1-based
//! ([`NamingConvention::Structured`]); a `len == 1` variable keeps its plain name. The GUID is
//! [`Unit::guid`] (default [`VarTable::guid`]`("")`, FNV-1a 128 of the table and a scene text).
//!
//! # State machine
//! The states of the FMI 2.0 co-simulation table: instantiated -> (fmi2EnterInitializationMode)
//! initializationMode -> (fmi2ExitInitializationMode) stepComplete -> (fmi2Terminate)
//! terminated; error; fatal. stepInProgress/stepCanceled never occur (synchronous steps) and
//! stepFailed is never entered (we do not return fmi2Discard). Every function checks its own
//! set of allowed states ([`instance::allowed`], the masks of the Reference-FMUs); a call in
//! another state returns fmi2Error, logs the function and the state, and changes nothing.
//!
//! # Errors
//! - A unit polling [`stop::requested`] in a long step (hotbed's gas and DEM units do, once per
//!   internal step) ends it with an `Err` naming the signal when its host asked to stop
//!   (SIGINT / SIGTERM): fmi2Error with the message logged. The host shares its flag through
//!   the one export that is not FMI, `hotbedShareStopFlag` (see [`stop`]).
//! - Calls the shell rejects before anything changed (wrong state, NULL pointer, unknown value
//!   reference, an `nvr` larger than the number of variables of that base type, setting an
//!   output or a fixed parameter after initialization, DoStep time mismatch, `h <= 0`, a step
//!   ending past the stopTime of fmi2SetupExperiment, a step needing more than
//!   [`glue::MAX_INTERNAL_STEPS`] internal steps of [`Unit::internal_step`], a bad FMU-state
//!   buffer) return fmi2Error, log why, and leave the state machine where it was (as the
//!   Reference-FMUs do).
//! - An `Err` from the unit in a call that changes it (DoStep, Set*, the mode changes, Reset,
//!   SetFMUstate) returns fmi2Error and moves the instance to the **error** state. The unit
//!   contract says a failed `do_step` leaves the unit as before the call, so in the error state
//!   the getters still return the values of the last good communication point, and
//!   fmi2GetFMUstate, fmi2SetFMUstate, fmi2Reset, fmi2SetDebugLogging and fmi2FreeInstance are
//!   allowed. fmi2SetFMUstate restores the unit state *and the state-machine state the snapshot
//!   was taken in*: a master that saved a state at a stepComplete point restores it and calls
//!   fmi2DoStep again (e.g. with a smaller step). An `Err` from a getter is fmi2Error without a
//!   state change.
//! - A panic anywhere inside an exported function is caught (`catch_unwind`; do not build the
//!   FMU crates with `panic = "abort"`), logged with its message under `logStatusFatal`, and
//!   returns fmi2Fatal (NULL from fmi2Instantiate); the instance goes to **fatal**, where only
//!   fmi2FreeInstance is accepted.
//! - fmi2Instantiate returns NULL without logging when `functions` or its logger is NULL.
//! - Every message goes through the master's logger with the format `"%s"`; error and fatal
//!   messages are passed on even with debug logging off.
//!
//! # FMU states
//! An `fmi2FMUstate` is a box of (tag, state-machine state, `U::State`). Each instance keeps a
//! registry of the states it made, and a pointer not in it (another instance's, freed, garbage)
//! is rejected *without being dereferenced*; states are therefore per instance. States still
//! alive are freed by fmi2FreeInstance. The serialized format is described in [`state`]. An
//! `fmi2Component` is checked only by the tag in its first word: a dangling or foreign
//! component pointer cannot be detected reliably (the standard's limit too).
//!
//! # Not supported (fmi2Error with a logged reason)
//! Directional derivatives, input/output derivatives, fmi2CancelStep, fmi2GetStatus and the
//! pending-status kinds. fmi2GetRealStatus(fmi2LastSuccessfulTime) returns the unit time and
//! fmi2GetBooleanStatus(fmi2Terminated) returns false. Memory is allocated with Rust's
//! allocator, not the master's `allocateMemory`.

pub mod cadence;
pub mod ffi;
pub mod glue;
pub mod hash;
pub mod instance;
pub mod log;
pub mod modeldesc;
pub mod state;
pub mod stop;
pub mod unit;
pub mod vars;

pub use instance::{Instance, MachineState};
pub use log::{Level, Log};
pub use modeldesc::{Experiment, ModelInfo};
pub use unit::{model_description_xml, Unit, UnitResult};
pub use vars::{
    BaseType, Causality, NamingConvention, VarSpec, VarTable, VarType, Variability, VrBlock, VrMap,
};

/// Generate the 34 FMI 2.0 co-simulation functions for unit type `$unit` (use once, at the top
/// level of a cdylib crate, or of a test binary to call them directly by name).
///
/// Each function forwards to the generic function of the same name in [`glue`].
#[macro_export]
macro_rules! export_fmi2 {
    ($unit:ty) => {
        /// FMI 2.0 `fmi2GetTypesPlatform`.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub extern "C" fn fmi2GetTypesPlatform() -> $crate::ffi::fmi2String {
            $crate::glue::get_types_platform()
        }
        /// FMI 2.0 `fmi2GetVersion`.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub extern "C" fn fmi2GetVersion() -> $crate::ffi::fmi2String {
            $crate::glue::get_version()
        }
        /// FMI 2.0 `fmi2SetDebugLogging`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::ffi::fmi2Component,
            logging_on: $crate::ffi::fmi2Boolean,
            n_categories: usize,
            categories: *const $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            unsafe {
                $crate::glue::set_debug_logging::<$unit>(c, logging_on, n_categories, categories)
            }
        }
        /// FMI 2.0 `fmi2Instantiate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Instantiate(
            instance_name: $crate::ffi::fmi2String,
            fmu_type: $crate::ffi::fmi2Type,
            fmu_guid: $crate::ffi::fmi2String,
            fmu_resource_location: $crate::ffi::fmi2String,
            functions: *const $crate::ffi::fmi2CallbackFunctions,
            visible: $crate::ffi::fmi2Boolean,
            logging_on: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Component {
            unsafe {
                $crate::glue::instantiate::<$unit>(
                    instance_name,
                    fmu_type,
                    fmu_guid,
                    fmu_resource_location,
                    functions,
                    visible,
                    logging_on,
                )
            }
        }
        /// FMI 2.0 `fmi2FreeInstance`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::ffi::fmi2Component) {
            unsafe { $crate::glue::free_instance::<$unit>(c) }
        }
        /// FMI 2.0 `fmi2SetupExperiment`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::ffi::fmi2Component,
            tolerance_defined: $crate::ffi::fmi2Boolean,
            tolerance: $crate::ffi::fmi2Real,
            start_time: $crate::ffi::fmi2Real,
            stop_time_defined: $crate::ffi::fmi2Boolean,
            stop_time: $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            unsafe {
                $crate::glue::setup_experiment::<$unit>(
                    c,
                    tolerance_defined,
                    tolerance,
                    start_time,
                    stop_time_defined,
                    stop_time,
                )
            }
        }
        /// FMI 2.0 `fmi2EnterInitializationMode`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::enter_initialization_mode::<$unit>(c) }
        }
        /// FMI 2.0 `fmi2ExitInitializationMode`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::exit_initialization_mode::<$unit>(c) }
        }
        /// FMI 2.0 `fmi2Terminate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Terminate(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::terminate::<$unit>(c) }
        }
        /// FMI 2.0 `fmi2Reset`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2Reset(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::reset::<$unit>(c) }
        }
        $crate::__fmi2_get_set!($unit, fmi2GetReal, get_real, *mut $crate::ffi::fmi2Real);
        $crate::__fmi2_get_set!(
            $unit,
            fmi2GetInteger,
            get_integer,
            *mut $crate::ffi::fmi2Integer
        );
        $crate::__fmi2_get_set!(
            $unit,
            fmi2GetBoolean,
            get_boolean,
            *mut $crate::ffi::fmi2Boolean
        );
        $crate::__fmi2_get_set!(
            $unit,
            fmi2GetString,
            get_string,
            *mut $crate::ffi::fmi2String
        );
        $crate::__fmi2_get_set!($unit, fmi2SetReal, set_real, *const $crate::ffi::fmi2Real);
        $crate::__fmi2_get_set!(
            $unit,
            fmi2SetInteger,
            set_integer,
            *const $crate::ffi::fmi2Integer
        );
        $crate::__fmi2_get_set!(
            $unit,
            fmi2SetBoolean,
            set_boolean,
            *const $crate::ffi::fmi2Boolean
        );
        $crate::__fmi2_get_set!(
            $unit,
            fmi2SetString,
            set_string,
            *const $crate::ffi::fmi2String
        );
        /// FMI 2.0 `fmi2GetFMUstate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::get_fmu_state::<$unit>(c, state) }
        }
        /// FMI 2.0 `fmi2SetFMUstate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::set_fmu_state::<$unit>(c, state) }
        }
        /// FMI 2.0 `fmi2FreeFMUstate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::free_fmu_state::<$unit>(c, state) }
        }
        /// FMI 2.0 `fmi2SerializedFMUstateSize`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            size: *mut usize,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::serialized_fmu_state_size::<$unit>(c, state, size) }
        }
        /// FMI 2.0 `fmi2SerializeFMUstate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            serialized_state: *mut $crate::ffi::fmi2Byte,
            size: usize,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::serialize_fmu_state::<$unit>(c, state, serialized_state, size) }
        }
        /// FMI 2.0 `fmi2DeSerializeFMUstate`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            serialized_state: *const $crate::ffi::fmi2Byte,
            size: usize,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            unsafe {
                $crate::glue::de_serialize_fmu_state::<$unit>(c, serialized_state, size, state)
            }
        }
        /// FMI 2.0 `fmi2GetDirectionalDerivative` (not supported: fmi2Error).
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::ffi::fmi2Component,
            unknown: *const $crate::ffi::fmi2ValueReference,
            n_unknown: usize,
            known: *const $crate::ffi::fmi2ValueReference,
            n_known: usize,
            dv_known: *const $crate::ffi::fmi2Real,
            dv_unknown: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            unsafe {
                $crate::glue::get_directional_derivative::<$unit>(
                    c, unknown, n_unknown, known, n_known, dv_known, dv_unknown,
                )
            }
        }
        /// FMI 2.0 `fmi2SetRealInputDerivatives` (not supported: fmi2Error).
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::fmi2Integer,
            value: *const $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::set_real_input_derivatives::<$unit>(c, vr, nvr, order, value) }
        }
        /// FMI 2.0 `fmi2GetRealOutputDerivatives` (not supported: fmi2Error).
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            order: *const $crate::ffi::fmi2Integer,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::get_real_output_derivatives::<$unit>(c, vr, nvr, order, value) }
        }
        /// FMI 2.0 `fmi2DoStep`.
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::ffi::fmi2Component,
            current_communication_point: $crate::ffi::fmi2Real,
            communication_step_size: $crate::ffi::fmi2Real,
            no_set_fmu_state_prior: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            unsafe {
                $crate::glue::do_step::<$unit>(
                    c,
                    current_communication_point,
                    communication_step_size,
                    no_set_fmu_state_prior,
                )
            }
        }
        /// Not FMI: a host shares its stop flag (see `fmi2_shell::stop`), polled by long
        /// steps so that SIGINT / SIGTERM end them.
        /// # Safety
        /// `flag` is null or outlives the library (see `fmi2_shell::stop::share`).
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn hotbedShareStopFlag(flag: *const ::std::sync::atomic::AtomicI32) {
            unsafe { $crate::stop::share(flag) }
        }
        /// FMI 2.0 `fmi2CancelStep` (steps are synchronous: fmi2Error).
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn fmi2CancelStep(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::cancel_step::<$unit>(c) }
        }
        $crate::__fmi2_status!($unit, fmi2GetStatus, get_status, $crate::ffi::fmi2Status);
        $crate::__fmi2_status!(
            $unit,
            fmi2GetRealStatus,
            get_real_status,
            $crate::ffi::fmi2Real
        );
        $crate::__fmi2_status!(
            $unit,
            fmi2GetIntegerStatus,
            get_integer_status,
            $crate::ffi::fmi2Integer
        );
        $crate::__fmi2_status!(
            $unit,
            fmi2GetBooleanStatus,
            get_boolean_status,
            $crate::ffi::fmi2Boolean
        );
        $crate::__fmi2_status!(
            $unit,
            fmi2GetStringStatus,
            get_string_status,
            $crate::ffi::fmi2String
        );
    };
}

/// Implementation detail of [`export_fmi2!`]: one fmi2Get*/fmi2Set* function.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_get_set {
    ($unit:ty, $name:ident, $glue:ident, $ptr:ty) => {
        #[doc = concat!("FMI 2.0 `", stringify!($name), "`.")]
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn $name(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            nvr: usize,
            value: $ptr,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::$glue::<$unit>(c, vr, nvr, value) }
        }
    };
}

/// Implementation detail of [`export_fmi2!`]: one fmi2Get*Status function.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_status {
    ($unit:ty, $name:ident, $glue:ident, $val:ty) => {
        #[doc = concat!("FMI 2.0 `", stringify!($name), "`.")]
        /// # Safety
        /// Arguments as the FMI 2.0 standard requires.
        #[no_mangle]
        #[allow(non_snake_case)]
        pub unsafe extern "C" fn $name(
            c: $crate::ffi::fmi2Component,
            kind: $crate::ffi::fmi2StatusKind,
            value: *mut $val,
        ) -> $crate::ffi::fmi2Status {
            unsafe { $crate::glue::$glue::<$unit>(c, kind, value) }
        }
    };
}
