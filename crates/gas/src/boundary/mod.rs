//! Boundary conditions, one file per kind (seed Eq. 22, Fig. 3).
//!
//! A kind turns into a [`FaceRule`] for a boundary-face cell at a given time: how the normal
//! velocity on the face is set, and the ghost-cell values `phi_b = a phi_1 + c` of the tangential
//! velocities, the temperature and the porosity. The solver only ever sees rules, so a new kind
//! is one new file implementing [`BoundaryKind`] plus a line in [`from_scene`].

pub mod inflow;
pub mod nozzle;
pub mod outlet;
pub mod periodic;
pub mod wall;

use hotbed_model::scene::{Boundary, FluidModel};
use std::sync::Arc;

/// `phi_b = a phi_1 + c` for the ghost cell next to interior cell `phi_1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ghost {
    pub a: f64,
    pub c: f64,
}

impl Ghost {
    /// Zero normal gradient.
    pub const MIRROR: Ghost = Ghost { a: 1.0, c: 0.0 };
    /// The value `v` on the face (linear interpolation: a = -1, c = 2 v).
    pub fn wall(v: f64) -> Ghost {
        Ghost {
            a: -1.0,
            c: 2.0 * v,
        }
    }
    /// The value `v` in the ghost cell (influx: a = 0, c = v).
    pub fn set(v: f64) -> Ghost {
        Ghost { a: 0.0, c: v }
    }
    #[inline]
    pub fn apply(&self, phi1: f64) -> f64 {
        self.a * phi1 + self.c
    }
}

/// How the velocity normal to a boundary face is found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Normal {
    /// Impermeable wall: zero normal velocity.
    Wall,
    /// Prescribed influx: normal velocity \[m/s\] (along +axis) with density \[kg/m3\] and
    /// ghost porosity; the mass flux through the face is `eps_b rho_in u`.
    Velocity { u: f64, rho: f64 },
    /// Prescribed pressure \[Pa\] in the ghost cell; the face velocity follows from the
    /// momentum balance and continuity (the pressure equation).
    Pressure(f64),
}

/// Everything the solver needs to know about one boundary-face cell at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceRule {
    pub normal: Normal,
    /// Ghost rules of the three velocity components (the normal one is unused).
    pub velocity: [Ghost; 3],
    pub temperature: Ghost,
    /// Ghost porosity: `None` copies the interior cell, `Some(e)` sets it (1 for a plenum).
    pub porosity: Option<f64>,
}

/// Fluid properties a boundary kind may need (densities from the gas law).
#[derive(Clone, Copy, Debug)]
pub struct Fluid {
    pub model: FluidModel,
    /// Constant density \[kg/m3\] (constant_density) or unused.
    pub density: f64,
    /// Molar mass \[kg/mol\].
    pub molar_mass: f64,
    /// Reference (outlet) pressure \[Pa\].
    pub pressure: f64,
}

impl Fluid {
    /// Density \[kg/m3\] at pressure `p` \[Pa\] and temperature `t` \[K\].
    #[inline]
    pub fn density(&self, p: f64, t: f64) -> f64 {
        match self.model {
            FluidModel::IdealGas => p * self.molar_mass / (super::R_GAS * t),
            FluidModel::ConstantDensity => self.density,
        }
    }
}

/// One kind of boundary condition.
pub trait BoundaryKind: Send + Sync + std::fmt::Debug {
    /// The rule on a face normal to `axis` at `time` \[s\].
    fn rule(&self, time: f64, axis: usize, fluid: &Fluid) -> FaceRule;
    /// Periodic faces are not ruled: the solver wraps the grid instead.
    fn is_periodic(&self) -> bool {
        false
    }
}

/// The kind for a scene boundary.
pub fn from_scene(b: &Boundary) -> Arc<dyn BoundaryKind> {
    match b {
        Boundary::NoSlip { thermal } => Arc::new(wall::Wall {
            slip: false,
            thermal: *thermal,
        }),
        Boundary::FreeSlip { thermal } => Arc::new(wall::Wall {
            slip: true,
            thermal: *thermal,
        }),
        Boundary::Inflow {
            velocity,
            temperature,
        } => Arc::new(inflow::Inflow {
            velocity: *velocity,
            temperature: *temperature,
        }),
        Boundary::PressureOutlet { pressure } => Arc::new(outlet::PressureOutlet {
            pressure: *pressure,
        }),
        Boundary::Periodic => Arc::new(periodic::Periodic),
    }
}
