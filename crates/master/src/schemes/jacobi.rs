//! Jacobi coupling: every unit steps from the last exchanged values, in parallel threads.

use super::{Scheme, StepReport, System};
use crate::MasterError;

/// Jacobi: every unit steps from the last exchanged values, all units in parallel threads.
pub struct Jacobi {
    pub extrapolate: bool,
    scratch: Vec<f64>,
}

impl Jacobi {
    pub fn new(extrapolate: bool) -> Self {
        Jacobi {
            extrapolate,
            scratch: Vec::new(),
        }
    }
}

impl Scheme for Jacobi {
    fn name(&self) -> String {
        format!(
            "jacobi{}",
            if self.extrapolate {
                "+extrapolation"
            } else {
                ""
            }
        )
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        sys.links.read(&mut sys.units, None)?;
        sys.links
            .write(&mut sys.units, None, self.extrapolate, &mut self.scratch)?;
        let results: Vec<Result<(), MasterError>> = std::thread::scope(|s| {
            let handles: Vec<_> = sys
                .units
                .iter_mut()
                .map(|u| {
                    s.spawn(move || {
                        u.do_step(t, h).map_err(|e| MasterError::Unit {
                            unit: u.name().to_string(),
                            time: t,
                            source: Box::new(e),
                        })
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(MasterError::Connection("a unit thread panicked".into()))
                    })
                })
                .collect()
        });
        for r in results {
            r?;
        }
        Ok(StepReport {
            iterations: 1,
            residual: 0.0,
        })
    }
}
