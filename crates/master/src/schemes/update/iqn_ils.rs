//! IQN-ILS: interface quasi-Newton with an inverse Jacobian from least squares (Degroote,
//! Bathe & Vierendeels 2009; the default of preCICE), the third [`Update`] of the iterative
//! scheme beside constant and Aitken relaxation.
//!
//! For the fixed point x = H(x) of the interface values (x: inputs set at t + h, x~ = H(x): the
//! outputs they produce, r = x~ - x), every iteration after the first adds the column pair
//! (dr, dx~) of differences to the previous iteration. The update solves the least-squares
//! problem min || D (V alpha + r) || over the columns V = \[dr\], W = \[dx~\] (D: the per-link
//! scaling of the residual) and sets x <- x~ + W alpha. Columns of the last `reuse` macro steps are
//! kept, so after the first steps a macro step starts with a quasi-Newton update instead of a
//! relaxation. Nearly dependent columns are dropped while the QR factors are built (newest first).

use super::Update;
use std::collections::VecDeque;

/// The IQN-ILS state: the secant columns of this and past macro steps (workspace of the scheme,
/// not of the units).
#[derive(Clone, Debug)]
pub struct IqnIls {
    /// Relaxation of the very first update (no columns yet).
    pub omega: f64,
    /// Past macro steps whose columns are reused.
    pub reuse: usize,
    /// Columns of the current macro step, oldest first: (dr, dx~).
    current: Vec<(Vec<f64>, Vec<f64>)>,
    /// Columns of past macro steps, newest step first.
    past: VecDeque<Vec<(Vec<f64>, Vec<f64>)>>,
    /// (r, x~) of the previous iteration of this step.
    previous: Option<(Vec<f64>, Vec<f64>)>,
    /// Columns used by the last update (for reports).
    pub last_columns: usize,
}

/// A column is dropped when orthogonalising it against the newer ones leaves less than this
/// fraction of its length (it adds no new direction).
const FILTER: f64 = 1e-3;

impl IqnIls {
    pub fn new(omega: f64, reuse: usize) -> IqnIls {
        IqnIls {
            omega,
            reuse,
            current: Vec::new(),
            past: VecDeque::new(),
            previous: None,
            last_columns: 0,
        }
    }

    /// Start a macro step: this step's columns become past ones.
    fn begin_step(&mut self) {
        let cur = std::mem::take(&mut self.current);
        if !cur.is_empty() && self.reuse > 0 {
            self.past.push_front(cur);
        }
        self.past.truncate(self.reuse);
        self.previous = None;
    }

    /// The next input from input `x`, its output `xt` = H(x) and the residual weights `w` (one
    /// per element, 1/scale).
    pub fn quasi_newton(&mut self, x: &[f64], xt: &[f64], w: &[f64]) -> Vec<f64> {
        let r: Vec<f64> = xt.iter().zip(x).map(|(a, b)| a - b).collect();
        if let Some((rp, xtp)) = self.previous.take() {
            let dr: Vec<f64> = r.iter().zip(&rp).map(|(a, b)| a - b).collect();
            let dxt: Vec<f64> = xt.iter().zip(&xtp).map(|(a, b)| a - b).collect();
            if dr.iter().any(|v| *v != 0.0) {
                self.current.push((dr, dxt));
            }
        }
        self.previous = Some((r.clone(), xt.to_vec()));
        // Columns newest first: this step's, then the past steps'.
        let cols: Vec<&(Vec<f64>, Vec<f64>)> = self
            .current
            .iter()
            .rev()
            .chain(self.past.iter().flat_map(|s| s.iter().rev()))
            .take(x.len())
            .collect();
        // Thin QR of D V by modified Gram-Schmidt, dropping dependent columns.
        let mut q: Vec<Vec<f64>> = Vec::new();
        let mut rr: Vec<Vec<f64>> = Vec::new(); // rows of R, upper triangular
        let mut kept: Vec<usize> = Vec::new();
        for (c, (dr, _)) in cols.iter().enumerate() {
            let mut v: Vec<f64> = dr.iter().zip(w).map(|(a, b)| a * b).collect();
            let norm0 = norm(&v);
            if !(norm0 > 0.0 && norm0.is_finite()) {
                continue;
            }
            let mut coef = Vec::with_capacity(q.len() + 1);
            for qi in &q {
                let d = dot(qi, &v);
                for (vj, qj) in v.iter_mut().zip(qi) {
                    *vj -= d * qj;
                }
                coef.push(d);
            }
            let nv = norm(&v);
            if nv < FILTER * norm0 {
                continue;
            }
            for vj in v.iter_mut() {
                *vj /= nv;
            }
            coef.push(nv);
            q.push(v);
            rr.push(coef);
            kept.push(c);
        }
        self.last_columns = kept.len();
        if kept.is_empty() {
            return x
                .iter()
                .zip(&r)
                .map(|(xi, ri)| xi + self.omega * ri)
                .collect();
        }
        // alpha = R^-1 Q^T (-D r).
        let dr: Vec<f64> = r.iter().zip(w).map(|(a, b)| -a * b).collect();
        let m = kept.len();
        let b: Vec<f64> = q.iter().map(|qi| dot(qi, &dr)).collect();
        let mut alpha = vec![0.0; m];
        for i in (0..m).rev() {
            // rr[j][i] is R(i, j) for j >= i (column j's coefficients).
            let mut s = b[i];
            for j in i + 1..m {
                s -= rr[j][i] * alpha[j];
            }
            alpha[i] = s / rr[i][i];
        }
        let mut out = xt.to_vec();
        for (a, &c) in alpha.iter().zip(&kept) {
            for (o, d) in out.iter_mut().zip(&cols[c].1) {
                *o += a * d;
            }
        }
        out
    }
}

impl Update for IqnIls {
    fn name(&self) -> String {
        format!("iqn_ils {}, reuse {}", self.omega, self.reuse)
    }
    fn reset(&mut self) {
        self.begin_step();
    }
    fn next(&mut self, x: &[f64], r: &[f64], scale: &[f64]) -> Vec<f64> {
        // The outputs x~ = x + r scale; the residual weights are 1/scale.
        let xt: Vec<f64> = x
            .iter()
            .zip(r)
            .zip(scale)
            .map(|((xi, ri), sc)| xi + ri * sc)
            .collect();
        let w: Vec<f64> = scale.iter().map(|sc| 1.0 / sc).collect();
        self.quasi_newton(x, &xt, &w)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |H(x) - x|.
    fn residual(xt: &[f64], x: &[f64]) -> f64 {
        let d: Vec<f64> = xt.iter().zip(x).map(|(p, q)| p - q).collect();
        norm(&d)
    }

    /// x = H(x) = A x + b with A of spectral radius 1.5 (plain iteration diverges): IQN-ILS
    /// (Anderson-type acceleration with full memory) solves a linear problem of dimension n in
    /// at most n + 1 evaluations of H, up to round-off.
    #[test]
    fn solves_a_divergent_linear_fixed_point_in_n_plus_one_iterations() {
        let n = 5;
        // A = 1.5 * a rotation-scaled upper-triangular mix, b fixed.
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| match j as i64 - i as i64 {
                        0 => 1.5 - 0.1 * i as f64,
                        1 => 0.7,
                        -2 => -0.3,
                        _ => 0.0,
                    })
                    .collect()
            })
            .collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let h = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| (0..n).map(|j| a[i][j] * x[j]).sum::<f64>() + b[i])
                .collect()
        };
        let mut qn = IqnIls::new(0.5, 0);
        qn.reset();
        let w = vec![1.0; n];
        let mut x = vec![0.0; n];
        let mut evals = 0;
        let res = loop {
            let xt = h(&x);
            evals += 1;
            let r = residual(&xt, &x);
            if r < 1e-9 || evals > 3 * n {
                break r;
            }
            x = qn.quasi_newton(&x, &xt, &w);
        };
        assert!(res < 1e-9, "residual {res} after {evals} evaluations");
        assert!(evals <= n + 2, "{evals} evaluations for n = {n}");
        // Plain iteration diverges on this map.
        let mut y = vec![0.0; n];
        for _ in 0..50 {
            y = h(&y);
        }
        assert!(y.iter().map(|v| v.abs()).fold(0.0, f64::max) > 1e6);
    }

    /// Reused columns: the same linear map over a second "macro step" (b changed) starts with a
    /// quasi-Newton update and needs fewer evaluations than the first (measured: 9, then 2).
    #[test]
    fn reuse_of_past_steps_cuts_the_iterations() {
        let n = 6;
        let h = |x: &[f64], s: f64| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    0.8 * x[i] + 0.15 * x[(i + 1) % n] - 0.1 * x[(i + 3) % n] + s * (i as f64 + 1.0)
                })
                .collect()
        };
        let solve = |qn: &mut IqnIls, s: f64| {
            qn.reset();
            let mut x = vec![0.0; n];
            for k in 1..100 {
                let xt = h(&x, s);
                if residual(&xt, &x) < 1e-10 {
                    return k;
                }
                x = qn.quasi_newton(&x, &xt, &vec![1.0; n]);
            }
            100
        };
        let mut qn = IqnIls::new(0.5, 2);
        let first = solve(&mut qn, 1.0);
        let second = solve(&mut qn, 1.1);
        // n + 1 updates in exact arithmetic; the column filter may drop one nearly dependent
        // direction near convergence, so one more.
        assert!(first <= n + 3, "{first}");
        assert!(second < first, "reuse: {second} vs {first} evaluations");
    }
}
