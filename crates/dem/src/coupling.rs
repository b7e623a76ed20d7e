//! Particle <-> grid mapping with one smoothed delta kernel, used both ways (seed Section 3).
//!
//! **Kernel**: a product of 1-D hat (tent) functions of half-width h_a = `kernel_width` x dx_a
//! along each axis a (1 = a cell-sized hat), sampled at the cell centres and normalised per axis
//! so that the weights of a particle sum to 1 to round-off; with `kernel_width = 1` these are
//! exactly the trilinear (cloud-in-cell) weights, on any grid, also with anisotropic cells.
//!
//! **Walls**: the weight that falls on a cell centre outside the grid is reflected into its mirror
//! cell (ghost -1 -> 0, -2 -> 1, n -> n-1, ...). That equals depositing a mirror image of every
//! particle behind the wall, so a uniform packing has an unbiased porosity up to the wall.
//!
//! **Fields** (per unit cell volume, COMMON.md contract): porosity eps = 1 - sum_a V_a w_ac / V_c,
//! beta = sum_a B_a w_ac / V_c with B_a = beta_a V_a/(1-eps_a), alpha = sum_a B_a v_a w_ac / V_c,
//! heat_coeff = sum_a H_a w_ac / V_c and heat_source = sum_a H_a T_a w_ac / V_c, H_a = h_eff,a A_a.
//! Since the weights of a particle sum to 1, total solid volume, drag momentum and heat are
//! conserved exactly (to round-off) by the mapping.
//!
//! **grad p** at a particle: central differences of the cell-centred pressure at the cell centres
//! (one-sided in the first and last cell of an axis, 0 on an axis with one cell), interpolated with
//! the same kernel weights. A linear pressure field is reproduced exactly.
//!
//! The porosity is reported as mapped (it may be low in a dense bed with a narrow kernel); the drag
//! and heat closures evaluate it clamped to [`EPS_MIN_CLOSURE`, 1].

use hotbed_model::grid::Grid;
use serde::{Deserialize, Serialize};

/// Lower bound of the porosity fed to the drag and heat-transfer closures (not to the outputs).
pub const EPS_MIN_CLOSURE: f64 = 0.2;

/// At most this many cells per axis in a stencil (kernel half-width <= 3.5 cells).
pub const MAX_AXIS: usize = 8;

/// The smoothed delta kernel on a grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kernel {
    pub grid: Grid,
    /// Half-width per axis, in cells of that axis.
    pub half: [f64; 3],
}

/// 1-D weights of one axis: cell indices (already mirrored) and weights.
#[derive(Clone, Copy, Debug)]
pub struct Axis {
    pub idx: [u32; MAX_AXIS],
    pub w: [f64; MAX_AXIS],
    pub n: usize,
}

fn mirror(mut c: i64, n: i64) -> usize {
    loop {
        if c < 0 {
            c = -1 - c;
        } else if c >= n {
            c = 2 * n - 1 - c;
        } else {
            return c as usize;
        }
    }
}

impl Kernel {
    /// `kernel_width` as in the scene: half-width in cells along every axis.
    pub fn new(grid: Grid, kernel_width: f64) -> Result<Kernel, String> {
        let half: [f64; 3] = [kernel_width; 3];
        for (a, h) in half.iter().enumerate() {
            if !(*h >= 0.5 && *h <= 3.5) {
                return Err(format!(
                    "particles.kernel_width = {kernel_width}: the kernel half-width along axis {a} \
                     is {h:.3} cells; it must lie in [0.5, 3.5] cells"
                ));
            }
        }
        Ok(Kernel { grid, half })
    }

    /// Weights of axis `a` at coordinate `x` \[m\]; `dx` = [`Grid::dx`]`[a]` \[m\].
    #[inline]
    pub fn axis(&self, a: usize, x: f64, dx: f64) -> Axis {
        let s = x / dx - 0.5; // position in cell-centre units
        let h = self.half[a];
        if h == 1.0 {
            self.axis_hat1(a, s)
        } else {
            self.axis_general(a, s, h)
        }
    }

    /// [`Kernel::axis`] for any half-width `h` at `s` (cell-centre units).
    fn axis_general(&self, a: usize, s: f64, h: f64) -> Axis {
        let lo = (s - h).floor() as i64 + 1;
        let hi = (s + h).ceil() as i64 - 1;
        let mut ax = Axis {
            idx: [0; MAX_AXIS],
            w: [0.0; MAX_AXIS],
            n: 0,
        };
        let mut sum = 0.0;
        for c in lo..=hi {
            let w = 1.0 - ((c as f64 - s) / h).abs();
            if w > 0.0 && ax.n < MAX_AXIS {
                ax.idx[ax.n] = mirror(c, self.grid.n[a] as i64) as u32;
                ax.w[ax.n] = w;
                ax.n += 1;
                sum += w;
            }
        }
        if sum > 0.0 {
            for w in ax.w[..ax.n].iter_mut() {
                *w /= sum;
            }
        } else {
            // Half-width 0.5 exactly on a cell face: both neighbours weigh 0; the whole weight
            // goes to the upper one, the limit from above (the particle is never dropped).
            ax.idx[0] = mirror(s.round() as i64, self.grid.n[a] as i64) as u32;
            ax.w[0] = 1.0;
            ax.n = 1;
        }
        ax
    }

    /// [`Kernel::axis`] for the cell-sized hat (`kernel_width = 1`, the default): the two
    /// linear (cloud-in-cell) weights 1 - f and f of the cells on either side of `s` (cell-centre
    /// units), without the general loop, floor/ceil and normalisation. The same cells and, to
    /// round-off, the same weights; a zero weight is left out, and on an axis of one cell the
    /// two mirrored entries are one of weight 1.
    #[inline]
    fn axis_hat1(&self, a: usize, s: f64) -> Axis {
        let n = self.grid.n[a] as i64;
        let mut ax = Axis {
            idx: [0; MAX_AXIS],
            w: [0.0; MAX_AXIS],
            n: 0,
        };
        let c0 = s.floor();
        let f = s - c0;
        let c0 = c0 as i64;
        if n == 1 {
            ax.w[0] = 1.0;
            ax.n = 1;
            return ax;
        }
        ax.idx[0] = mirror(c0, n) as u32;
        ax.w[0] = 1.0 - f;
        ax.n = 1;
        if f > 0.0 {
            ax.idx[1] = mirror(c0 + 1, n) as u32;
            ax.w[1] = f;
            ax.n = 2;
        }
        ax
    }

    /// Call `f(cell, weight)` for every cell of the stencil at `x`; the weights sum to 1.
    #[inline]
    pub fn for_each(&self, x: [f64; 3], f: impl FnMut(usize, f64)) {
        self.for_each_dx(x, self.grid.dx(), f)
    }

    /// [`Kernel::for_each`] with the cell sizes `dx` = [`Grid::dx`] given (a caller mapping
    /// many particles divides once).
    #[inline]
    pub fn for_each_dx(&self, x: [f64; 3], dx: [f64; 3], mut f: impl FnMut(usize, f64)) {
        let ax = self.axis(0, x[0], dx[0]);
        let ay = self.axis(1, x[1], dx[1]);
        let az = self.axis(2, x[2], dx[2]);
        let [nx, ny, _] = self.grid.n;
        for k in 0..az.n {
            for j in 0..ay.n {
                let wjk = ay.w[j] * az.w[k];
                let row = nx * (ay.idx[j] as usize + ny * az.idx[k] as usize);
                for i in 0..ax.n {
                    f(row + ax.idx[i] as usize, ax.w[i] * wjk);
                }
            }
        }
    }

    /// Append the stencil at `x` (the cells and weights of [`Kernel::for_each`], in its order)
    /// to `cells` and `w`; `dx` = [`Grid::dx`]. Returns the smallest and largest cell appended.
    #[inline]
    pub fn push_stencil(
        &self,
        x: [f64; 3],
        dx: [f64; 3],
        cells: &mut Vec<u32>,
        w: &mut Vec<f64>,
    ) -> (u32, u32) {
        let (mut lo, mut hi) = (u32::MAX, 0);
        self.for_each_dx(x, dx, |c, wc| {
            let c = c as u32;
            lo = lo.min(c);
            hi = hi.max(c);
            cells.push(c);
            w.push(wc);
        });
        (lo, hi)
    }

    /// Kernel-weighted value of a cell field at `x`.
    #[inline]
    pub fn interpolate(&self, field: &[f64], x: [f64; 3]) -> f64 {
        let mut s = 0.0;
        self.for_each(x, |c, w| s += w * field[c]);
        s
    }

    /// Cell-centred gradient of a cell field (see module doc), one array per axis.
    pub fn gradient(&self, p: &[f64]) -> [Vec<f64>; 3] {
        let g = &self.grid;
        let dx = g.dx();
        let n = g.n;
        let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; g.cells()]);
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let c = g.index(i, j, k);
                    let ijk = [i, j, k];
                    for a in 0..3 {
                        if n[a] < 2 {
                            continue;
                        }
                        let at = |m: usize| {
                            let mut q = ijk;
                            q[a] = m;
                            p[g.index(q[0], q[1], q[2])]
                        };
                        let m = ijk[a];
                        out[a][c] = if m == 0 {
                            (at(1) - at(0)) / dx[a]
                        } else if m == n[a] - 1 {
                            (at(m) - at(m - 1)) / dx[a]
                        } else {
                            (at(m + 1) - at(m - 1)) / (2.0 * dx[a])
                        };
                    }
                }
            }
        }
        out
    }
}

pub use hotbed_model::interface::{DemFields, GasFields};

#[cfg(test)]
mod tests {
    use super::*;

    /// (cell, weight) summed per cell.
    fn per_cell(ax: &Axis, n: usize) -> Vec<f64> {
        let mut out = vec![0.0; n];
        for k in 0..ax.n {
            out[ax.idx[k] as usize] += ax.w[k];
        }
        out
    }

    /// The solver's cached stencils come from `push_stencil`: the same cells, weights (bit for
    /// bit) and order as `for_each`, and the range it returns bounds them, for several widths,
    /// across the walls and on an axis of one cell.
    #[test]
    fn push_stencil_is_for_each() {
        let grid = Grid {
            n: [7, 2, 1],
            size: [0.07, 0.02, 0.01],
        };
        for width in [0.5, 1.0, 1.5, 2.0, 3.5] {
            let k = Kernel::new(grid, width).unwrap();
            for m in 0..=70 {
                let x = [m as f64 * 0.001, (m % 11) as f64 * 0.002, 0.004];
                let mut want = Vec::new();
                k.for_each(x, |c, w| want.push((c as u32, w.to_bits())));
                let (mut cells, mut w) = (vec![3u32], vec![0.5]);
                let (lo, hi) = k.push_stencil(x, grid.dx(), &mut cells, &mut w);
                let got: Vec<(u32, u64)> = cells[1..]
                    .iter()
                    .zip(&w[1..])
                    .map(|(c, w)| (*c, w.to_bits()))
                    .collect();
                assert_eq!(got, want, "width {width}, x {x:?}");
                let sum: f64 = w[1..].iter().sum();
                assert!(
                    (sum - 1.0).abs() <= 8.0 * f64::EPSILON,
                    "width {width}, x {x:?}: {sum}"
                );
                assert_eq!(lo, cells[1..].iter().copied().min().unwrap());
                assert_eq!(hi, cells[1..].iter().copied().max().unwrap());
            }
        }
    }

    /// The cell-sized hat's fast path gives the general loop's weights per cell to round-off,
    /// on axes of 1, 2 and 7 cells, across each axis and exactly at cell centres and faces.
    #[test]
    fn hat1_equals_general_loop() {
        for n in [1usize, 2, 7] {
            let grid = Grid {
                n: [n, 1, 1],
                size: [0.01 * n as f64, 0.01, 0.01],
            };
            let k = Kernel::new(grid, 1.0).unwrap();
            for m in 0..=40 * n {
                let s = m as f64 / 40.0 - 0.5;
                let fast = per_cell(&k.axis_hat1(0, s), n);
                let slow = per_cell(&k.axis_general(0, s, 1.0), n);
                for c in 0..n {
                    assert!(
                        (fast[c] - slow[c]).abs() <= 4.0 * f64::EPSILON,
                        "n = {n}, s = {s}, cell {c}: {} against {}",
                        fast[c],
                        slow[c]
                    );
                }
                assert!((fast.iter().sum::<f64>() - 1.0).abs() <= 2.0 * f64::EPSILON);
            }
        }
    }
}
