//! Neighbour search: cell binning with a Verlet skin, spatial sorting, and the contact list that
//! carries the tangential spring history.
//!
//! * Bins of size >= d_max + skin; a particle's candidates are the particles in the 27 bins
//!   around it. The list holds every pair closer than r_i + r_j + skin and every wall closer than
//!   r_i + skin; it is rebuilt when some particle moved more than skin/2 since the last build.
//! * At a rebuild the particles are re-sorted by bin (counting sort) for cache locality.
//! * **Half list by id**: particle i lists partner j only if id_i < id_j (walls always, keyed
//!   after all particles). Each entry stores its partner's *id* (`key`), and the entries of a
//!   particle are sorted by key, so the history of a pair is found again after any rebuild or
//!   re-sort by merging the particle's old and new sorted lists (no hash map, fully parallel).
//! * A reverse index (`rev`) lists, per particle, the entries in which it is the partner; the
//!   force gather reads it, so no two threads ever write the same force (deterministic, no atomics).

use super::particles::Particles;
use super::vec3::{norm2, sub, V3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Key of wall `w` (0..6: x_min, x_max, y_min, y_max, z_min, z_max); larger than every id.
pub const WALL_KEY0: u32 = u32::MAX - 6;

/// Force of one list entry on its particle i (last evaluation), both halves together so that the
/// reverse gather reads one 48-byte record per entry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairForce {
    /// Contact force on particle i \[N\] (its partner gets -f).
    pub f: V3,
    /// n x F_t \[N\]: the torque on i is r_i c and on j r_j c.
    pub c: V3,
}

/// The neighbour (contact) list as structure of arrays, one element per particle-partner pair:
/// the force loop streams `j` and `xi`, the gather reads `force` only.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NeighbourList {
    /// Entries of particle i: `start[i] .. start[i+1]`.
    pub start: Vec<u32>,
    /// Partner index in the current order (a wall: `WALL_KEY0 + w`).
    pub j: Vec<u32>,
    /// Partner id (a wall: `WALL_KEY0 + w`), the history key.
    pub key: Vec<u32>,
    /// Tangential spring xi \[m\] (zero while not in contact).
    pub xi: Vec<V3>,
    /// Contact force and torque factor on i (zero while not in contact).
    pub force: Vec<PairForce>,
    /// 0 only if the entry's `xi` and `force` are all +0 (it did not touch at the last force
    /// evaluation), else 1: the force loop clears an entry that stops touching only once.
    #[serde(default)]
    pub touch: Vec<u8>,
    /// Entries in which particle j is the partner: `rev[rev_start[j] .. rev_start[j+1]]`.
    pub rev_start: Vec<u32>,
    pub rev: Vec<u32>,
    /// Positions at the last build \[m\].
    pub x_ref: Vec<V3>,
    /// Number of builds so far.
    pub builds: u64,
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
}

/// Particles per parallel work item (fixed, so results never depend on the thread count).
pub const BLOCK: usize = 512;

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
            + self.force.capacity() * std::mem::size_of::<PairForce>()
            + self.touch.capacity()
            + self.rev_start.capacity() * 4
            + self.rev.capacity() * 4
            + self.x_ref.capacity() * 24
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
        let bin = g.d_max + g.skin;
        let nb: [usize; 3] = std::array::from_fn(|a| ((g.size[a] / bin).floor() as usize).max(1));
        let bs: V3 = std::array::from_fn(|a| g.size[a] / nb[a] as f64);
        let bin_of = |x: V3| -> [usize; 3] {
            std::array::from_fn(|a| ((x[a] / bs[a]).floor().max(0.0) as usize).min(nb[a] - 1))
        };
        let flat = |b: [usize; 3]| b[0] + nb[0] * (b[1] + nb[1] * b[2]);
        let bins: Vec<u32> = p.x.par_iter().map(|&x| flat(bin_of(x)) as u32).collect();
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

        let p: &Particles = p;
        // Per block: (partner, key, xi) of its entries and the entry count of each particle.
        type Cand = (u32, u32, V3);
        let blocks: Vec<(Vec<Cand>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|blk| {
                let mut out = Vec::new();
                let mut counts = Vec::with_capacity(BLOCK);
                let mut cand: Vec<Cand> = Vec::new();
                for i in blk * BLOCK..((blk + 1) * BLOCK).min(n) {
                    cand.clear();
                    let xi = p.x[i];
                    let ri = 0.5 * p.diameter[i];
                    let idi = p.id[i];
                    let b = bin_of(xi);
                    let lo: [usize; 3] = std::array::from_fn(|a| b[a].saturating_sub(1));
                    let hi: [usize; 3] = std::array::from_fn(|a| (b[a] + 1).min(nb[a] - 1));
                    for bz in lo[2]..=hi[2] {
                        for by in lo[1]..=hi[1] {
                            let row = nb[0] * (by + nb[1] * bz);
                            let s = bin_start[row + lo[0]] as usize;
                            let e = bin_start[row + hi[0] + 1] as usize;
                            for j in s..e {
                                if p.id[j] <= idi || (p.fixed[i] && p.fixed[j]) {
                                    continue;
                                }
                                let cut = ri + 0.5 * p.diameter[j] + g.skin;
                                if norm2(sub(p.x[j], xi)) < cut * cut {
                                    cand.push((j as u32, p.id[j], [0.0; 3]));
                                }
                            }
                        }
                    }
                    if !p.fixed[i] {
                        for a in 0..3 {
                            if xi[a] - ri < g.skin {
                                let w = WALL_KEY0 + 2 * a as u32;
                                cand.push((w, w, [0.0; 3]));
                            }
                            if g.size[a] - xi[a] - ri < g.skin {
                                let w = WALL_KEY0 + 2 * a as u32 + 1;
                                cand.push((w, w, [0.0; 3]));
                            }
                        }
                    }
                    cand.sort_unstable_by_key(|e| e.1);
                    // Merge with the particle's old (sorted) entries to keep the history.
                    let o = perm[i] as usize;
                    if o + 1 < old.start.len() {
                        let (o0, o1) = (old.start[o] as usize, old.start[o + 1] as usize);
                        let (okey, oxi) = (&old.key[o0..o1], &old.xi[o0..o1]);
                        let mut k = 0;
                        for c in cand.iter_mut() {
                            while k < okey.len() && okey[k] < c.1 {
                                k += 1;
                            }
                            if k < okey.len() && okey[k] == c.1 {
                                c.2 = oxi[k];
                            }
                        }
                    }
                    counts.push(cand.len() as u32);
                    out.extend_from_slice(&cand);
                }
                (out, counts)
            })
            .collect();

        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let total: usize = blocks.iter().map(|b| b.0.len()).sum();
        let mut js = Vec::with_capacity(total);
        let mut keys = Vec::with_capacity(total);
        let mut xis = Vec::with_capacity(total);
        for (e, c) in blocks {
            for k in c {
                start.push(start.last().unwrap() + k);
            }
            for (j, key, xi) in e {
                js.push(j);
                keys.push(key);
                xis.push(xi);
            }
        }
        // Reverse index, in entry order (deterministic).
        let mut rev_start = vec![0u32; n + 1];
        for &j in &js {
            if j < WALL_KEY0 {
                rev_start[j as usize + 1] += 1;
            }
        }
        for j in 0..n {
            rev_start[j + 1] += rev_start[j];
        }
        let mut fill = rev_start.clone();
        let mut rev = vec![0u32; rev_start[n] as usize];
        for (k, &j) in js.iter().enumerate() {
            if j < WALL_KEY0 {
                rev[fill[j as usize] as usize] = k as u32;
                fill[j as usize] += 1;
            }
        }
        *self = NeighbourList {
            start,
            force: vec![PairForce::default(); total],
            // Carried history (bits, so a -0 counts) must be cleared if no longer touching.
            touch: xis
                .iter()
                .map(|x| x.iter().any(|c| c.to_bits() != 0) as u8)
                .collect(),
            j: js,
            key: keys,
            xi: xis,
            rev_start,
            rev,
            x_ref: p.x.clone(),
            builds: old.builds + 1,
        };
        perm
    }
}
