//! hotbed: CFD-DEM heat transfer in gas-solid fluidized beds (Patil et al., Chem. Eng. Sci. 2014),
//! as two FMI 2.0 co-simulation units and a master that couples them.
//!
//! The pipeline reads like the physics: [`gas`] (the volume-averaged compressible gas with
//! energy) and [`dem`] (soft-sphere particles with temperatures) are two units behind the FMI
//! 2.0 shell (`fmi2-shell`); [`master`] couples them; [`run`] drives a [`scene`] end to end and
//! [`report`] analyses it ([`analysis`], [`plot`]).

pub mod analysis;
pub mod bench;
pub mod campaign;
pub mod checkpoint;
pub mod cosim;
pub mod export;
pub mod interrupt;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod outdir;
pub mod plot;
pub mod prepare;
pub mod presets;
pub mod record;
pub mod report;
pub mod run;
pub mod schemes;
pub mod seed;
pub mod shared;
pub mod ssp;
pub mod system;
pub mod timed;
pub mod validate;

// The layers below, by the names the application and its users know them.
pub use fmi2_master as master;
pub use hotbed_dem as dem;
pub use hotbed_gas as gas;
pub use hotbed_model::{atomic, grid, hashed, interface, properties, scene, start_values, units};
pub use hotbed_stages as stages;
