//! What the coupling schemes see of a unit: named field blocks, a step, and saved states.
//! Two implementations: an FMU behind the C API ([`FmuUnit`]) and the same Rust unit called
//! directly ([`InProcess`]), so the cost of the FMI boundary can be measured.

use super::fmu::{c_string, FmuError, FmuInstance, Phase};
use fmi2_shell::ffi::*;
use modeldescription::{BaseType, Causality, ModelDescription};
use std::collections::BTreeMap;
use std::ffi::CStr;

/// A block of consecutive value references of one base type: a field (or a scalar, `len` 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub name: String,
    pub first_vr: u32,
    pub len: usize,
    pub causality: Causality,
    /// The base type (Enumeration variables are Integer: FMI 2.0 §2.2.7).
    pub ty: BaseType,
}

impl Block {
    /// The value references of the block.
    pub fn vrs(&self) -> Vec<u32> {
        (self.first_vr..self.first_vr + self.len as u32).collect()
    }
}

/// The base name of an array element `y[3]` (`y`), or the name itself.
pub fn base_name(name: &str) -> &str {
    match name.find('[') {
        Some(i) if i > 0 && name.ends_with(']') => &name[..i],
        _ => name,
    }
}

/// Group a model description's variables into blocks by base name: `porosity[0]`,
/// `porosity[1]`, ... of one base type and causality with consecutive value references form
/// the block `porosity`. An element that does not continue its block is a block of its own
/// under its full name (`y[3]`), so no element is lost.
pub fn blocks(md: &ModelDescription) -> BTreeMap<String, Block> {
    let mut out: BTreeMap<String, Block> = BTreeMap::new();
    for v in &md.model_variables {
        let ty = v.base_type();
        let base = base_name(&v.name);
        match out.get_mut(base) {
            Some(b)
                if b.ty == ty
                    && b.causality == v.causality
                    && b.first_vr.checked_add(b.len as u32) == Some(v.value_reference) =>
            {
                b.len += 1
            }
            Some(_) => {
                out.insert(
                    v.name.clone(),
                    Block {
                        name: v.name.clone(),
                        first_vr: v.value_reference,
                        len: 1,
                        causality: v.causality,
                        ty,
                    },
                );
            }
            None => {
                out.insert(
                    base.to_string(),
                    Block {
                        name: base.to_string(),
                        first_vr: v.value_reference,
                        len: 1,
                        causality: v.causality,
                        ty,
                    },
                );
            }
        }
    }
    out
}

/// The Real blocks of [`blocks`].
pub fn real_blocks(md: &ModelDescription) -> BTreeMap<String, Block> {
    let mut b = blocks(md);
    b.retain(|_, b| b.ty == BaseType::Real);
    b
}

/// What `name` addresses in `md`: the variable of exactly that name (an element such as `y[2]`
/// is one value reference of its own), else the block of that base name (`porosity`).
pub fn resolve(md: &ModelDescription, name: &str) -> Option<Block> {
    if let Some(v) = md.variable_by_name(name) {
        return Some(Block {
            name: v.name.clone(),
            first_vr: v.value_reference,
            len: 1,
            causality: v.causality,
            ty: v.base_type(),
        });
    }
    blocks(md).remove(name)
}

/// An opaque saved state of a unit.
pub enum SavedState {
    Fmu(fmi2FMUstate),
    Bytes(Vec<u8>),
}
// SAFETY: the FMU state pointer is only used with the instance that made it, on one thread.
unsafe impl Send for SavedState {}

/// The interface the master drives.
pub trait CoSimUnit: Send {
    fn name(&self) -> &str;
    fn description(&self) -> &ModelDescription;
    fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), FmuError>;
    fn enter_init(&mut self) -> Result<(), FmuError>;
    fn exit_init(&mut self) -> Result<(), FmuError>;
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError>;
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError>;
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError>;
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError>;
    fn set_integer(&mut self, _vrs: &[u32], _values: &[i32]) -> Result<(), FmuError> {
        Err(unsupported(self.name(), "fmi2SetInteger"))
    }
    fn get_boolean(&mut self, _vrs: &[u32], _out: &mut [bool]) -> Result<(), FmuError> {
        Err(unsupported(self.name(), "fmi2GetBoolean"))
    }
    fn set_boolean(&mut self, _vrs: &[u32], _values: &[bool]) -> Result<(), FmuError> {
        Err(unsupported(self.name(), "fmi2SetBoolean"))
    }
    fn get_strings(&mut self, _vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        Err(unsupported(self.name(), "fmi2GetString"))
    }
    /// Advance from `t` by `h`. A unit that asks to end the simulation (fmi2Discard with
    /// fmi2Terminated) answers [`FmuError::Terminated`].
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError>;
    /// Whether a scheme may restore an earlier state after the coming steps (FMI 2.0 §4.2.3:
    /// fmi2DoStep's noSetFMUStatePriorToCurrentPoint is the negation).
    fn set_may_roll_back(&mut self, _may: bool) {}
    fn save(&mut self) -> Result<SavedState, FmuError>;
    fn restore(&mut self, s: &SavedState) -> Result<(), FmuError>;
    fn free_state(&mut self, s: SavedState);
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError>;
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), FmuError>;
    fn terminate(&mut self) -> Result<(), FmuError>;
}

fn unsupported(unit: &str, call: &str) -> FmuError {
    FmuError::Refused {
        unit: unit.into(),
        call: call.into(),
        why: "not supported by this unit".into(),
    }
}

/// Whether the unit declares `canGetAndSetFMUstate="true"` (FMI 2.0 §4.3.1).
pub fn can_get_and_set_state(u: &dyn CoSimUnit) -> bool {
    u.description()
        .co_simulation
        .as_ref()
        .is_some_and(|c| c.can_get_and_set_fmu_state)
}

/// Refuse before an FFI call whose buffers differ in length (the FMU writes `vrs.len()` values).
fn check_len(unit: &str, call: &str, vrs: usize, values: usize) -> Result<(), FmuError> {
    if vrs == values {
        Ok(())
    } else {
        Err(FmuError::Refused {
            unit: unit.into(),
            call: call.into(),
            why: format!("{vrs} value references but a buffer of {values} values"),
        })
    }
}

/// Value reference of the variable called `name` of base type `ty` (an Enumeration is an
/// Integer).
pub fn vr_of(md: &ModelDescription, name: &str, ty: BaseType) -> Option<u32> {
    md.model_variables
        .iter()
        .find(|v| v.name == name && v.base_type() == ty)
        .map(|v| v.value_reference)
}

/// An FMU instance as a [`CoSimUnit`].
pub struct FmuUnit {
    pub inst: FmuInstance,
}

impl FmuUnit {
    fn status_terminated(&mut self) -> Option<f64> {
        let api = &self.inst.fmu.api;
        let mut term: fmi2Boolean = fmi2False;
        // SAFETY: a live instance of this library; `term` is a valid out-pointer.
        let s =
            unsafe { (api.fmi2GetBooleanStatus)(self.inst.component(), fmi2Terminated, &mut term) };
        if s != fmi2OK || term == fmi2False {
            return None;
        }
        let mut t = f64::NAN;
        // SAFETY: as above; `t` is a valid out-pointer.
        let s = unsafe {
            (api.fmi2GetRealStatus)(self.inst.component(), fmi2LastSuccessfulTime, &mut t)
        };
        Some(if s == fmi2OK { t } else { f64::NAN })
    }
}

impl CoSimUnit for FmuUnit {
    fn name(&self) -> &str {
        &self.inst.name
    }
    fn description(&self) -> &ModelDescription {
        &self.inst.fmu.description
    }
    fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), FmuError> {
        let api = &self.inst.fmu.api;
        // SAFETY: a live instance of this library (all calls below: the component comes from
        // fmi2Instantiate of the same library, which `inst.fmu` keeps loaded, and is freed only
        // when `inst` drops); the function has the FMI 2.0 signature; no pointers.
        let s = unsafe {
            (api.fmi2SetupExperiment)(
                self.inst.component(),
                fmi2False,
                0.0,
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        };
        self.inst.check_mut("fmi2SetupExperiment", s)
    }
    fn enter_init(&mut self) -> Result<(), FmuError> {
        // SAFETY: a live instance of this library; no pointers.
        let s = unsafe { (self.inst.fmu.api.fmi2EnterInitializationMode)(self.inst.component()) };
        self.inst.check_mut("fmi2EnterInitializationMode", s)
    }
    fn exit_init(&mut self) -> Result<(), FmuError> {
        // SAFETY: a live instance of this library; no pointers.
        let s = unsafe { (self.inst.fmu.api.fmi2ExitInitializationMode)(self.inst.component()) };
        self.inst.check_mut("fmi2ExitInitializationMode", s)?;
        self.inst.set_phase(Phase::Stepping);
        Ok(())
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2GetReal", vrs.len(), out.len())?;
        // SAFETY: a live instance; `vrs` and `out` hold the same number of elements (checked
        // above), the count passed, so the FMU reads and writes inside them.
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetReal)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.inst.check_mut("fmi2GetReal", s)
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2SetReal", vrs.len(), values.len())?;
        // SAFETY: a live instance; both slices hold `vrs.len()` elements (checked above).
        let s = unsafe {
            (self.inst.fmu.api.fmi2SetReal)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
            )
        };
        self.inst.check_mut("fmi2SetReal", s)
    }
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        let c = c_string(self.name(), "fmi2SetString", "value", value)?;
        let p = c.as_ptr();
        // SAFETY: a live instance; one value reference and one pointer to a NUL-terminated
        // string that lives until the call returns (the FMU copies it, FMI 2.0 §2.1.7).
        let s = unsafe { (self.inst.fmu.api.fmi2SetString)(self.inst.component(), &vr, 1, &p) };
        self.inst.check_mut("fmi2SetString", s)
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2GetInteger", vrs.len(), out.len())?;
        // SAFETY: a live instance; `vrs` and `out` hold the same number of elements (checked
        // above), the count passed.
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetInteger)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.inst.check_mut("fmi2GetInteger", s)
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2SetInteger", vrs.len(), values.len())?;
        // SAFETY: a live instance; both slices hold `vrs.len()` elements (checked above).
        let s = unsafe {
            (self.inst.fmu.api.fmi2SetInteger)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
            )
        };
        self.inst.check_mut("fmi2SetInteger", s)
    }
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2GetBoolean", vrs.len(), out.len())?;
        let mut raw: Vec<fmi2Boolean> = vec![fmi2False; vrs.len()];
        // SAFETY: a live instance; `vrs` and `raw` hold `vrs.len()` elements.
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetBoolean)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                raw.as_mut_ptr(),
            )
        };
        self.inst.check_mut("fmi2GetBoolean", s)?;
        for (o, r) in out.iter_mut().zip(raw) {
            *o = r != fmi2False;
        }
        Ok(())
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        check_len(self.name(), "fmi2SetBoolean", vrs.len(), values.len())?;
        let raw: Vec<fmi2Boolean> = values
            .iter()
            .map(|&b| if b { fmi2True } else { fmi2False })
            .collect();
        // SAFETY: a live instance; `vrs` and `raw` hold `vrs.len()` elements.
        let s = unsafe {
            (self.inst.fmu.api.fmi2SetBoolean)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                raw.as_ptr(),
            )
        };
        self.inst.check_mut("fmi2SetBoolean", s)
    }
    fn get_strings(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        let mut raw: Vec<fmi2String> = vec![std::ptr::null(); vrs.len()];
        // SAFETY: a live instance; `vrs` and `raw` hold `vrs.len()` elements.
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetString)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                raw.as_mut_ptr(),
            )
        };
        self.inst.check_mut("fmi2GetString", s)?;
        Ok(raw
            .into_iter()
            .map(|p| {
                if p.is_null() {
                    String::new()
                } else {
                    // SAFETY: the FMU returns NUL-terminated strings that stay valid until the
                    // next call on this instance (FMI 2.0 §2.1.7); copied at once.
                    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
                }
            })
            .collect())
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        let no_prior = if self.inst.no_set_prior() {
            fmi2True
        } else {
            fmi2False
        };
        // SAFETY: a live instance; no pointers.
        let s = unsafe { (self.inst.fmu.api.fmi2DoStep)(self.inst.component(), t, h, no_prior) };
        if s == fmi2Discard {
            // FMI 2.0 §4.2.3: after fmi2Discard the master asks whether the FMU wants to end.
            self.inst.set_phase(Phase::StepFailed);
            if let Some(time) = self.status_terminated() {
                return Err(FmuError::Terminated {
                    unit: self.name().to_string(),
                    time,
                    messages: self.inst.take_messages(),
                });
            }
        }
        self.inst.check_mut("fmi2DoStep", s)
    }
    fn set_may_roll_back(&mut self, may: bool) {
        self.inst.set_may_roll_back(may);
    }
    fn save(&mut self) -> Result<SavedState, FmuError> {
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance; `st` is a valid out-pointer holding NULL (a new state).
        let s = unsafe { (self.inst.fmu.api.fmi2GetFMUstate)(self.inst.component(), &mut st) };
        self.inst.check_mut("fmi2GetFMUstate", s)?;
        Ok(SavedState::Fmu(st))
    }
    fn restore(&mut self, state: &SavedState) -> Result<(), FmuError> {
        match state {
            SavedState::Fmu(st) => {
                // SAFETY: a live instance; `st` was made by fmi2GetFMUstate of this instance
                // and not freed yet (SavedState is consumed by free_state).
                let s = unsafe { (self.inst.fmu.api.fmi2SetFMUstate)(self.inst.component(), *st) };
                self.inst.check_mut("fmi2SetFMUstate", s)?;
                if self.inst.phase() == Phase::StepFailed || self.inst.phase() == Phase::Failed {
                    self.inst.set_phase(Phase::Stepping);
                }
                Ok(())
            }
            SavedState::Bytes(b) => self.deserialize(b),
        }
    }
    fn free_state(&mut self, state: SavedState) {
        if let SavedState::Fmu(mut st) = state {
            // SAFETY: a live instance; `st` is one of its states, freed once (by value).
            unsafe { (self.inst.fmu.api.fmi2FreeFMUstate)(self.inst.component(), &mut st) };
        }
    }
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError> {
        let SavedState::Fmu(p) = self.save()? else {
            unreachable!("FmuUnit::save makes FMU states")
        };
        let api = &self.inst.fmu.api;
        let mut size = 0usize;
        // SAFETY: a live instance, `p` one of its states, `size` a valid out-pointer.
        let s = unsafe { (api.fmi2SerializedFMUstateSize)(self.inst.component(), p, &mut size) };
        let r = self
            .inst
            .check("fmi2SerializedFMUstateSize", s)
            .and_then(|_| {
                let mut buf = vec![0u8; size];
                // SAFETY: `buf` holds exactly the `size` bytes the FMU asked for and passes.
                let s = unsafe {
                    (api.fmi2SerializeFMUstate)(
                        self.inst.component(),
                        p,
                        buf.as_mut_ptr() as *mut fmi2Byte,
                        size,
                    )
                };
                self.inst.check("fmi2SerializeFMUstate", s).map(|_| buf)
            });
        self.free_state(SavedState::Fmu(p));
        r
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), FmuError> {
        let fmu = self.inst.fmu.clone();
        let api = &fmu.api;
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` is read for its own length; `st` is a valid
        // out-pointer holding NULL (a new state).
        let s = unsafe {
            (api.fmi2DeSerializeFMUstate)(
                self.inst.component(),
                bytes.as_ptr() as *const fmi2Byte,
                bytes.len(),
                &mut st,
            )
        };
        self.inst.check_mut("fmi2DeSerializeFMUstate", s)?;
        // SAFETY: `st` was just made by this instance.
        let s = unsafe { (api.fmi2SetFMUstate)(self.inst.component(), st) };
        let r = self.inst.check_mut("fmi2SetFMUstate", s);
        self.free_state(SavedState::Fmu(st));
        r
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        // SAFETY: a live instance; no pointers.
        let s = unsafe { (self.inst.fmu.api.fmi2Terminate)(self.inst.component()) };
        let r = self.inst.check_mut("fmi2Terminate", s);
        if r.is_ok() {
            self.inst.set_phase(Phase::Terminated);
        }
        r
    }
}

/// Read a String variable of an FMU (helper for tests and tools).
pub fn get_string(unit: &mut FmuUnit, vr: u32) -> Result<String, FmuError> {
    Ok(unit.get_strings(&[vr])?.pop().unwrap_or_default())
}
