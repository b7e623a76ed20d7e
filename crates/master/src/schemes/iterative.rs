//! Iterative (implicit) coupling with rollback through saved FMU states and constant or Aitken
//! relaxation, or IQN-ILS quasi-Newton updates ([`super::iqn_ils`]), of the interface values.

use super::{step, Scheme, StepReport, System};
use crate::coupling::Discrete;
use crate::unit::{can_get_and_set_state, SavedState};
use crate::MasterError;

/// Relaxation of the interface values in the iterative scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Relaxation {
    Constant(f64),
    /// Aitken's dynamic relaxation, starting from (and bounded by) the given factor.
    Aitken(f64),
    /// IQN-ILS: quasi-Newton from least squares over the secant columns of this step and of
    /// `reuse` past steps; `omega` relaxes the very first update.
    IqnIls {
        omega: f64,
        reuse: usize,
    },
}

/// Iterative (implicit) coupling: each macro step is repeated from saved states
/// (fmi2GetFMUstate / SetFMUstate) until the interface values at `t + h` stop changing.
pub struct Iterative {
    pub relaxation: Relaxation,
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Residual history of the last step (logged).
    pub history: Vec<f64>,
    prepared: bool,
    /// IQN-ILS columns (scheme workspace, kept across macro steps).
    qn: Option<super::iqn_ils::IqnIls>,
}

impl Iterative {
    pub fn new(relaxation: Relaxation, tolerance: f64, max_iterations: usize) -> Self {
        Iterative {
            relaxation,
            tolerance,
            max_iterations: max_iterations.max(1),
            history: Vec::new(),
            prepared: false,
            qn: match relaxation {
                Relaxation::IqnIls { omega, reuse } => {
                    Some(super::iqn_ils::IqnIls::new(omega, reuse))
                }
                _ => None,
            },
        }
    }
}

/// Scale of a link's values, so that fields in Pa and in 1 can share one residual.
fn scale(v: &[f64]) -> f64 {
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    if rms > 0.0 {
        rms
    } else {
        1.0
    }
}

impl Scheme for Iterative {
    fn name(&self) -> String {
        match self.relaxation {
            Relaxation::Constant(w) => format!("iterative(constant {w})"),
            Relaxation::Aitken(w) => format!("iterative(aitken {w})"),
            Relaxation::IqnIls { omega, reuse } => {
                format!("iterative(iqn_ils {omega}, reuse {reuse})")
            }
        }
    }
    /// FMI 2.0 §4.3.1 / §2.1.8: rolling back needs fmi2GetFMUstate / fmi2SetFMUstate, so every
    /// unit must declare canGetAndSetFMUstate="true"; the units are told that an earlier state
    /// may be set (noSetFMUStatePriorToCurrentPoint = false).
    fn prepare(&mut self, sys: &mut System) -> Result<(), MasterError> {
        for u in sys.units.iter() {
            if !can_get_and_set_state(u.as_ref()) {
                return Err(MasterError::Connection(format!(
                    "the iterative scheme repeats each macro step from a saved FMU state, but \
                     unit `{}` declares canGetAndSetFMUstate=\"false\" in its \
                     modelDescription.xml: use jacobi or gauss_seidel for it",
                    u.name()
                )));
            }
        }
        for u in sys.units.iter_mut() {
            u.set_may_roll_back(true);
        }
        self.prepared = true;
        Ok(())
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        if !self.prepared {
            self.prepare(sys)?;
        }
        let n = sys.units.len();
        let mut saved: Vec<SavedState> = Vec::with_capacity(n);
        for u in sys.units.iter_mut() {
            saved.push(u.save()?);
        }
        // x: the interface values held over the step; start from the current outputs.
        sys.links.read(&mut sys.units, None)?;
        // Only Real links are iterated and relaxed; Integer, Boolean and String links keep the
        // values read at t (as in Jacobi) and are set again with every iteration.
        let real: Vec<usize> = (0..sys.links.links.len())
            .filter(|&i| sys.links.links[i].discrete == Discrete::None)
            .collect();
        let mut x: Vec<Vec<f64>> = real
            .iter()
            .map(|&i| sys.links.links[i].value.clone())
            .collect();
        let scales: Vec<f64> = x.iter().map(|v| scale(v)).collect();
        let mut r_prev: Option<Vec<Vec<f64>>> = None;
        let mut omega = match self.relaxation {
            Relaxation::Constant(w) | Relaxation::Aitken(w) => w,
            Relaxation::IqnIls { omega, .. } => omega,
        };
        if let Some(qn) = self.qn.as_mut() {
            qn.begin_step();
        }
        let mut qn = self.qn.take();
        self.history.clear();
        let mut report = StepReport::default();
        let result = (|| {
            for k in 0..self.max_iterations {
                if k > 0 {
                    for (u, s) in sys.units.iter_mut().zip(&saved) {
                        u.restore(s)?;
                    }
                }
                for (&li, xv) in real.iter().zip(&x) {
                    sys.links.links[li].value.copy_from_slice(xv);
                }
                let mut s = Vec::new();
                sys.links.write(&mut sys.units, None, false, &mut s)?;
                for u in 0..n {
                    step(&mut sys.units, u, t, h)?;
                }
                // y: the outputs at t + h that these inputs produced.
                let mut r: Vec<Vec<f64>> = Vec::with_capacity(x.len());
                let mut norm2 = 0.0;
                for (li, &i) in real.iter().enumerate() {
                    let l = &sys.links.links[i];
                    let mut y = vec![0.0; l.value.len()];
                    sys.units[l.from].get_real(&l.from_vrs, &mut y)?;
                    let rv: Vec<f64> = y
                        .iter()
                        .zip(&x[li])
                        .map(|(y, x)| (y - x) / scales[li])
                        .collect();
                    norm2 += rv.iter().map(|v| v * v).sum::<f64>() / rv.len().max(1) as f64;
                    r.push(rv);
                }
                let res = (norm2 / x.len().max(1) as f64).sqrt();
                self.history.push(res);
                report = StepReport {
                    iterations: k + 1,
                    residual: res,
                };
                if res <= self.tolerance || k + 1 == self.max_iterations {
                    break;
                }
                if let (Relaxation::Aitken(w0), Some(rp)) = (self.relaxation, &r_prev) {
                    let (mut num, mut den) = (0.0, 0.0);
                    for (a, b) in rp.iter().zip(&r) {
                        for (p, c) in a.iter().zip(b) {
                            num += p * (c - p);
                            den += (c - p) * (c - p);
                        }
                    }
                    if den > 0.0 {
                        omega = -omega * num / den;
                    }
                    // Keep 0 < omega <= 1: the update is then a convex combination of the last
                    // guess and the last output, so bounds that both respect (beta >= 0,
                    // 0 < porosity <= 1, T > 0) hold for the relaxed values too.
                    if omega.is_nan() || omega <= 1e-3 {
                        omega = w0;
                    }
                    omega = omega.min(1.0);
                }
                if let Some(qn) = qn.as_mut() {
                    // Flat vectors over the Real links; the residual weights are 1/scale.
                    let mut flat_x = Vec::new();
                    let mut flat_y = Vec::new();
                    let mut w = Vec::new();
                    for ((xv, rv), sc) in x.iter().zip(&r).zip(&scales) {
                        for (xi, ri) in xv.iter().zip(rv) {
                            flat_x.push(*xi);
                            flat_y.push(xi + ri * sc);
                            w.push(1.0 / sc);
                        }
                    }
                    let next = qn.update(&flat_x, &flat_y, &w);
                    let mut it = next.into_iter();
                    for xv in x.iter_mut() {
                        for xi in xv.iter_mut() {
                            *xi = it.next().unwrap_or(*xi);
                        }
                    }
                } else {
                    for ((xv, rv), sc) in x.iter_mut().zip(&r).zip(&scales) {
                        for (xi, ri) in xv.iter_mut().zip(rv) {
                            *xi += omega * ri * sc;
                        }
                    }
                }
                // A quasi-Newton step can leave the inputs' declared range, and even a convex
                // combination can round to -1e-17 below a bound of 0: keep each value within
                // what the receiving unit accepts (the unit would refuse it).
                for (&li, xv) in real.iter().zip(x.iter_mut()) {
                    sys.links.links[li].keep_in_bounds(xv);
                }
                r_prev = Some(r);
            }
            Ok::<(), MasterError>(())
        })();
        self.qn = qn;
        for (u, s) in sys.units.iter_mut().zip(saved) {
            u.free_state(s);
        }
        result?;
        log::debug!(
            "t = {t:.6} s: {} iterations, residuals {:?}",
            report.iterations,
            self.history
        );
        Ok(report)
    }
}
