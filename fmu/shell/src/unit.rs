//! The one trait a unit implements, and a unit's `modelDescription.xml`
//! ([`model_description_xml`]). Everything FMI-specific (state machine, argument checks,
//! value-reference lookup, logging, FMU state handling, panics) lives in the shell, not here.

use crate::log::Log;
use crate::modeldesc::Experiment;
use crate::vars::VarTable;
use serde::{de::DeserializeOwned, Serialize};
use std::path::Path;

/// Result of a unit call: `Err(message)` becomes fmi2Error with the message logged
/// (category `logStatusError`).
pub type UnitResult<T = ()> = Result<T, String>;

/// A co-simulation unit behind the generic FMI 2.0 shell.
///
/// Field blocks: a variable of the table may have `len > 1`; it then owns `len` consecutive value
/// references, one per grid cell in `hotbed::grid` order. Block calls get the variable's index
/// in the table and the element range, so one fmi2GetReal over a block is one call here.
pub trait Unit: Sized + Send + 'static {
    /// `modelIdentifier` in the model description and the name of the shared library.
    const MODEL_IDENTIFIER: &'static str;

    /// The complete state, as saved by fmi2GetFMUstate and serialised by fmi2SerializeFMUstate.
    /// Restoring it and stepping again must give bit-identical outputs.
    type State: Clone + Serialize + DeserializeOwned + Send + 'static;

    /// Build the unit from the FMU's `resources/` folder (fmuResourceLocation as a path).
    fn instantiate(resources: Option<&Path>, log: &Log) -> UnitResult<Self>;

    /// The variable table: generates modelDescription.xml and the value references, and the
    /// GUID that fmi2Instantiate checks.
    fn variables(&self) -> &VarTable;

    /// The GUID fmi2Instantiate compares with the master's `fmuGUID` (and the one to write
    /// into modelDescription.xml). Default: [`VarTable::guid`] of the table alone; a unit whose
    /// behaviour depends on a scene should return `self.variables().guid(scene_text)`.
    fn guid(&self) -> String {
        self.variables().guid("")
    }

    /// fmi2SetupExperiment.
    fn setup_experiment(&mut self, _start_time: f64, _stop_time: Option<f64>) -> UnitResult {
        Ok(())
    }
    /// fmi2EnterInitializationMode.
    fn enter_initialization(&mut self, _log: &Log) -> UnitResult {
        Ok(())
    }
    /// fmi2ExitInitializationMode: parameters are final from here on.
    fn exit_initialization(&mut self, _log: &Log) -> UnitResult {
        Ok(())
    }

    /// Read elements `start .. start + out.len()` of Real variable `var` (index in the table).
    fn get_real(&self, var: usize, start: usize, out: &mut [f64]) -> UnitResult;
    /// Write elements of a Real variable. Input blocks are validated when stepping, so that a
    /// bad value is reported with its field and cell and the step is refused.
    fn set_real(&mut self, var: usize, start: usize, values: &[f64]) -> UnitResult;
    fn get_integer(&self, _var: usize, _start: usize, _out: &mut [i32]) -> UnitResult {
        Err("this unit has no Integer variables".into())
    }
    fn set_integer(&mut self, _var: usize, _start: usize, _values: &[i32]) -> UnitResult {
        Err("this unit has no settable Integer variables".into())
    }
    fn get_boolean(&self, _var: usize, _start: usize, _out: &mut [bool]) -> UnitResult {
        Err("this unit has no Boolean variables".into())
    }
    fn set_boolean(&mut self, _var: usize, _start: usize, _values: &[bool]) -> UnitResult {
        Err("this unit has no settable Boolean variables".into())
    }
    fn get_string(&self, _var: usize) -> UnitResult<String> {
        Err("this unit has no String variables".into())
    }
    fn set_string(&mut self, _var: usize, _value: &str) -> UnitResult {
        Err("this unit has no settable String variables".into())
    }

    /// Unit time \[s\].
    fn time(&self) -> f64;

    /// The unit's internal (solver) step \[s\], if it has a fixed one: the shell refuses an
    /// fmi2DoStep needing more than [`crate::glue::MAX_INTERNAL_STEPS`] of them at once.
    fn internal_step(&self) -> Option<f64> {
        None
    }

    /// Advance from `t` (equal to [`Unit::time`], checked by the shell) by `h > 0`, which
    /// ends at or before the stopTime of fmi2SetupExperiment (checked by the shell).
    /// On `Err` the unit's state must be as it was before the call, unless the last
    /// [`Unit::set_no_set_prior`] said `true`: then the state may be left part-way (FMI 2.0
    /// §2.1.3: after fmi2Error only fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance continue,
    /// and the master has promised not to go back to an earlier state).
    fn do_step(&mut self, t: f64, h: f64, log: &Log) -> UnitResult;

    /// The noSetFMUStatePriorToCurrentPoint of the coming fmi2DoStep (the shell calls this
    /// before every [`Unit::do_step`]). A unit may skip its rollback copy of the state when it
    /// is `true`; the default ignores it.
    fn set_no_set_prior(&mut self, _no_set_prior: bool) {}

    /// fmi2Terminate: the simulation is over (flush output files, ...). Getters stay usable.
    fn terminate(&mut self, _log: &Log) -> UnitResult {
        Ok(())
    }

    /// fmi2Reset: back to the state right after instantiation.
    fn reset(&mut self, log: &Log) -> UnitResult;

    /// Snapshot of the complete state.
    fn save_state(&self) -> Self::State;
    /// Restore a snapshot taken by [`Unit::save_state`] (of this unit type and GUID).
    fn restore_state(&mut self, state: &Self::State) -> UnitResult;
}

/// `modelDescription.xml` of a unit: model identifier [`Unit::MODEL_IDENTIFIER`], GUID
/// [`Unit::guid`], [`crate::vars::NamingConvention::DEFAULT`].
pub fn model_description_xml<U: Unit>(
    unit: &U,
    model_name: &str,
    description: &str,
    experiment: Option<Experiment>,
) -> String {
    unit.variables()
        .model_description(
            model_name,
            U::MODEL_IDENTIFIER,
            &unit.guid(),
            description,
            experiment,
        )
        .to_xml()
}
