//! Periodic faces: the solver wraps the grid (ghost cells copy the opposite interior cells, the
//! linear systems couple the last cell with the first). Both faces of an axis must be periodic.

use super::{BoundaryKind, FaceRule, Fluid, Ghost, Normal};

#[derive(Clone, Debug)]
pub struct Periodic;

impl BoundaryKind for Periodic {
    fn rule(&self, _time: f64, _axis: usize, _fluid: &Fluid) -> FaceRule {
        // Never used for the numerics (see `is_periodic`); a neutral rule for completeness.
        FaceRule {
            normal: Normal::Wall,
            velocity: [Ghost::MIRROR; 3],
            temperature: Ghost::MIRROR,
            porosity: None,
        }
    }
    fn is_periodic(&self) -> bool {
        true
    }
}
