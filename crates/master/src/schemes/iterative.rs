//! Iterative (implicit) coupling with rollback through saved FMU states; the interface values
//! of each iteration come from an [`Update`] (constant or Aitken relaxation, IQN-ILS).

use super::update::Update;
use super::{step, Scheme, StepReport, System};
use crate::coupling::Discrete;
use crate::unit::{can_get_and_set_state, SavedState};
use crate::MasterError;
use std::ops::Range;

/// Iterative (implicit) coupling: each macro step is repeated from saved states
/// (fmi2GetFMUstate / SetFMUstate) until the interface values at `t + h` stop changing.
pub struct Iterative {
    /// How the next iteration's interface values are chosen (workspace kept across steps).
    pub update: Box<dyn Update>,
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Residual history of the last step (logged).
    pub history: Vec<f64>,
    prepared: bool,
}

impl Iterative {
    pub fn new(update: Box<dyn Update>, tolerance: f64, max_iterations: usize) -> Self {
        Iterative {
            update,
            tolerance,
            max_iterations: max_iterations.max(1),
            history: Vec::new(),
            prepared: false,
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
        format!("iterative({})", self.update.name())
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
        // x, its residual and scales flat over the Real links; `spans` are each link's part.
        let mut x: Vec<f64> = Vec::new();
        let mut scales: Vec<f64> = Vec::new();
        let mut spans: Vec<Range<usize>> = Vec::with_capacity(real.len());
        for &i in &real {
            let v = &sys.links.links[i].value;
            spans.push(x.len()..x.len() + v.len());
            x.extend_from_slice(v);
            scales.extend(std::iter::repeat_n(scale(v), v.len()));
        }
        let mut r = vec![0.0; x.len()];
        self.update.reset();
        self.history.clear();
        let mut report = StepReport::default();
        let result = (|| {
            for k in 0..self.max_iterations {
                if k > 0 {
                    for (u, s) in sys.units.iter_mut().zip(&saved) {
                        u.restore(s)?;
                    }
                }
                for (&li, span) in real.iter().zip(&spans) {
                    sys.links.links[li].value.copy_from_slice(&x[span.clone()]);
                }
                let mut s = Vec::new();
                sys.links.write(&mut sys.units, None, false, &mut s)?;
                for u in 0..n {
                    step(&mut sys.units, u, t, h)?;
                }
                // y: the outputs at t + h that these inputs produced; r = (y - x) / scale.
                let mut norm2 = 0.0;
                for (&i, span) in real.iter().zip(&spans) {
                    let l = &sys.links.links[i];
                    let mut y = vec![0.0; l.value.len()];
                    sys.units[l.from].get_real(&l.from_vrs, &mut y)?;
                    let rv = &mut r[span.clone()];
                    let xs = x[span.clone()].iter().zip(&scales[span.clone()]);
                    for ((ri, y), (x, sc)) in rv.iter_mut().zip(&y).zip(xs) {
                        *ri = (y - x) / sc;
                    }
                    norm2 += rv.iter().map(|v| v * v).sum::<f64>() / rv.len().max(1) as f64;
                }
                let res = (norm2 / real.len().max(1) as f64).sqrt();
                self.history.push(res);
                report = StepReport {
                    iterations: k + 1,
                    residual: res,
                };
                if res <= self.tolerance || k + 1 == self.max_iterations {
                    break;
                }
                x = self.update.next(&x, &r, &scales);
                // A quasi-Newton step can leave the inputs' declared range, and even a convex
                // combination can round to -1e-17 below a bound of 0: keep each value within
                // what the receiving unit accepts (the unit would refuse it).
                for (&li, span) in real.iter().zip(&spans) {
                    sys.links.links[li].keep_in_bounds(&mut x[span.clone()]);
                }
            }
            Ok::<(), MasterError>(())
        })();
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
