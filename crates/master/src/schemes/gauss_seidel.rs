//! Gauss-Seidel coupling: units step one after another, each from the newest outputs.

use super::{step, Scheme, StepReport, System};
use crate::MasterError;

/// Gauss-Seidel: units step one after another in `order`, each from the newest outputs.
pub struct GaussSeidel {
    pub order: Vec<usize>,
    pub label: String,
    pub extrapolate: bool,
    scratch: Vec<f64>,
}

impl GaussSeidel {
    pub fn new(order: Vec<usize>, label: &str, extrapolate: bool) -> Self {
        GaussSeidel {
            order,
            label: label.into(),
            extrapolate,
            scratch: Vec::new(),
        }
    }
}

impl Scheme for GaussSeidel {
    fn name(&self) -> String {
        format!(
            "gauss_seidel_{}{}",
            self.label,
            if self.extrapolate {
                "+extrapolation"
            } else {
                ""
            }
        )
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        for (n, &u) in self.order.iter().enumerate() {
            sys.links.read(&mut sys.units, Some(u))?;
            // Only the first unit steps from values of the past; later ones get values at t + h.
            let extra = self.extrapolate && n == 0;
            sys.links
                .write(&mut sys.units, Some(u), extra, &mut self.scratch)?;
            step(&mut sys.units, u, t, h)?;
        }
        Ok(StepReport {
            iterations: 1,
            residual: 0.0,
        })
    }
}
