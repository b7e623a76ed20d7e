//! The `[preparation]` table: how the application fluidises a settled bed before t = 0
//! (seed Section 5, "an incipiently fluidized bed").

use serde::{Deserialize, Serialize};

/// The `[preparation]` table of a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preparation {
    /// Fluidise at the background flow before t = 0.
    #[serde(default = "yes")]
    pub fluidize: bool,
    /// Longest preparation \[s\]; a bed not steady by then is an error naming the figures.
    #[serde(default = "max_default", deserialize_with = "crate::units::time")]
    pub max_time: f64,
    /// Shortest preparation \[s\] (the bed must have expanded and the start transient passed).
    #[serde(default = "min_default", deserialize_with = "crate::units::time")]
    pub min_time: f64,
    /// Window over which the bed must be steady \[s\].
    #[serde(default = "window_default", deserialize_with = "crate::units::time")]
    pub window: f64,
    /// Interval of the samples \[s\].
    #[serde(default = "sample_default", deserialize_with = "crate::units::time")]
    pub sample: f64,
    /// Largest relative deviation from the window mean.
    #[serde(default = "tol_default")]
    pub tolerance: f64,
    /// Fluid step of the preparation \[s\] (default: the run's `dt_fluid`). The preparation's
    /// macro step is then one fluid step, and its DEM step the t_c/10 limit (never finer than
    /// the run's): only the steady bed it ends in is kept, and a coarser fluid step maps the
    /// particles to the grid less often.
    #[serde(
        default,
        deserialize_with = "crate::units::opt::time",
        skip_serializing_if = "Option::is_none"
    )]
    pub dt_fluid: Option<f64>,
}

fn yes() -> bool {
    true
}
fn max_default() -> f64 {
    1.0
}
fn min_default() -> f64 {
    0.1
}
fn window_default() -> f64 {
    0.05
}
fn sample_default() -> f64 {
    0.005
}
fn tol_default() -> f64 {
    0.03
}

impl Default for Preparation {
    fn default() -> Self {
        Preparation {
            fluidize: true,
            max_time: max_default(),
            min_time: min_default(),
            window: window_default(),
            sample: sample_default(),
            tolerance: tol_default(),
            dt_fluid: None,
        }
    }
}
