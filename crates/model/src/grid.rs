//! The uniform Cartesian grid shared by the gas solver, the particle-to-grid mapping and the
//! FMI field blocks.
//!
//! Axes: `x` is the bed width (index `i`), `y` the bed depth (index `j`), `z` the height (index
//! `k`); gravity points along `-z`. The domain spans `[0, lx] x [0, ly] x [0, lz]`.
//!
//! **Cell order** (the order of every field block exchanged through FMI): `i` runs fastest, then
//! `j`, then `k`: `cell = i + nx * (j + ny * k)`. Only interior cells are exchanged; the gas
//! solver's boundary (ghost) cells never leave it.

use serde::{Deserialize, Serialize};

/// A uniform Cartesian grid of `nx * ny * nz` interior cells over a box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Number of cells along x (width), y (depth), z (height).
    pub n: [usize; 3],
    /// Box size along x, y, z \[m\].
    pub size: [f64; 3],
}

impl Grid {
    pub fn new(n: [usize; 3], size: [f64; 3]) -> Self {
        Grid { n, size }
    }
    /// Total number of interior cells.
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    /// Cell size along each axis \[m\].
    pub fn dx(&self) -> [f64; 3] {
        [
            self.size[0] / self.n[0] as f64,
            self.size[1] / self.n[1] as f64,
            self.size[2] / self.n[2] as f64,
        ]
    }
    /// Cell volume \[m^3\].
    pub fn cell_volume(&self) -> f64 {
        let d = self.dx();
        d[0] * d[1] * d[2]
    }
    /// Flat index of cell `(i, j, k)` in the documented order (i fastest).
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// Inverse of [`Grid::index`].
    #[inline]
    pub fn ijk(&self, cell: usize) -> (usize, usize, usize) {
        let i = cell % self.n[0];
        let jk = cell / self.n[0];
        (i, jk % self.n[1], jk / self.n[1])
    }
    /// Centre of cell `(i, j, k)` \[m\].
    pub fn centre(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let d = self.dx();
        [
            (i as f64 + 0.5) * d[0],
            (j as f64 + 0.5) * d[1],
            (k as f64 + 0.5) * d[2],
        ]
    }
    /// The cell holding point `x`, clamped to the grid.
    pub fn cell_of(&self, x: [f64; 3]) -> (usize, usize, usize) {
        let d = self.dx();
        let c = |a: usize| ((x[a] / d[a]).floor().max(0.0) as usize).min(self.n[a] - 1);
        (c(0), c(1), c(2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn index_round_trip() {
        let g = Grid::new([3, 2, 5], [0.3, 0.2, 0.5]);
        for c in 0..g.cells() {
            let (i, j, k) = g.ijk(c);
            assert_eq!(g.index(i, j, k), c);
        }
        assert_eq!(g.index(1, 0, 0), 1);
        assert_eq!(g.index(0, 1, 0), 3);
        assert_eq!(g.index(0, 0, 1), 6);
    }
}
