//! hotbed: CFD-DEM heat transfer in gas-solid fluidized beds (Patil et al., Chem. Eng. Sci. 2014),
//! as two FMI 2.0 co-simulation units and a master that couples them.

pub mod analysis;
pub mod grid;
pub mod master;
pub mod plot;
pub mod presets;
pub mod scene;
pub mod units;
