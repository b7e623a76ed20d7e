//! Aitken's dynamic relaxation: the factor of each iteration from the last two residuals,
//! starting every macro step from (and bounded by) the given one.

use super::{relax, Update};

/// Aitken relaxation: `omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2`.
#[derive(Clone, Debug)]
pub struct Aitken {
    /// The factor each macro step starts with (and falls back to).
    pub start: f64,
    /// The factor of the current iteration.
    omega: f64,
    /// The scaled residual of the previous iteration of this step.
    previous: Option<Vec<f64>>,
}

impl Aitken {
    pub fn new(start: f64) -> Aitken {
        Aitken {
            start,
            omega: start,
            previous: None,
        }
    }
}

impl Update for Aitken {
    fn name(&self) -> String {
        format!("aitken {}", self.start)
    }
    fn reset(&mut self) {
        self.omega = self.start;
        self.previous = None;
    }
    fn next(&mut self, x: &[f64], r: &[f64], scale: &[f64]) -> Vec<f64> {
        if let Some(rp) = &self.previous {
            let (mut num, mut den) = (0.0, 0.0);
            for (p, c) in rp.iter().zip(r) {
                num += p * (c - p);
                den += (c - p) * (c - p);
            }
            if den > 0.0 {
                self.omega = -self.omega * num / den;
            }
            // Keep 0 < omega <= 1: the update is then a convex combination of the last guess
            // and the last output, so bounds that both respect (beta >= 0, 0 < porosity <= 1,
            // T > 0) hold for the relaxed values too.
            if self.omega.is_nan() || self.omega <= 1e-3 {
                self.omega = self.start;
            }
            self.omega = self.omega.min(1.0);
        }
        self.previous = Some(r.to_vec());
        relax(x, r, scale, self.omega)
    }
}
