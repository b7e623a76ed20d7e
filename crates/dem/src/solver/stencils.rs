//! Kernel stencils: the (cell, weight) lists of every particle at the positions of one moment,
//! cached with the porosity they map ([`Stencils`]), gathered per particle
//! ([`StencilBlock::gather`]) and spread to the cells ([`DemSolver::map_to_cells`], the same sums
//! for any thread count); the porosity field.

use super::DemSolver;
use crate::coupling::Kernel;
use crate::neighbour::BLOCK;
use crate::vec3::V3;
use hotbed_stages::Stage;
use rayon::prelude::*;

/// Kernel stencils (cell, weight) of every particle at the positions of one moment, and the
/// porosity field they map: the coupling maps the same positions four times per macro step
/// (porosity, the coupling fields' interpolation and spreading, and the next step's
/// interpolation). Valid while `key` = (steps, list builds, N) of the solver (a step moves the
/// particles, a build re-sorts them). A cache: never saved, never compared.
#[derive(Clone, Debug, Default)]
pub(super) struct Stencils {
    pub(super) key: Option<(u64, u64, usize)>,
    /// One per [`BLOCK`] particles, filled in parallel and kept between refreshes (no
    /// reallocation, no serial concatenation).
    pub(super) blocks: Vec<StencilBlock>,
    pub(super) porosity: Vec<f64>,
}

/// The stencils of one block of particles: particle k's cells are `cell[start[k]..start[k+1]]`,
/// all within `lo..=hi` (`lo > hi`: no cells).
#[derive(Clone, Debug, Default)]
pub(super) struct StencilBlock {
    start: Vec<u32>,
    cell: Vec<u32>,
    w: Vec<f64>,
    lo: u32,
    hi: u32,
}

impl StencilBlock {
    /// The stencils of the particles at `xb` (`dx` = [`hotbed_model::grid::Grid::dx`]), in place.
    pub(super) fn fill(&mut self, k: &Kernel, dx: [f64; 3], xb: &[V3]) {
        self.start.clear();
        self.cell.clear();
        self.w.clear();
        self.start.push(0);
        let (mut lo, mut hi) = (u32::MAX, 0);
        for &xi in xb {
            let (l, h) = k.push_stencil(xi, dx, &mut self.cell, &mut self.w);
            (lo, hi) = (lo.min(l), hi.max(h));
            self.start.push(self.cell.len() as u32);
        }
        (self.lo, self.hi) = (lo, hi);
    }

    /// `sum_c w_c cells[c]` over particle k's stencil, each component summed in stencil order.
    #[inline]
    pub(super) fn gather<const Q: usize>(&self, k: usize, cells: &[[f64; Q]]) -> [f64; Q] {
        let mut r = [0.0; Q];
        let (cs, ws) = self.of(k);
        for (&c, &w) in cs.iter().zip(ws) {
            let cv = &cells[c as usize];
            for q in 0..Q {
                r[q] += w * cv[q];
            }
        }
        r
    }

    /// Number of particles.
    pub(super) fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Particle k's cells and weights.
    #[inline]
    pub(super) fn of(&self, k: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[k] as usize, self.start[k + 1] as usize);
        (&self.cell[a..b], &self.w[a..b])
    }
}

impl PartialEq for Stencils {
    fn eq(&self, _: &Stencils) -> bool {
        true
    }
}

impl DemSolver {
    /// The kernel stencils of the current positions, computed if the cache is stale.
    pub(super) fn refresh_stencils(&mut self) {
        if !self.stencils_current() {
            hotbed_stages::time(Stage::KernelStencils, || self.compute_stencils());
        }
    }

    fn compute_stencils(&mut self) {
        let k = &self.kernel;
        let dx = k.grid.dx();
        let x = &self.particles.x;
        let st = &mut self.stencils;
        st.blocks
            .resize_with(x.len().div_ceil(BLOCK), StencilBlock::default);
        st.blocks
            .par_iter_mut()
            .zip(x.par_chunks(BLOCK))
            .for_each(|(blk, xb)| blk.fill(k, dx, xb));
        self.stencils.key = Some(self.stencil_key());
        // A window of a decomposed run holds the porosity that rank 0 mapped from all of them.
        self.stencils.porosity = match &self.window {
            Some(w) => w.porosity.clone(),
            None => self.mapped_porosity(),
        };
    }

    /// What the stencil cache must match: it is stale after a step or a list build.
    fn stencil_key(&self) -> (u64, u64, usize) {
        // Particles that never move keep their stencils (and porosity) from the first map.
        let steps = if self.all_fixed && self.skips.fixed_particles {
            0
        } else {
            self.steps
        };
        (steps, self.list.builds, self.particles.len())
    }

    pub(super) fn stencils_current(&self) -> bool {
        self.stencils.key == Some(self.stencil_key())
    }

    /// `sum_i w_ic v_i[k]` for every cell c and k: blocks of [`BLOCK`] particles in parallel,
    /// each summing its particles into its own span of cells (the particles are sorted in
    /// space, so a span is a few layers); the spans are then added in block order, so the sums
    /// are the same for any number of threads.
    /// The stencils of the global blocks `blocks` (of [`BLOCK`] particles from global index 0;
    /// this solver's particle k is global particle `offset + k`, `n` particles in all): a
    /// window of a decomposed run maps the blocks it owns as the whole state's map does.
    pub(super) fn global_blocks(
        &self,
        blocks: std::ops::Range<usize>,
        offset: usize,
        n: usize,
    ) -> Vec<StencilBlock> {
        let dx = self.kernel.grid.dx();
        blocks
            .into_par_iter()
            .map(|b| {
                let (a, e) = (b * BLOCK - offset, ((b + 1) * BLOCK).min(n) - offset);
                let mut blk = StencilBlock::default();
                blk.fill(&self.kernel, dx, &self.particles.x[a..e]);
                blk
            })
            .collect()
    }

    /// [`DemSolver::map_to_cells`]'s spans (first cell, sums) of the global blocks `b0..` with
    /// the stencils `blks` ([`DemSolver::global_blocks`]), flat (K sums per cell).
    pub(super) fn spans_of<const K: usize>(
        blks: &[StencilBlock],
        [b0, offset]: [usize; 2],
        v: impl Fn(usize) -> [f64; K] + Sync,
    ) -> Vec<(usize, Vec<f64>)> {
        blks.par_iter()
            .enumerate()
            .map(|(k, blk)| {
                let a = (b0 + k) * BLOCK - offset;
                let (lo, hi) = (blk.lo as usize, blk.hi as usize);
                if lo > hi {
                    return (0, Vec::new());
                }
                let mut acc = vec![[0.0; K]; hi - lo + 1];
                for k in 0..blk.start.len() - 1 {
                    let vi = v(a + k);
                    let (cs, ws) = blk.of(k);
                    for (&c, &w) in cs.iter().zip(ws) {
                        let s = &mut acc[c as usize - lo];
                        for q in 0..K {
                            s[q] += w * vi[q];
                        }
                    }
                }
                (lo, acc.into_iter().flatten().collect())
            })
            .collect()
    }

    pub(super) fn map_to_cells<const K: usize>(
        &self,
        v: impl Fn(usize) -> [f64; K] + Sync,
    ) -> [Vec<f64>; K] {
        let cells = self.kernel.grid.cells();
        let n = self.particles.len();
        let current = self.stencils_current();
        let spans: Vec<(usize, Vec<[f64; K]>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (a, e) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                // The cached stencils, or this block's made now (a stale cache, `porosity()`).
                let fresh;
                let blk = if current {
                    &self.stencils.blocks[b]
                } else {
                    let mut t = StencilBlock::default();
                    t.fill(&self.kernel, self.kernel.grid.dx(), &self.particles.x[a..e]);
                    fresh = t;
                    &fresh
                };
                let (lo, hi) = (blk.lo as usize, blk.hi as usize);
                if lo > hi {
                    return (0, Vec::new());
                }
                let mut acc = vec![[0.0; K]; hi - lo + 1];
                for (k, i) in (a..e).enumerate() {
                    let vi = v(i);
                    let (cs, ws) = blk.of(k);
                    for (&c, &w) in cs.iter().zip(ws) {
                        let s = &mut acc[c as usize - lo];
                        for q in 0..K {
                            s[q] += w * vi[q];
                        }
                    }
                }
                (lo, acc)
            })
            .collect();
        let mut out: [Vec<f64>; K] = std::array::from_fn(|_| vec![0.0; cells]);
        for (lo, acc) in &spans {
            for (j, s) in acc.iter().enumerate() {
                for k in 0..K {
                    out[k][lo + j] += s[k];
                }
            }
        }
        out
    }

    /// Porosity field of the current particles (true mapped value, not clamped).
    pub fn porosity(&self) -> Vec<f64> {
        if self.stencils_current() {
            self.stencils.porosity.clone()
        } else {
            self.mapped_porosity()
        }
    }

    fn mapped_porosity(&self) -> Vec<f64> {
        let vc = self.kernel.grid.cell_volume();
        let p = &self.particles;
        let [solid] = self.map_to_cells(|i| [p.volume(i)]);
        solid.iter().map(|s| 1.0 - s / vc).collect()
    }
}
