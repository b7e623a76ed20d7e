//! FMU states: fmi2Get/Set/FreeFMUstate with the per-instance registry, and their
//! serialization (fmi2SerializedFMUstateSize, fmi2SerializeFMUstate, fmi2DeSerializeFMUstate).
//! Every function is `unsafe` with the safety contract of [`super`]'s module doc.

use super::{reject, with_instance, Fail, Outcome};
use crate::ffi::*;
use crate::instance::{allowed, Instance, MachineState, Snapshot, SNAPSHOT_MAGIC};
use crate::unit::Unit;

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
