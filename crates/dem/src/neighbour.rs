//! Neighbour search: cell binning with a Verlet skin, spatial sorting, and the contact list that
//! carries the tangential spring history.
//!
//! * Bins of size >= d_max + skin; a particle's candidates are the particles in the 27 bins
//!   around it. The list holds every pair closer than r_i + r_j + skin and every wall closer than
//!   r_i + skin; it is rebuilt when some particle moved more than skin/2 since the last build.
//! * At a rebuild the particles are re-sorted by bin (counting sort) for cache locality.
//! * **Half list by index**: particle i lists partner j only if i < j in the current order (walls
//!   always, after its particles). The force loop applies each pair force to both particles
//!   (Newton's third law), so nothing is gathered afterwards.
//! * Each entry keeps its partner's *id* (`key`) and the pair's tangential spring, so the history
//!   is found again after a rebuild: the pair's old entry sits with whichever of the two had the
//!   lower old index.
//! * **Chunks** for the parallel force pass: the particles are cut into `chunk_start` ranges no
//!   shorter than the largest index distance j - i of a pair, so every partner of a particle of
//!   chunk c lies in c or c + 1. The even chunks are evaluated together (each writes only its own
//!   and the next chunk's forces), then the odd ones. The chunks depend on the particles only, not
//!   on the thread count, and each chunk runs in a fixed order: the sums, and so the results, are
//!   the same for any number of threads.

use super::particles::Particles;
use super::vec3::{norm2, sub, V3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Key of wall `w` (0..6: x_min, x_max, y_min, y_max, z_min, z_max); larger than every id.
pub const WALL_KEY0: u32 = u32::MAX - 6;

/// The neighbour (contact) list as structure of arrays, one element per particle-partner pair.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NeighbourList {
    /// Entries of particle i: `start[i] .. start[i+1]`.
    pub start: Vec<u32>,
    /// Partner index in the current order, > i (a wall: `WALL_KEY0 + w`).
    pub j: Vec<u32>,
    /// Partner id (a wall: `WALL_KEY0 + w`), the history key.
    pub key: Vec<u32>,
    /// Tangential spring xi \[m\] (zero while not in contact).
    pub xi: Vec<V3>,
    /// 0 only if the entry's `xi` is all +0 (it did not touch at the last force evaluation),
    /// else 1: the force loop clears an entry that stops touching only once.
    pub touch: Vec<u8>,
    /// First particle of each force chunk, and n at the end (see the module notes).
    pub chunk_start: Vec<u32>,
    /// Positions at the last build \[m\].
    pub x_ref: Vec<V3>,
    /// Number of builds so far.
    pub builds: u64,
    /// Whether `chunk_start` was checked against the list (true after a build; a deserialized
    /// list is checked once before use).
    #[serde(skip)]
    pub checked: Checked,
}

/// A flag that takes no part in comparisons of lists.
#[derive(Clone, Copy, Debug, Default)]
pub struct Checked(pub bool);

impl PartialEq for Checked {
    fn eq(&self, _: &Checked) -> bool {
        true
    }
}

/// Geometry of the search.
#[derive(Clone, Copy, Debug)]
pub struct SearchBox {
    /// Box size \[m\].
    pub size: V3,
    /// Skin \[m\].
    pub skin: f64,
    /// Largest diameter \[m\].
    pub d_max: f64,
    /// Pairs of fixed particles and their walls are listed too (the full path, no skip).
    pub full_fixed: bool,
}

/// Particles per parallel work item outside the force pass (list build, gas interpolation,
/// kick-drift); fixed, so no result depends on the thread count.
pub const BLOCK: usize = 512;
/// Shortest force chunk \[particles\] (below this the two-colour split costs more than it gains).
pub const MIN_CHUNK: usize = 512;
/// Most bins of the search (two u32 arrays of this length per build). Scenes are refused
/// beyond it (`scene` checks the box against the diameter); a bed of far smaller particles
/// than its scene's, or a state from elsewhere, gets wider bins instead of an allocation that
/// cannot succeed: bins only need to be at least d_max + skin wide, so the same pairs are found.
pub use hotbed_model::scene::MAX_BINS;

/// Bins along each axis for bins at least `bin` wide, widened until at most [`MAX_BINS`].
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub(crate) fn bin_counts(size: V3, bin: f64) -> [usize; 3] {
    let count = |w: f64| -> [f64; 3] { std::array::from_fn(|a| (size[a] / w).floor().max(1.0)) };
    let mut w = bin;
    let mut c = count(w);
    // At most ~2100 doublings take any finite width past any finite box; NaN ends at 1 bin.
    let mut tries = 0;
    while !(c[0] * c[1] * c[2] <= MAX_BINS as f64) && tries < 2200 {
        w = if w > 0.0 && w.is_finite() {
            w * 2.0
        } else {
            f64::MAX
        };
        c = count(w);
        tries += 1;
    }
    std::array::from_fn(|a| {
        let n = c[a];
        if n.is_finite() && n >= 1.0 && n <= MAX_BINS as f64 {
            n as usize
        } else {
            1
        }
    })
}

/// The bins of a search: at least d_max + skin wide, counts along each axis, sorted with the
/// box's longest axis slowest (z where it ties: the order of every preset, whose beds are
/// tallest), so that runs of the sorted particles are slabs across the longest axis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bins {
    pub(crate) nb: [usize; 3],
    bs: V3,
    /// Axes from fastest to slowest in the sort.
    order: [usize; 3],
}

impl Bins {
    pub(crate) fn new(size: V3, bin: f64) -> Bins {
        let nb = bin_counts(size, bin);
        let longest = (0..3)
            .rev()
            .fold(2, |l, a| if size[a] > size[l] { a } else { l });
        let order = match longest {
            0 => [1, 2, 0],
            1 => [0, 2, 1],
            _ => [0, 1, 2],
        };
        Bins {
            nb,
            bs: std::array::from_fn(|a| size[a] / nb[a] as f64),
            order,
        }
    }

    /// The bin of centre `x` (outside the box: the nearest bin).
    #[inline]
    pub(crate) fn of(&self, x: V3) -> [usize; 3] {
        let (nb, bs) = (self.nb, self.bs);
        std::array::from_fn(|a| ((x[a] / bs[a]).floor().max(0.0) as usize).min(nb[a] - 1))
    }

    /// Bin index in sort order.
    #[inline]
    pub(crate) fn flat(&self, b: [usize; 3]) -> usize {
        let [f, m, s] = self.order;
        b[f] + self.nb[f] * (b[m] + self.nb[m] * b[s])
    }

    /// The 27 bins around bin `b` (clipped at the box) as runs of consecutive bin indices,
    /// (first, last) each, in increasing order.
    #[inline]
    pub(crate) fn rows(&self, b: [usize; 3]) -> impl Iterator<Item = (usize, usize)> + '_ {
        let [f, m, s] = self.order;
        let nb = self.nb;
        let lo = move |a: usize| b[a].saturating_sub(1);
        let hi = move |a: usize| (b[a] + 1).min(nb[a] - 1);
        (lo(s)..=hi(s)).flat_map(move |bs| {
            (lo(m)..=hi(m)).map(move |bm| {
                let mut c = b;
                (c[s], c[m], c[f]) = (bs, bm, lo(f));
                let first = self.flat(c);
                (first, first + hi(f) - lo(f))
            })
        })
    }

    /// How far apart in index two neighbouring bins lie at most (a layer of bins, a row and
    /// one).
    pub(crate) fn layer(&self) -> usize {
        let [f, m, _] = self.order;
        self.nb[f] * self.nb[m] + self.nb[f] + 1
    }
}

/// Particle `i`'s list entries (partner index, partner key, spring), as every rebuild makes
/// them (the threaded one and a decomposed run's, [`crate::solver`]): the particles j > i in
/// the 27 bins around i's, in increasing bin order, closer than r_i + r_j + skin (no pair of
/// fixed particles unless `full_fixed`), then the walls closer than r_i + skin. The particles
/// are sorted by bin; `bin_start(b)` is the first index in bin b or above, `old(k)` particle
/// k's index in the old order, and `old_xi(owner, key)` the old spring of the entry with
/// `key` of the old particle `owner` (the pair's lower old index). Returns the largest j - i.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
#[inline]
pub(crate) fn entries_of(
    i: usize,
    p: &Particles,
    bins: &Bins,
    g: &SearchBox,
    bin_start: impl Fn(usize) -> usize,
    old: impl Fn(usize) -> u64,
    old_xi: impl Fn(u64, u32) -> V3,
    out: &mut Vec<(u32, u32, V3)>,
) -> usize {
    let mut span = 0;
    let xi = p.x[i];
    let ri = 0.5 * p.diameter[i];
    let oi = old(i);
    // Bins in increasing sort order: the partners come out sorted by index.
    for (first, last) in bins.rows(bins.of(xi)) {
        let s = bin_start(first).max(i + 1);
        let e = bin_start(last + 1);
        for j in s..e {
            if p.fixed[i] && p.fixed[j] && !g.full_fixed {
                continue;
            }
            let cut = ri + 0.5 * p.diameter[j];
            let cut = cut + g.skin;
            if norm2(sub(p.x[j], xi)) < cut * cut {
                let oj = old(j);
                let h = if oi < oj {
                    old_xi(oi, p.id[j])
                } else {
                    old_xi(oj, p.id[i])
                };
                out.push((j as u32, p.id[j], h));
                span = span.max(j - i);
            }
        }
    }
    if !p.fixed[i] || g.full_fixed {
        for a in 0..3 {
            for (side, gap) in [(0, xi[a]), (1, g.size[a] - xi[a])] {
                if gap - ri < g.skin {
                    let w = WALL_KEY0 + 2 * a as u32 + side;
                    out.push((w, w, old_xi(oi, w)));
                }
            }
        }
    }
    span
}

impl NeighbourList {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.j.len()
    }
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }

    pub fn bytes(&self) -> usize {
        self.start.capacity() * 4
            + (self.j.capacity() + self.key.capacity()) * 4
            + self.xi.capacity() * 24
            + self.touch.capacity()
            + self.chunk_start.capacity() * 4
            + self.x_ref.capacity() * 24
    }

    /// Whether `chunk_start` holds valid chunks: increasing from 0 to n, every pair within a
    /// chunk or from one chunk into the next (a state from elsewhere is checked before use).
    pub fn chunks_valid(&self) -> bool {
        let cs = &self.chunk_start;
        let n = self.start.len().saturating_sub(1);
        if cs.len() < 2 || cs[0] != 0 || *cs.last().unwrap() as usize != n {
            return false;
        }
        if cs.windows(2).any(|c| c[0] >= c[1] && n > 0) {
            return false;
        }
        let m = cs.len() - 1;
        (0..m).all(|c| {
            let limit = cs[(c + 2).min(m)];
            let (e0, e1) = (self.start[cs[c] as usize], self.start[cs[c + 1] as usize]);
            self.j[e0 as usize..e1 as usize]
                .iter()
                .all(|&j| j >= WALL_KEY0 || j < limit)
        })
    }

    /// Number of force chunks.
    pub fn chunks(&self) -> usize {
        self.chunk_start.len().saturating_sub(1)
    }

    /// Whether some particle moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, p: &Particles, skin: f64) -> bool {
        if self.x_ref.len() != p.len() {
            return true;
        }
        let lim = 0.25 * skin * skin;
        p.x.par_iter()
            .zip(self.x_ref.par_iter())
            .with_min_len(4096)
            .any(|(a, b)| norm2(sub(*a, *b)) > lim)
    }

    /// Sort the particles by bin and rebuild the list, carrying the tangential history over.
    /// Returns the permutation applied (new index k was old index `perm[k]`).
    #[allow(clippy::needless_range_loop)]
    pub fn rebuild(&mut self, p: &mut Particles, g: &SearchBox) -> Vec<u32> {
        let n = p.len();
        let grid = Bins::new(g.size, g.d_max + g.skin);
        let nb = grid.nb;
        let bins: Vec<u32> =
            p.x.par_iter()
                .map(|&x| grid.flat(grid.of(x)) as u32)
                .collect();
        let nbins = nb[0] * nb[1] * nb[2];
        // Counting sort by bin (stable: equal bins keep their order, so it is deterministic).
        let mut bin_start = vec![0u32; nbins + 1];
        for &b in &bins {
            bin_start[b as usize + 1] += 1;
        }
        for b in 0..nbins {
            bin_start[b + 1] += bin_start[b];
        }
        let mut fill = bin_start.clone();
        let mut perm = vec![0u32; n];
        for (k, &b) in bins.iter().enumerate() {
            perm[fill[b as usize] as usize] = k as u32;
            fill[b as usize] += 1;
        }
        p.permute(&perm);
        let old = std::mem::take(self);
        let old_ok = old.start.len() == n + 1;
        // The old spring of the pair (owner's old index, partner key), if the old list had it.
        let old_xi = |owner: u64, key: u32| -> V3 {
            if !old_ok {
                return [0.0; 3];
            }
            let owner = owner as usize;
            let (o0, o1) = (old.start[owner] as usize, old.start[owner + 1] as usize);
            old.key[o0..o1]
                .iter()
                .position(|&k| k == key)
                .map_or([0.0; 3], |k| old.xi[o0 + k])
        };

        let p: &Particles = p;
        // Per block: (partner, key, xi) of its entries, the entry count of each particle and the
        // largest index distance of a pair.
        type Cand = (u32, u32, V3);
        let blocks: Vec<(Vec<Cand>, Vec<u32>, usize)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|blk| {
                let mut out = Vec::new();
                let mut counts = Vec::with_capacity(BLOCK);
                let mut span = 0;
                for i in blk * BLOCK..((blk + 1) * BLOCK).min(n) {
                    let before = out.len();
                    let reach = entries_of(
                        i,
                        p,
                        &grid,
                        g,
                        |b| bin_start[b] as usize,
                        |k| perm[k] as u64,
                        old_xi,
                        &mut out,
                    );
                    span = span.max(reach);
                    counts.push((out.len() - before) as u32);
                }
                (out, counts, span)
            })
            .collect();

        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let total: usize = blocks.iter().map(|b| b.0.len()).sum();
        let span = blocks.iter().map(|b| b.2).max().unwrap_or(0);
        let mut js = Vec::with_capacity(total);
        let mut keys = Vec::with_capacity(total);
        let mut xis = Vec::with_capacity(total);
        for (e, c, _) in blocks {
            for k in c {
                start.push(start.last().unwrap() + k);
            }
            for (j, key, xi) in e {
                js.push(j);
                keys.push(key);
                xis.push(xi);
            }
        }
        *self = NeighbourList {
            start,
            // Carried history (bits, so a -0 counts) must be cleared if no longer touching.
            touch: xis
                .iter()
                .map(|x| x.iter().any(|c| c.to_bits() != 0) as u8)
                .collect(),
            j: js,
            key: keys,
            xi: xis,
            chunk_start: chunk_starts(n, span),
            x_ref: p.x.clone(),
            builds: old.builds + 1,
            checked: Checked(true),
        };
        perm
    }
}

/// Chunk starts for `n` particles whose pairs span at most `span` indices: m equal chunks, each
/// longer than `span` and than [`MIN_CHUNK`], m a multiple of 4 where possible so that each
/// colour has an even number of chunks (two threads share it evenly).
pub fn chunk_starts(n: usize, span: usize) -> Vec<u32> {
    let most = n / (span + 1).max(MIN_CHUNK);
    let m = match most {
        0 | 1 => 1,
        2 | 3 => 2,
        _ => most - most % 4,
    };
    (0..=m).map(|c| (c * n / m) as u32).collect()
}
