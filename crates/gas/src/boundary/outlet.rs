//! Prescribed pressure (seed flag 5): the pressure is set in the ghost cell, the temperature and
//! the tangential velocity have zero normal gradient, and the outflow velocity follows from
//! continuity through the pressure equation. The ghost cell is particle-free (porosity 1).

use super::{BoundaryKind, FaceRule, Fluid, Ghost, Normal};

#[derive(Clone, Debug)]
pub struct PressureOutlet {
    /// Pressure \[Pa\].
    pub pressure: f64,
}

impl BoundaryKind for PressureOutlet {
    fn rule(&self, _time: f64, _axis: usize, _fluid: &Fluid) -> FaceRule {
        FaceRule {
            normal: Normal::Pressure(self.pressure),
            velocity: [Ghost::MIRROR; 3],
            temperature: Ghost::MIRROR,
            porosity: Some(1.0),
        }
    }
}
