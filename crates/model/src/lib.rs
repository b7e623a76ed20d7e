//! The hotbed model: what both solvers, both units and the application share, and nothing
//! that runs a step.
//!
//! * [`scene`]: the scene file's types, their defaults and every range check (the one door
//!   for scene input).
//! * [`grid`]: the uniform Cartesian grid of the gas and the particle-to-grid kernel.
//! * [`units`]: quantities with units in scene files.
//! * [`properties`]: how the gas viscosity and conductivity follow the temperature.
//! * [`interface`]: the coupling interface between the gas and the DEM units, declared once
//!   (fields, their order, units, directions and ranges; the shared gas properties), and the
//!   two field structs both units exchange.
//! * [`start_values`]: initial coupling fields shipped in a unit's resources.
//! * [`hashed`], [`atomic`]: files that a kill cannot leave half written.

pub mod atomic;
pub mod grid;
pub mod hashed;
pub mod interface;
pub mod properties;
pub mod scene;
pub mod start_values;
pub mod units;
