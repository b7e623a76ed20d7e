//! Preconditioned conjugate gradients with an incomplete-Cholesky preconditioner (ICCG) for the
//! symmetric positive-definite 7-point systems of the gas solver (energy, momentum, pressure).
//!
//! The matrix is stored as diagonals: `diag[c]` and, per axis, `off[a][c] >= 0`, the coupling
//! of unknown `c` with its `+a` neighbour (the matrix entry is `-off`). In a periodic direction
//! the last unknown along the axis couples with the first.
//!
//! The preconditioner is IC(0) in its diagonal form (DIC): `M = (D + L) D^-1 (D + L^T)`, `L` the
//! strict lower part of the matrix, `D` pivots chosen so that `diag(M) = diag(A)`. It uses the
//! non-periodic couplings only (still symmetric positive definite, so CG stays valid); the
//! periodic wrap couplings enter the matrix-vector product exactly.

use serde::{Deserialize, Serialize};

/// The outcome of one linear solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// CG iterations.
    pub iterations: usize,
    /// Final `||b - A x||_2 / scale`, scale = `max(||b||_2, ||diag x||_2)`.
    pub residual: f64,
    /// Whether `residual <= rtol`.
    pub converged: bool,
}

/// A 7-point SPD system `A x = rhs` on a box of `dims` unknowns (i fastest).
#[derive(Clone, Debug)]
pub struct Stencil7 {
    pub dims: [usize; 3],
    pub periodic: [bool; 3],
    pub diag: Vec<f64>,
    pub off: [Vec<f64>; 3],
    pub rhs: Vec<f64>,
    inv_pivot: Vec<f64>,
    factored: bool,
    r: Vec<f64>,
    z: Vec<f64>,
    d: Vec<f64>,
    q: Vec<f64>,
}

impl Stencil7 {
    pub fn new(dims: [usize; 3], periodic: [bool; 3]) -> Stencil7 {
        let n = dims[0] * dims[1] * dims[2];
        let v = || vec![0.0; n];
        Stencil7 {
            dims,
            periodic,
            diag: v(),
            off: [v(), v(), v()],
            rhs: v(),
            inv_pivot: v(),
            factored: false,
            r: v(),
            z: v(),
            d: v(),
            q: v(),
        }
    }
    pub fn len(&self) -> usize {
        self.diag.len()
    }
    pub fn is_empty(&self) -> bool {
        self.diag.is_empty()
    }
    /// Zero matrix and right-hand side.
    pub fn clear(&mut self) {
        self.diag.fill(0.0);
        for o in &mut self.off {
            o.fill(0.0);
        }
        self.rhs.fill(0.0);
    }
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
    #[inline]
    fn stride(&self, a: usize) -> usize {
        match a {
            0 => 1,
            1 => self.dims[0],
            _ => self.dims[0] * self.dims[1],
        }
    }
    /// Add a symmetric coupling `coef * (x_c - x_nb)` between unknown `c` (coordinate `ia`
    /// along `a`) and its `+a` neighbour (wrapped in a periodic direction). A coupling of an
    /// unknown with itself (one periodic cell) is dropped: it has no effect on the solution.
    #[inline]
    pub fn couple(&mut self, c: usize, ia: usize, a: usize, coef: f64) {
        let n = self.dims[a];
        let nb = if ia + 1 < n {
            c + self.stride(a)
        } else {
            debug_assert!(self.periodic[a]);
            c - (n - 1) * self.stride(a)
        };
        if nb == c {
            return;
        }
        self.diag[c] += coef;
        self.diag[nb] += coef;
        self.off[a][c] += coef;
    }

    /// Remove unknown `c` from the system and fix it at `value` (symmetrically: its couplings
    /// move to the neighbours' right-hand sides). Used to pin the level of a pure-Neumann
    /// pressure.
    pub fn pin(&mut self, c: usize, value: f64) {
        let [nx, ny, nz] = self.dims;
        let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
        let coords = [i, j, k];
        for a in 0..3 {
            let s = self.stride(a);
            let n = [nx, ny, nz][a];
            if n == 1 {
                continue;
            }
            // +a neighbour: entry off[a][c]
            let up = if coords[a] + 1 < n {
                Some(c + s)
            } else if self.periodic[a] {
                Some(c - (n - 1) * s)
            } else {
                None
            };
            if let Some(nb) = up {
                let o = std::mem::take(&mut self.off[a][c]);
                self.rhs[nb] += o * value;
            }
            // -a neighbour: entry off[a][nb]
            let down = if coords[a] > 0 {
                Some(c - s)
            } else if self.periodic[a] {
                Some(c + (n - 1) * s)
            } else {
                None
            };
            if let Some(nb) = down {
                let o = std::mem::take(&mut self.off[a][nb]);
                self.rhs[nb] += o * value;
            }
        }
        self.diag[c] = 1.0;
        self.rhs[c] = value;
    }

    /// y = A x.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let [nx, ny, nz] = self.dims;
        for c in 0..x.len() {
            y[c] = self.diag[c] * x[c];
        }
        let sxy = nx * ny;
        let (ox, oy, oz) = (&self.off[0], &self.off[1], &self.off[2]);
        for row in 0..ny * nz {
            let b = row * nx;
            for c in b..b + nx - 1 {
                y[c] -= ox[c] * x[c + 1];
                y[c + 1] -= ox[c] * x[c];
            }
            if self.periodic[0] && nx > 1 {
                let c = b + nx - 1;
                y[c] -= ox[c] * x[b];
                y[b] -= ox[c] * x[c];
            }
        }
        for k in 0..nz {
            let b = k * sxy;
            for c in b..b + sxy - nx {
                y[c] -= oy[c] * x[c + nx];
                y[c + nx] -= oy[c] * x[c];
            }
            if self.periodic[1] && ny > 1 {
                for c in b + sxy - nx..b + sxy {
                    let w = c - (sxy - nx);
                    y[c] -= oy[c] * x[w];
                    y[w] -= oy[c] * x[c];
                }
            }
        }
        let n = x.len();
        for c in 0..n - sxy {
            y[c] -= oz[c] * x[c + sxy];
            y[c + sxy] -= oz[c] * x[c];
        }
        if self.periodic[2] && nz > 1 {
            for c in n - sxy..n {
                let w = c - (n - sxy);
                y[c] -= oz[c] * x[w];
                y[w] -= oz[c] * x[c];
            }
        }
    }

    /// DIC pivots. A non-positive pivot (not expected for these M-matrices) falls back to the
    /// Jacobi pivot of that row; a non-positive diagonal is an error.
    fn factor(&mut self) -> Result<(), String> {
        let [nx, ny, nz] = self.dims;
        let sxy = nx * ny;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = i + nx * (j + ny * k);
                    let a = self.diag[c];
                    if !(a > 0.0 && a.is_finite()) {
                        return Err(format!("matrix diagonal {a} at unknown {c}"));
                    }
                    let mut d = a;
                    if i > 0 {
                        d -= self.off[0][c - 1].powi(2) * self.inv_pivot[c - 1];
                    }
                    if j > 0 {
                        d -= self.off[1][c - nx].powi(2) * self.inv_pivot[c - nx];
                    }
                    if k > 0 {
                        d -= self.off[2][c - sxy].powi(2) * self.inv_pivot[c - sxy];
                    }
                    self.inv_pivot[c] = if d > 1e-12 * a { 1.0 / d } else { 1.0 / a };
                }
            }
        }
        Ok(())
    }

    /// z = M^-1 r (rows peeled so that the inner loops carry no branches).
    fn precondition(&self, r: &[f64], z: &mut [f64]) {
        let [nx, ny, nz] = self.dims;
        let sxy = nx * ny;
        let (ox, oy, oz, ip) = (&self.off[0], &self.off[1], &self.off[2], &self.inv_pivot);
        // forward: (D + L) y = r
        for k in 0..nz {
            for j in 0..ny {
                let b = nx * (j + ny * k);
                for c in b..b + nx {
                    let mut acc = r[c];
                    if j > 0 {
                        acc += oy[c - nx] * z[c - nx];
                    }
                    if k > 0 {
                        acc += oz[c - sxy] * z[c - sxy];
                    }
                    z[c] = acc;
                }
                z[b] *= ip[b];
                for c in b + 1..b + nx {
                    z[c] = (z[c] + ox[c - 1] * z[c - 1]) * ip[c];
                }
            }
        }
        // backward: (D + L^T) z = D y
        for k in (0..nz).rev() {
            for j in (0..ny).rev() {
                let b = nx * (j + ny * k);
                let (up_y, up_z) = (j + 1 < ny, k + 1 < nz);
                for c in b..b + nx {
                    let mut acc = 0.0;
                    if up_y {
                        acc += oy[c] * z[c + nx];
                    }
                    if up_z {
                        acc += oz[c] * z[c + sxy];
                    }
                    z[c] += acc * ip[c];
                }
                for c in (b..b + nx - 1).rev() {
                    z[c] += ox[c] * z[c + 1] * ip[c];
                }
            }
        }
    }

    /// Solve `A x = rhs` starting from `x` (warm start) until
    /// `||r||_2 <= rtol * max(||rhs||_2, ||diag x||_2)` or `max_iter` iterations.
    pub fn solve(
        &mut self,
        x: &mut [f64],
        rtol: f64,
        max_iter: usize,
    ) -> Result<SolveStats, String> {
        self.solve_with(x, rtol, max_iter, true)
    }

    /// [`Stencil7::solve`], with `refactor = false` keeping the IC(0) factors of the last
    /// factorised matrix as preconditioner (any SPD preconditioner keeps CG exact; a close
    /// matrix keeps it effective). The first solve always factorises.
    pub fn solve_with(
        &mut self,
        x: &mut [f64],
        rtol: f64,
        max_iter: usize,
        refactor: bool,
    ) -> Result<SolveStats, String> {
        let n = self.len();
        if n == 0 {
            return Ok(SolveStats {
                iterations: 0,
                residual: 0.0,
                converged: true,
            });
        }
        if refactor || !self.factored {
            self.factor()?;
            self.factored = true;
        }
        let mut r = std::mem::take(&mut self.r);
        let mut z = std::mem::take(&mut self.z);
        let mut d = std::mem::take(&mut self.d);
        let mut q = std::mem::take(&mut self.q);
        self.apply(x, &mut q);
        let mut bb = 0.0;
        let mut dx = 0.0;
        let mut rr = 0.0;
        for c in 0..n {
            r[c] = self.rhs[c] - q[c];
            bb += self.rhs[c] * self.rhs[c];
            dx += (self.diag[c] * x[c]).powi(2);
            rr += r[c] * r[c];
        }
        let scale = bb.sqrt().max(dx.sqrt()).max(f64::MIN_POSITIVE);
        let mut res = rr.sqrt() / scale;
        let mut it = 0;
        if res > rtol {
            self.precondition(&r, &mut z);
            d.copy_from_slice(&z);
            let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            while it < max_iter {
                it += 1;
                self.apply(&d, &mut q);
                let dq: f64 = d.iter().zip(&q).map(|(a, b)| a * b).sum();
                if dq.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                    break;
                }
                let alpha = rz / dq;
                rr = 0.0;
                for c in 0..n {
                    x[c] += alpha * d[c];
                    r[c] -= alpha * q[c];
                    rr += r[c] * r[c];
                }
                res = rr.sqrt() / scale;
                if res <= rtol {
                    break;
                }
                self.precondition(&r, &mut z);
                let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
                let beta = rz_new / rz;
                rz = rz_new;
                for c in 0..n {
                    d[c] = z[c] + beta * d[c];
                }
            }
        }
        self.r = r;
        self.z = z;
        self.d = d;
        self.q = q;
        Ok(SolveStats {
            iterations: it,
            residual: res,
            converged: res <= rtol && res.is_finite(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic-x, walled-y/z Poisson-like system with a positive shift: ICCG must reproduce
    /// a manufactured solution to the tolerance.
    #[test]
    fn solves_manufactured_system() {
        let dims = [5, 4, 3];
        let mut m = Stencil7::new(dims, [true, false, false]);
        for k in 0..3 {
            for j in 0..4 {
                for i in 0..5 {
                    let c = m.index(i, j, k);
                    m.diag[c] += 0.1;
                    m.couple(c, i, 0, 1.0);
                    if j + 1 < 4 {
                        m.couple(c, j, 1, 2.0);
                    }
                    if k + 1 < 3 {
                        m.couple(c, k, 2, 0.5);
                    }
                }
            }
        }
        let exact: Vec<f64> = (0..m.len()).map(|c| (c as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; m.len()];
        m.apply(&exact, &mut b);
        m.rhs.copy_from_slice(&b);
        let mut x = vec![0.0; m.len()];
        let st = m.solve(&mut x, 1e-12, 200).unwrap();
        assert!(st.converged, "{st:?}");
        for c in 0..m.len() {
            assert!(
                (x[c] - exact[c]).abs() < 1e-9,
                "{c}: {} vs {}",
                x[c],
                exact[c]
            );
        }
    }
}
