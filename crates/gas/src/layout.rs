//! The padded grid: interior cells `1..=n` along each axis plus one ghost layer (`0` and
//! `n + 1`). All gas fields are flat `Vec<f64>` over it, `i` fastest.
//!
//! Face arrays: entry `c` of the `a`-velocity array is the face on the `+a` side of padded
//! cell `c`. Along axis `a` the faces of the box are at padded index `0` (the `a_min` face)
//! and `n_a` (the `a_max` face); interior faces are `1..n_a`.

use hotbed_model::grid::Grid;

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
    /// (grid-order cell number, padded index) of every interior cell, in grid order, without
    /// the divisions of [`Layout::padded`].
    #[inline]
    pub fn interior(&self) -> Interior {
        Interior {
            cell: 0,
            end: self.cells(),
            c: self.idx(1, 1, 1),
            i: 0,
            j: 0,
            nx: self.n[0],
            ny: self.n[1],
            px: self.p[0],
        }
    }
    /// Padded indices of the ghost layer (every padded cell with a coordinate 0 or n + 1).
    pub fn ghosts(&self) -> impl Iterator<Item = usize> {
        let [px, py, pz] = self.p;
        (0..pz).flat_map(move |k| {
            (0..py).flat_map(move |j| {
                let edge = k == 0 || k == pz - 1 || j == 0 || j == py - 1;
                let b = px * (j + py * k);
                (0..px)
                    .filter(move |&i| edge || i == 0 || i == px - 1)
                    .map(move |i| b + i)
            })
        })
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
    /// Padded coordinates with `xa` along axis `a` and `tb`, `tc` along its tangential axes
    /// (in [`Layout::tangential`] order).
    #[inline]
    pub fn point(a: usize, xa: usize, tb: usize, tc: usize) -> [usize; 3] {
        let [b, c] = Self::tangential(a);
        let mut x = [0; 3];
        x[a] = xa;
        x[b] = tb;
        x[c] = tc;
        x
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

/// Iterator of [`Layout::interior`].
pub struct Interior {
    cell: usize,
    end: usize,
    c: usize,
    i: usize,
    j: usize,
    nx: usize,
    ny: usize,
    px: usize,
}

impl Iterator for Interior {
    type Item = (usize, usize);
    #[inline]
    fn next(&mut self) -> Option<(usize, usize)> {
        if self.cell == self.end {
            return None;
        }
        let out = (self.cell, self.c);
        self.cell += 1;
        self.c += 1;
        self.i += 1;
        if self.i == self.nx {
            // skip the two x ghosts; at the end of a layer the two y ghost rows
            self.i = 0;
            self.c += 2;
            self.j += 1;
            if self.j == self.ny {
                self.j = 0;
                self.c += 2 * self.px;
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn interior_and_ghosts_match_the_index_maps() {
        let g = Grid::new([3, 2, 4], [0.3, 0.2, 0.4]);
        let lay = Layout::new(&g);
        let it: Vec<_> = lay.interior().collect();
        let want: Vec<_> = (0..lay.cells()).map(|c| (c, lay.padded(c))).collect();
        assert_eq!(it, want);
        let ghosts: Vec<_> = lay.ghosts().collect();
        let want: Vec<_> = (0..lay.len)
            .filter(|&c| {
                let x = lay.coords(c);
                (0..3).any(|a| x[a] == 0 || x[a] == lay.n[a] + 1)
            })
            .collect();
        assert_eq!(ghosts, want);
    }
}
