//! Prescribed influx (seed flag 4): velocity and temperature set in the ghost cell, density from
//! the gas law at the reference pressure (so the mass flux is fixed, as in the seed's Table 2).
//!
//! The ghost cell is a particle-free plenum (porosity 1): the prescribed velocity is the
//! superficial velocity entering the bed.

use super::{BoundaryKind, FaceRule, Fluid, Ghost, Normal};

#[derive(Clone, Debug)]
pub struct Inflow {
    /// Velocity \[m/s\] (x, y, z).
    pub velocity: [f64; 3],
    /// Temperature \[K\].
    pub temperature: f64,
}

impl Inflow {
    pub fn rule_for(velocity: [f64; 3], temperature: f64, axis: usize, fluid: &Fluid) -> FaceRule {
        FaceRule {
            normal: Normal::Velocity {
                u: velocity[axis],
                rho: fluid.density(fluid.pressure, temperature),
            },
            velocity: velocity.map(Ghost::set),
            temperature: Ghost::set(temperature),
            porosity: Some(1.0),
        }
    }
}

impl BoundaryKind for Inflow {
    fn rule(&self, _time: f64, axis: usize, fluid: &Fluid) -> FaceRule {
        Inflow::rule_for(self.velocity, self.temperature, axis, fluid)
    }
}
