//! The generic FMI 2.0 co-simulation shell, written once for every hotbed unit.
//!
//! A unit implements [`Unit`]; `export_fmi2!(MyUnit)` in its cdylib crate generates the 34
//! `fmi2*` C functions.

pub mod log;
pub mod unit;
pub mod vars;

pub use log::{Level, Log};
pub use unit::{Unit, UnitResult};
pub use vars::{Causality, VarSpec, VarTable, VarType, Variability};
