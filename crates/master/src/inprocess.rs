//! The in-process path: a hotbed unit driven by direct Rust calls through the same
//! [`CoSimUnit`] interface, without the C boundary. Value references and names come from the
//! unit's own variable table, exactly as in its exported model description, so the two paths
//! are interchangeable and their results comparable to round-off.

use super::fmu::FmuError;
use super::unit::{CoSimUnit, SavedState};
use fmi2_shell::vars::{BaseType, VrMap};
use fmi2_shell::{Log, Unit};
use modeldescription::ModelDescription;
use std::path::Path;

/// A unit `U` called directly.
pub struct InProcess<U: Unit> {
    pub unit: U,
    name: String,
    md: ModelDescription,
    map: VrMap,
    log: Log,
    states: Vec<Option<U::State>>,
    /// The stopTime of `setup`, checked by `do_step` as the FMI shell does.
    stop: Option<f64>,
    /// noSetFMUStatePriorToCurrentPoint for `do_step` (true unless a scheme may roll back, as
    /// for an FMU instance).
    no_set_prior: bool,
}

impl<U: Unit> InProcess<U> {
    /// Instantiate `U` from a resources folder (as the FMU would).
    pub fn new(name: &str, resources: &Path) -> Result<Self, FmuError> {
        let log = Log::to_fn(std::sync::Arc::new(
            |level: fmi2_shell::Level, cat: &str, msg: &str| match level {
                fmi2_shell::Level::Ok => log::debug!("{cat}: {msg}"),
                fmi2_shell::Level::Warning => log::warn!("{cat}: {msg}"),
                _ => log::error!("{cat}: {msg}"),
            },
        ));
        let unit =
            U::instantiate(Some(resources), &log).map_err(|m| err(name, "instantiate", m))?;
        let md = unit.variables().model_description(
            U::MODEL_IDENTIFIER,
            U::MODEL_IDENTIFIER,
            &unit.guid(),
            "",
            None,
        );
        let map = unit.variables().vr_map();
        Ok(InProcess {
            unit,
            name: name.to_string(),
            md,
            map,
            log,
            states: Vec::new(),
            stop: None,
            no_set_prior: true,
        })
    }

    /// Call `f(var, start, range)` for each run of consecutive value references of one variable.
    fn runs(
        &self,
        vrs: &[u32],
        mut f: impl FnMut(usize, usize, std::ops::Range<usize>) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut n = 0;
        while n < vrs.len() {
            let b = *self
                .map
                .block(BaseType::Real, vrs[n])
                .ok_or_else(|| format!("value reference {} is not a Real variable", vrs[n]))?;
            let start = (vrs[n] - b.first) as usize;
            let mut m = n + 1;
            while m < vrs.len() && vrs[m] == vrs[m - 1].wrapping_add(1) && vrs[m] < b.first + b.len
            {
                m += 1;
            }
            f(b.var, start, n..m)?;
            n = m;
        }
        Ok(())
    }
}

fn err(unit: &str, call: &str, messages: String) -> FmuError {
    FmuError::Call {
        unit: unit.to_string(),
        call: call.to_string(),
        status: "Err".into(),
        messages,
    }
}

impl<U: Unit> CoSimUnit for InProcess<U> {
    fn name(&self) -> &str {
        &self.name
    }
    fn description(&self) -> &ModelDescription {
        &self.md
    }
    fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), FmuError> {
        self.stop = stop;
        self.unit
            .setup_experiment(start, stop)
            .map_err(|m| err(&self.name, "setup_experiment", m))
    }
    fn enter_init(&mut self) -> Result<(), FmuError> {
        self.unit
            .enter_initialization(&self.log)
            .map_err(|m| err(&self.name, "enter_initialization", m))
    }
    fn exit_init(&mut self) -> Result<(), FmuError> {
        self.unit
            .exit_initialization(&self.log)
            .map_err(|m| err(&self.name, "exit_initialization", m))
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        let unit = &self.unit;
        let r = self.runs(vrs, |var, start, range| {
            unit.get_real(var, start, &mut out[range])
        });
        r.map_err(|m| err(&self.name, "get_real", m))
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        let mut runs = Vec::new();
        self.runs(vrs, |var, start, range| {
            runs.push((var, start, range));
            Ok(())
        })
        .map_err(|m| err(&self.name, "set_real", m.clone()))?;
        for (var, start, range) in runs {
            self.unit
                .set_real(var, start, &values[range])
                .map_err(|m| err(&self.name, "set_real", m))?;
        }
        Ok(())
    }
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        let (var, _) = self
            .map
            .lookup(BaseType::String, vr)
            .ok_or_else(|| err(&self.name, "set_string", format!("no String vr {vr}")))?;
        self.unit
            .set_string(var, value)
            .map_err(|m| err(&self.name, "set_string", m))
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            let (var, k) = self
                .map
                .lookup(BaseType::Integer, *vr)
                .ok_or_else(|| err(&self.name, "get_integer", format!("no Integer vr {vr}")))?;
            self.unit
                .get_integer(var, k, std::slice::from_mut(o))
                .map_err(|m| err(&self.name, "get_integer", m))?;
        }
        Ok(())
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        for (vr, v) in vrs.iter().zip(values) {
            let (var, k) = self
                .map
                .lookup(BaseType::Integer, *vr)
                .ok_or_else(|| err(&self.name, "set_integer", format!("no Integer vr {vr}")))?;
            self.unit
                .set_integer(var, k, std::slice::from_ref(v))
                .map_err(|m| err(&self.name, "set_integer", m))?;
        }
        Ok(())
    }
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            let (var, k) = self
                .map
                .lookup(BaseType::Boolean, *vr)
                .ok_or_else(|| err(&self.name, "get_boolean", format!("no Boolean vr {vr}")))?;
            self.unit
                .get_boolean(var, k, std::slice::from_mut(o))
                .map_err(|m| err(&self.name, "get_boolean", m))?;
        }
        Ok(())
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        for (vr, v) in vrs.iter().zip(values) {
            let (var, k) = self
                .map
                .lookup(BaseType::Boolean, *vr)
                .ok_or_else(|| err(&self.name, "set_boolean", format!("no Boolean vr {vr}")))?;
            self.unit
                .set_boolean(var, k, std::slice::from_ref(v))
                .map_err(|m| err(&self.name, "set_boolean", m))?;
        }
        Ok(())
    }
    fn get_strings(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        vrs.iter()
            .map(|vr| {
                let (var, _) = self
                    .map
                    .lookup(BaseType::String, *vr)
                    .ok_or_else(|| err(&self.name, "get_string", format!("no String vr {vr}")))?;
                self.unit
                    .get_string(var)
                    .map_err(|m| err(&self.name, "get_string", m))
            })
            .collect()
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        // The checks of the FMI shell's fmi2DoStep that protect the unit (same messages).
        if let Some(stop) = self.stop {
            if t + h > stop + fmi2_shell::glue::time_tolerance(stop) {
                return Err(err(
                    &self.name,
                    "do_step",
                    format!("the step {t:e} + {h:e} s ends past the stopTime {stop:e} s"),
                ));
            }
        }
        if let Some(dt) = self.unit.internal_step() {
            let n = h / dt;
            if n.is_nan() || n > fmi2_shell::glue::MAX_INTERNAL_STEPS as f64 {
                return Err(err(
                    &self.name,
                    "do_step",
                    format!(
                        "communicationStepSize {h:e} s needs {n:.3e} internal steps of {dt:e} s, \
                         more than the limit {}",
                        fmi2_shell::glue::MAX_INTERNAL_STEPS
                    ),
                ));
            }
        }
        self.unit.set_no_set_prior(self.no_set_prior);
        self.unit
            .do_step(t, h, &self.log)
            .map_err(|m| err(&self.name, "do_step", m))
    }
    fn set_may_roll_back(&mut self, may: bool) {
        self.no_set_prior = !may;
    }
    fn save(&mut self) -> Result<SavedState, FmuError> {
        let s = self.unit.save_state();
        let slot = self.states.iter().position(Option::is_none);
        let idx = match slot {
            Some(i) => {
                self.states[i] = Some(s);
                i
            }
            None => {
                self.states.push(Some(s));
                self.states.len() - 1
            }
        };
        Ok(SavedState::Bytes((idx as u64).to_le_bytes().to_vec()))
    }
    fn restore(&mut self, s: &SavedState) -> Result<(), FmuError> {
        let idx = slot_of(s);
        let st = self
            .states
            .get(idx)
            .and_then(|s| s.as_ref())
            .ok_or_else(|| err(&self.name, "restore", "no such saved state".into()))?;
        self.unit
            .restore_state(st)
            .map_err(|m| err(&self.name, "restore", m))
    }
    fn free_state(&mut self, s: SavedState) {
        let idx = slot_of(&s);
        if let Some(slot) = self.states.get_mut(idx) {
            *slot = None;
        }
    }
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError> {
        bincode::serialize(&self.unit.save_state())
            .map_err(|e| err(&self.name, "serialize", e.to_string()))
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), FmuError> {
        let st: U::State = bincode::deserialize(bytes)
            .map_err(|e| err(&self.name, "deserialize", e.to_string()))?;
        self.unit
            .restore_state(&st)
            .map_err(|m| err(&self.name, "deserialize", m))
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        Ok(())
    }
}

fn slot_of(s: &SavedState) -> usize {
    match s {
        SavedState::Bytes(b) if b.len() == 8 => {
            u64::from_le_bytes(b[..8].try_into().unwrap_or([0; 8])) as usize
        }
        _ => usize::MAX,
    }
}
