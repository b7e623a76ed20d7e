//! A unit whose calls hotbed times, wrapped around any [`CoSimUnit`] the master steps:
//! fmi2DoStep per unit (the stage the caller names), the exchange (get/set) and the FMU-state
//! calls go to [`crate::stages`], for either path (FMU or in process). Serialisation is left to
//! the caller (a checkpoint times itself whole). Here, not in the master, so the master needs
//! no hotbed crate.

use crate::master::unit::{CoSimUnit, SavedState};
use crate::master::FmuError;
use crate::stages::{time, Stage};
use modeldescription::ModelDescription;

/// `inner` with its calls timed.
pub struct Timed {
    inner: Box<dyn CoSimUnit>,
    step: Stage,
}

impl Timed {
    /// Wrap a unit; its doStep counts as `step`.
    pub fn new(inner: Box<dyn CoSimUnit>, step: Stage) -> Timed {
        Timed { inner, step }
    }

    /// Every unit of a system, wrapped; `step_of` says which stage a unit's doStep counts as
    /// (the master knows no unit by name: the application does).
    pub fn all(
        units: Vec<Box<dyn CoSimUnit>>,
        step_of: impl Fn(&dyn CoSimUnit) -> Stage,
    ) -> Vec<Box<dyn CoSimUnit>> {
        units
            .into_iter()
            .map(|u| {
                let step = step_of(u.as_ref());
                Box::new(Timed::new(u, step)) as Box<dyn CoSimUnit>
            })
            .collect()
    }
}

impl CoSimUnit for Timed {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn description(&self) -> &ModelDescription {
        self.inner.description()
    }
    fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), FmuError> {
        self.inner.setup(start, stop)
    }
    fn enter_init(&mut self) -> Result<(), FmuError> {
        self.inner.enter_init()
    }
    fn exit_init(&mut self) -> Result<(), FmuError> {
        self.inner.exit_init()
    }
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.get_real(vrs, out))
    }
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.set_real(vrs, values))
    }
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        self.inner.set_string(vr, value)
    }
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.get_integer(vrs, out))
    }
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.set_integer(vrs, values))
    }
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.get_boolean(vrs, out))
    }
    fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        time(Stage::Transfer, || self.inner.set_boolean(vrs, values))
    }
    fn get_strings(&mut self, vrs: &[u32]) -> Result<Vec<String>, FmuError> {
        self.inner.get_strings(vrs)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        time(self.step, || self.inner.do_step(t, h))
    }
    fn set_may_roll_back(&mut self, may: bool) {
        self.inner.set_may_roll_back(may)
    }
    fn save(&mut self) -> Result<SavedState, FmuError> {
        time(Stage::MasterState, || self.inner.save())
    }
    fn restore(&mut self, s: &SavedState) -> Result<(), FmuError> {
        time(Stage::MasterState, || self.inner.restore(s))
    }
    fn free_state(&mut self, s: SavedState) {
        time(Stage::MasterState, || self.inner.free_state(s))
    }
    // Serialisation is part of a checkpoint, timed there as a whole.
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError> {
        self.inner.serialize()
    }
    fn deserialize(&mut self, bytes: &[u8]) -> Result<(), FmuError> {
        self.inner.deserialize(bytes)
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        self.inner.terminate()
    }
}
