//! The padded grid: interior cells `1..=n` along each axis plus one ghost layer (`0` and
//! `n + 1`). All gas fields are flat `Vec<f64>` over it, `i` fastest.
//!
//! Face arrays: entry `c` of the `a`-velocity array is the face on the `+a` side of padded
//! cell `c`. Along axis `a` the faces of the box are at padded index `0` (the `a_min` face)
//! and `n_a` (the `a_max` face); interior faces are `1..n_a`.

use crate::grid::Grid;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Interior cells per axis.
    pub n: [usize; 3],
    /// Padded cells per axis (`n + 2`).
    pub p: [usize; 3],
    /// Flat strides of the padded array along x, y, z.
    pub s: [usize; 3],
    /// Cell size \[m\].
    pub h: [f64; 3],
    /// Padded array length.
    pub len: usize,
}

impl Layout {
    pub fn new(grid: &Grid) -> Layout {
        let n = grid.n;
        let p = [n[0] + 2, n[1] + 2, n[2] + 2];
        Layout {
            n,
            p,
            s: [1, p[0], p[0] * p[1]],
            h: grid.dx(),
            len: p[0] * p[1] * p[2],
        }
    }
    /// Flat index of padded cell `(i, j, k)`.
    #[inline]
    pub fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.p[0] * (j + self.p[1] * k)
    }
    /// Padded index of interior cell number `cell` (grid order).
    #[inline]
    pub fn padded(&self, cell: usize) -> usize {
        let i = cell % self.n[0];
        let jk = cell / self.n[0];
        self.idx(i + 1, jk % self.n[1] + 1, jk / self.n[1] + 1)
    }
    /// Padded coordinates of flat index `c`.
    #[inline]
    pub fn coords(&self, c: usize) -> [usize; 3] {
        [
            c % self.p[0],
            (c / self.p[0]) % self.p[1],
            c / (self.p[0] * self.p[1]),
        ]
    }
    /// Number of interior cells.
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    /// Cell volume \[m3\].
    pub fn volume(&self) -> f64 {
        self.h[0] * self.h[1] * self.h[2]
    }
    /// The two axes tangential to axis `a`, in increasing order.
    #[inline]
    pub fn tangential(a: usize) -> [usize; 2] {
        match a {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        }
    }
    /// Cells on face `f` (0 = x_min, 1 = x_max, ... 5 = z_max).
    pub fn face_cells(&self, f: usize) -> usize {
        let [b, c] = Self::tangential(f / 2);
        self.n[b] * self.n[c]
    }
    /// Index of the boundary-face cell on a face of axis `a` for padded coordinates `x`
    /// (the tangential coordinates are clamped into the interior).
    #[inline]
    pub fn face_cell(&self, a: usize, x: [usize; 3]) -> usize {
        let [b, c] = Self::tangential(a);
        let tb = x[b].clamp(1, self.n[b]) - 1;
        let tc = x[c].clamp(1, self.n[c]) - 1;
        tb + self.n[b] * tc
    }
}
