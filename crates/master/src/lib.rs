//! The Rust master: opens FMI 2.0 co-simulation FMUs, connects their field blocks and drives
//! them with an interchangeable coupling scheme.

pub mod archive;
pub mod coupling;
pub mod fmu;
pub mod inprocess;
pub mod schemes;
pub mod tempdir;
pub mod unit;

pub use coupling::{Connections, System};
pub use fmu::{Fmu, FmuError, FmuInstance};
pub use schemes::{Scheme, StepReport};
pub use unit::{CoSimUnit, FmuUnit};

#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    #[error(transparent)]
    Fmu(#[from] Box<FmuError>),
    #[error("connection: {0}")]
    Connection(String),
    #[error("unit `{unit}` failed at t = {time} s: {source}")]
    Unit {
        unit: String,
        time: f64,
        source: Box<FmuError>,
    },
}

impl MasterError {
    /// `(unit, last successful time)` when the error is a unit asking to end the simulation
    /// (fmi2Discard with fmi2Terminated, FMI 2.0 §4.2.3), which is a clean end, not a failure.
    pub fn terminated(&self) -> Option<(&str, f64)> {
        let e = match self {
            MasterError::Fmu(e) => e.as_ref(),
            MasterError::Unit { source, .. } => source.as_ref(),
            MasterError::Connection(_) => return None,
        };
        match e {
            FmuError::Terminated { unit, time, .. } => Some((unit.as_str(), *time)),
            _ => None,
        }
    }
}

impl From<FmuError> for MasterError {
    fn from(e: FmuError) -> Self {
        MasterError::Fmu(Box::new(e))
    }
}
