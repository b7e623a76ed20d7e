//! No-slip and free-slip walls (seed flags 2/3), adiabatic or at a fixed temperature.

use super::{BoundaryKind, FaceRule, Fluid, Ghost, Normal};
use hotbed_model::scene::Thermal;

#[derive(Clone, Debug)]
pub struct Wall {
    /// Free slip (zero tangential stress) instead of no slip.
    pub slip: bool,
    pub thermal: Thermal,
}

impl BoundaryKind for Wall {
    fn rule(&self, _time: f64, _axis: usize, _fluid: &Fluid) -> FaceRule {
        let v = if self.slip {
            Ghost::MIRROR
        } else {
            Ghost::wall(0.0)
        };
        FaceRule {
            normal: Normal::Wall,
            velocity: [v; 3],
            temperature: match self.thermal {
                Thermal::Adiabatic => Ghost::MIRROR,
                Thermal::Fixed { temperature } => Ghost::wall(temperature),
            },
            porosity: None,
        }
    }
}
