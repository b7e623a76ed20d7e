//! Constant relaxation: `x <- x + omega (x~ - x)` with a fixed factor.

use super::{relax, Update};

/// Constant relaxation with the factor `omega` in (0, 1].
#[derive(Clone, Debug)]
pub struct Constant {
    pub omega: f64,
}

impl Constant {
    pub fn new(omega: f64) -> Constant {
        Constant { omega }
    }
}

impl Update for Constant {
    fn name(&self) -> String {
        format!("constant {}", self.omega)
    }
    fn reset(&mut self) {}
    fn next(&mut self, x: &[f64], r: &[f64], scale: &[f64]) -> Vec<f64> {
        relax(x, r, scale, self.omega)
    }
}
