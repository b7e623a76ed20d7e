//! What the coupling schemes see of a unit: named field blocks, a step, and saved states.
//! Two implementations: an FMU behind the C API ([`FmuUnit`]) and the same Rust unit called
//! directly ([`InProcess`]), so the cost of the FMI boundary can be measured.

use super::fmu::{FmuError, FmuInstance};
use fmi2_shell::ffi::*;
use modeldescription::{BaseType, Causality, ModelDescription, VariableKind};
use std::collections::BTreeMap;
use std::ffi::{CStr, CString};

/// A block of consecutive Real value references: a field (or a scalar, `len` 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub name: String,
    pub first_vr: u32,
    pub len: usize,
    pub causality: Causality,
}

/// Group a model description's Real variables into blocks by base name: `porosity[0]`,
/// `porosity[1]`, ... with consecutive value references form the block `porosity`.
pub fn real_blocks(md: &ModelDescription) -> BTreeMap<String, Block> {
    let mut out: BTreeMap<String, Block> = BTreeMap::new();
    for v in &md.model_variables {
        if !matches!(v.kind, VariableKind::Real(_)) {
            continue;
        }
        let base = match v.name.find('[') {
            Some(i) if v.name.ends_with(']') => &v.name[..i],
            _ => v.name.as_str(),
        };
        match out.get_mut(base) {
            Some(b) if b.first_vr + b.len as u32 == v.value_reference => b.len += 1,
            Some(_) => {
                // Not consecutive: keep the element as its own block under its full name.
                out.insert(
                    v.name.clone(),
                    Block {
                        name: v.name.clone(),
                        first_vr: v.value_reference,
                        len: 1,
                        causality: v.causality,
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
                    },
                );
            }
        }
    }
    out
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
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError>;
    fn save(&mut self) -> Result<SavedState, FmuError>;
    fn restore(&mut self, s: &SavedState) -> Result<(), FmuError>;
    fn free_state(&mut self, s: SavedState);
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError>;
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), FmuError>;
    fn terminate(&mut self) -> Result<(), FmuError>;
}

/// Value reference of the variable called `name` of base type `ty`.
pub fn vr_of(md: &ModelDescription, name: &str, ty: BaseType) -> Option<u32> {
    md.model_variables
        .iter()
        .find(|v| {
            v.name == name
                && matches!(
                    (&v.kind, ty),
                    (VariableKind::Real(_), BaseType::Real)
                        | (VariableKind::Integer(_), BaseType::Integer)
                        | (VariableKind::Boolean(_), BaseType::Boolean)
                        | (VariableKind::String(_), BaseType::String)
                )
        })
        .map(|v| v.value_reference)
}

/// An FMU instance as a [`CoSimUnit`].
pub struct FmuUnit {
    pub inst: FmuInstance,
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
        // SAFETY: a live instance of this library.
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
        self.inst.check("fmi2SetupExperiment", s)
    }
    fn enter_init(&mut self) -> Result<(), FmuError> {
        let s = unsafe { (self.inst.fmu.api.fmi2EnterInitializationMode)(self.inst.component()) };
        self.inst.check("fmi2EnterInitializationMode", s)
    }
    fn exit_init(&mut self) -> Result<(), FmuError> {
        let s = unsafe { (self.inst.fmu.api.fmi2ExitInitializationMode)(self.inst.component()) };
        self.inst.check("fmi2ExitInitializationMode", s)
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: buffers of the stated length.
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetReal)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.inst.check("fmi2GetReal", s)
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        assert_eq!(vrs.len(), values.len());
        let s = unsafe {
            (self.inst.fmu.api.fmi2SetReal)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
            )
        };
        self.inst.check("fmi2SetReal", s)
    }
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        let c = CString::new(value).unwrap_or_default();
        let p = c.as_ptr();
        let s = unsafe { (self.inst.fmu.api.fmi2SetString)(self.inst.component(), &vr, 1, &p) };
        self.inst.check("fmi2SetString", s)
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        let s = unsafe {
            (self.inst.fmu.api.fmi2GetInteger)(
                self.inst.component(),
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            )
        };
        self.inst.check("fmi2GetInteger", s)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        let s = unsafe { (self.inst.fmu.api.fmi2DoStep)(self.inst.component(), t, h, fmi2True) };
        self.inst.check("fmi2DoStep", s)
    }
    fn save(&mut self) -> Result<SavedState, FmuError> {
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        let s = unsafe { (self.inst.fmu.api.fmi2GetFMUstate)(self.inst.component(), &mut st) };
        self.inst.check("fmi2GetFMUstate", s)?;
        Ok(SavedState::Fmu(st))
    }
    fn restore(&mut self, state: &SavedState) -> Result<(), FmuError> {
        match state {
            SavedState::Fmu(st) => {
                let s = unsafe { (self.inst.fmu.api.fmi2SetFMUstate)(self.inst.component(), *st) };
                self.inst.check("fmi2SetFMUstate", s)
            }
            SavedState::Bytes(b) => self.deserialize(b),
        }
    }
    fn free_state(&mut self, state: SavedState) {
        if let SavedState::Fmu(mut st) = state {
            unsafe { (self.inst.fmu.api.fmi2FreeFMUstate)(self.inst.component(), &mut st) };
        }
    }
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError> {
        let st = self.save()?;
        let SavedState::Fmu(p) = st else {
            unreachable!()
        };
        let api = &self.inst.fmu.api;
        let mut size = 0usize;
        let s = unsafe { (api.fmi2SerializedFMUstateSize)(self.inst.component(), p, &mut size) };
        let r = self
            .inst
            .check("fmi2SerializedFMUstateSize", s)
            .and_then(|_| {
                let mut buf = vec![0u8; size];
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
        let api = &self.inst.fmu.api;
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        let s = unsafe {
            (api.fmi2DeSerializeFMUstate)(
                self.inst.component(),
                bytes.as_ptr() as *const fmi2Byte,
                bytes.len(),
                &mut st,
            )
        };
        self.inst.check("fmi2DeSerializeFMUstate", s)?;
        let s = unsafe { (api.fmi2SetFMUstate)(self.inst.component(), st) };
        let r = self.inst.check("fmi2SetFMUstate", s);
        self.free_state(SavedState::Fmu(st));
        r
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        let s = unsafe { (self.inst.fmu.api.fmi2Terminate)(self.inst.component()) };
        self.inst.check("fmi2Terminate", s)
    }
}

/// Read a String variable of an FMU (helper for tests and tools).
pub fn get_string(unit: &FmuUnit, vr: u32) -> Result<String, FmuError> {
    let mut p: fmi2String = std::ptr::null();
    let s = unsafe { (unit.inst.fmu.api.fmi2GetString)(unit.inst.component(), &vr, 1, &mut p) };
    unit.inst.check("fmi2GetString", s)?;
    if p.is_null() {
        return Ok(String::new());
    }
    Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}
