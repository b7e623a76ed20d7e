//! The neighbour-list rebuild of a decomposed run, on every rank at once, with the threaded
//! rebuild's result ([`crate::neighbour::NeighbourList::rebuild`]): the same counting sort by
//! bin, the same list in the same order, the same springs carried over, the same chunks.
//!
//! 1. Each rank bins its own particles; the ranks tell each other how many of theirs lie below
//!    and in every bin of the others' bin ranges, from which each finds its particles' new
//!    indices (the stable sort: by bin, then by old index).
//! 2. Each rank gets the particles of the other ranks in the bins around its own (a layer of
//!    bins) and finds the longest index distance of a pair: the new chunks.
//! 3. Every particle goes, with its state and its old list entries (partner ids and springs),
//!    to the ranks whose new window holds it; each rank builds the list of its window.
//!
//! No rank holds more than its window and a layer of bins around it.

use super::window::{partition_by_work, Part};
use super::DemSolver;
use crate::drag::FrozenDrag;
use crate::neighbour::{chunk_starts, entries_of, Bins, Checked, NeighbourList, SearchBox};
use crate::particles::Particles;
use crate::vec3::{norm2, sub, V3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// One particle on its way to its new window.
#[derive(Clone, Serialize, Deserialize)]
struct Record {
    /// New and old global index.
    new: u64,
    old: u64,
    id: u32,
    /// x, v, w, force, torque.
    vectors: [V3; 5],
    /// temperature, diameter, density, mass, 1/m, 1/I.
    scalars: [f64; 6],
    fixed: bool,
    /// (u, pressure force, drag factors, rho, eps) at the particle, if the step has gas.
    gas: Option<(V3, V3, FrozenDrag, f64, f64)>,
    heat_rate: Option<f64>,
    /// The old list entries (partner key, spring).
    entries: Vec<(u32, V3)>,
}

/// What a rank tells another of its particles' bins: how many lie below the other's bin
/// range, and how many in each bin of it.
type Counts = (u64, Vec<(u32, u32)>);

/// A particle another rank holds near this rank's bins: (new index, bin, x, d, fixed).
type Halo = (u64, u32, V3, f64, bool);

impl DemSolver {
    /// The collective rebuild (see the module notes): afterwards every rank holds its new
    /// window.
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn distributed_rebuild(&mut self) {
        let ctx = self.window.as_ref().expect("a window");
        let me = ctx.me();
        let ranks = ctx.parts.len();
        let part = ctx.part().clone();
        let n = ctx.parts.last().map_or(0, |p| p.own.end);
        let own = self.local().owned;
        let p = &self.particles;
        let (size, skin) = (self.params.size, self.params.skin);
        let full_fixed = !self.skips.fixed_particles;

        // The bins: d_max over all particles (a max, in any order).
        let d_own = p.diameter[own.clone()].iter().cloned().fold(0.0, f64::max);
        let d_max = ctx
            .all_gather(&ctx.traffic.rebuilds, d_own.to_le_bytes().to_vec())
            .iter()
            .map(|b| f64::from_le_bytes(b[..8].try_into().expect("8 bytes")))
            .fold(0.0, f64::max);
        let grid = Bins::new(size, d_max + skin);
        let bin_of = |x: V3| grid.of(x);
        let flat = |b: [usize; 3]| grid.flat(b) as u32;

        // 1. New indices. Own particles in (bin, old index) order.
        let bins: Vec<u32> = own.clone().map(|i| flat(bin_of(p.x[i]))).collect();
        let mut order: Vec<usize> = (0..bins.len()).collect();
        order.sort_by_key(|&k| bins[k]);
        let sorted: Vec<u32> = order.iter().map(|&k| bins[k]).collect();
        let range = (
            sorted.first().copied().unwrap_or(u32::MAX),
            sorted.last().copied().unwrap_or(0),
        );
        let ranges: Vec<(u32, u32)> = ctx
            .all_gather(
                &ctx.traffic.rebuilds,
                bincode::serialize(&range).expect("serializes"),
            )
            .iter()
            .map(|b| bincode::deserialize(b).expect("a bin range decodes"))
            .collect();
        let to: Vec<Vec<u8>> = ranges
            .iter()
            .map(|&(lo, hi)| {
                let below = sorted.partition_point(|&b| b < lo) as u64;
                let mut hist: Vec<(u32, u32)> = Vec::new();
                if lo <= hi {
                    let (a, e) = (
                        sorted.partition_point(|&b| b < lo),
                        sorted.partition_point(|&b| b <= hi),
                    );
                    for &b in &sorted[a..e] {
                        match hist.last_mut() {
                            Some((hb, c)) if *hb == b => *c += 1,
                            _ => hist.push((b, 1)),
                        }
                    }
                }
                bincode::serialize(&(below, hist)).expect("serializes")
            })
            .collect();
        let got = ctx.all_to_all(&ctx.traffic.rebuilds, to);
        let counts: Vec<Counts> = got
            .iter()
            .map(|b| bincode::deserialize(b).expect("bin counts decode"))
            .collect();
        let mut new_of = vec![0u64; bins.len()];
        if range.0 <= range.1 {
            let (b0, len) = (range.0 as usize, (range.1 - range.0) as usize + 1);
            let below: u64 = counts.iter().map(|c| c.0).sum();
            let mut all = vec![0u64; len];
            let mut lower = vec![0u64; len];
            for (s, (_, hist)) in counts.iter().enumerate() {
                for &(b, c) in hist {
                    all[b as usize - b0] += c as u64;
                    if s < me {
                        lower[b as usize - b0] += c as u64;
                    }
                }
            }
            let mut start = below;
            let mut next = vec![0u64; len];
            for k in 0..len {
                next[k] = start + lower[k];
                start += all[k];
            }
            for &k in &order {
                let b = bins[k] as usize - b0;
                new_of[k] = next[b];
                next[b] += 1;
            }
        }

        // 2. The longest pair: the particles of the others within a layer of bins.
        let layer = grid.layer() as u32;
        let to: Vec<Vec<u8>> = ranges
            .iter()
            .enumerate()
            .map(|(s, &(lo, hi))| {
                if s == me || lo > hi {
                    return Vec::new();
                }
                let (lo, hi) = (lo.saturating_sub(layer), hi.saturating_add(layer));
                let halo: Vec<Halo> = (0..bins.len())
                    .filter(|&k| bins[k] >= lo && bins[k] <= hi)
                    .map(|k| {
                        let i = own.start + k;
                        (new_of[k], bins[k], p.x[i], p.diameter[i], p.fixed[i])
                    })
                    .collect();
                bincode::serialize(&halo).expect("serializes")
            })
            .collect();
        let got = ctx.all_to_all(&ctx.traffic.rebuilds, to);
        let mut near: Vec<Halo> = (0..bins.len())
            .map(|k| {
                let i = own.start + k;
                (new_of[k], bins[k], p.x[i], p.diameter[i], p.fixed[i])
            })
            .collect();
        for b in got.iter().filter(|b| !b.is_empty()) {
            near.extend(bincode::deserialize::<Vec<Halo>>(b).expect("a halo decodes"));
        }
        near.sort_by_key(|h| (h.1, h.0));
        let near_index = BinStarts::new(near.iter().map(|h| h.1 as usize));
        let near_start = |b: u32| near_index.start(b as usize);
        let mut span = 0u64;
        // The new list's entries of each own particle (its work in the force pass).
        let mut entries = vec![0u64; bins.len()];
        for k in 0..bins.len() {
            let i = own.start + k;
            let (xi, ri, ni) = (p.x[i], 0.5 * p.diameter[i], new_of[k]);
            for (first, last) in grid.rows(bin_of(xi)) {
                let (s, e) = (near_start(first as u32), near_start(last as u32 + 1));
                for h in &near[s..e] {
                    if h.0 <= ni || (p.fixed[i] && h.4 && !full_fixed) {
                        continue;
                    }
                    let cut = ri + 0.5 * h.3 + skin;
                    if norm2(sub(h.2, xi)) < cut * cut {
                        span = span.max(h.0 - ni);
                        entries[k] += 1;
                    }
                }
            }
            if !p.fixed[i] || full_fixed {
                entries[k] += (0..3)
                    .flat_map(|a| [xi[a], size[a] - xi[a]])
                    .filter(|gap| gap - ri < skin)
                    .count() as u64;
            }
        }
        let span = ctx
            .all_gather(&ctx.traffic.rebuilds, span.to_le_bytes().to_vec())
            .iter()
            .map(|b| u64::from_le_bytes(b[..8].try_into().expect("8 bytes")))
            .max()
            .unwrap_or(0);
        let cs = chunk_starts(n, span as usize);
        // Cut by work: each chunk's entries and particles, summed over the ranks.
        let m = cs.len() - 1;
        let mut work = vec![0u64; m];
        for (k, &ni) in new_of.iter().enumerate() {
            let c = cs.partition_point(|&s| s as u64 <= ni) - 1;
            work[c] += entries[k] + 1;
        }
        let mut total = vec![0u64; m];
        for b in ctx.all_gather(
            &ctx.traffic.rebuilds,
            bincode::serialize(&work).expect("serializes"),
        ) {
            let w: Vec<u64> = bincode::deserialize(&b).expect("chunk work decodes");
            for (t, w) in total.iter_mut().zip(w) {
                *t += w;
            }
        }
        let parts = partition_by_work(&cs, ranks, &total);

        // 3. Every particle to the windows that hold it, with its old entries.
        let l = &self.list;
        let with_gas = !self.gas.u.is_empty();
        let with_rates = self.heat_rate.len() == self.len();
        let mut to = vec![Vec::<Record>::new(); ranks];
        for (k, &new) in new_of.iter().enumerate() {
            let i = own.start + k;
            let (e0, e1) = (l.start[i] as usize, l.start[i + 1] as usize);
            let g = &self.gas;
            let r = Record {
                new,
                old: (part.lo + i) as u64,
                id: p.id[i],
                vectors: [p.x[i], p.v[i], p.w[i], p.force[i], p.torque[i]],
                scalars: [
                    p.temperature[i],
                    p.diameter[i],
                    p.density[i],
                    p.mass[i],
                    p.inv_mass[i],
                    p.inv_inertia[i],
                ],
                fixed: p.fixed[i],
                gas: with_gas.then(|| (g.u[i], g.pressure_force[i], g.drag[i], g.rho[i], g.eps[i])),
                heat_rate: with_rates.then(|| self.heat_rate[i]),
                entries: l.key[e0..e1]
                    .iter()
                    .zip(&l.xi[e0..e1])
                    .map(|(&k, &x)| (k, x))
                    .collect(),
            };
            let holders: Vec<usize> = (0..ranks)
                .filter(|&s| (parts[s].lo as u64) <= new && new < parts[s].hi as u64)
                .collect();
            for &s in &holders {
                to[s].push(r.clone());
            }
        }
        // Most particles stay on their rank: those are not serialized.
        let mut recs = std::mem::take(&mut to[me]);
        let to: Vec<Vec<u8>> = to
            .iter()
            .map(|v| {
                if v.is_empty() {
                    Vec::new()
                } else {
                    bincode::serialize(v).expect("serializes")
                }
            })
            .collect();
        let got = ctx.all_to_all(&ctx.traffic.rebuilds, to);
        for (s, b) in got.iter().enumerate() {
            if s != me && !b.is_empty() {
                recs.extend(bincode::deserialize::<Vec<Record>>(b).expect("records decode"));
            }
        }
        recs.sort_by_key(|r| r.new);
        let mine = &parts[me];
        assert_eq!(
            recs.len(),
            mine.hi - mine.lo,
            "rank {me}: the new window {}..{} did not arrive whole",
            mine.lo,
            mine.hi
        );
        let g = SearchBox {
            size,
            skin,
            d_max,
            full_fixed,
        };
        *self = self.window_from(recs, mine, &parts, &cs, &grid, &g);
    }

    /// The new window `part` from its particles' records (new index order): its list built as
    /// the threaded rebuild builds it, springs from the old entries.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    fn window_from(
        &mut self,
        recs: Vec<Record>,
        part: &Part,
        parts: &[Part],
        cs: &[u32],
        grid: &Bins,
        g: &SearchBox,
    ) -> DemSolver {
        let m = recs.len();
        let mut p = Particles::default();
        let with_gas = recs.iter().any(|r| r.gas.is_some());
        let with_rates = recs.iter().all(|r| r.heat_rate.is_some()) && m > 0;
        let mut gas = super::GasAtParticles::default();
        let mut heat_rate = Vec::new();
        for r in &recs {
            let [x, v, w, f, t] = r.vectors;
            let [temp, d, rho, mass, im, ii] = r.scalars;
            p.id.push(r.id);
            p.x.push(x);
            p.v.push(v);
            p.w.push(w);
            p.temperature.push(temp);
            p.diameter.push(d);
            p.density.push(rho);
            p.fixed.push(r.fixed);
            p.mass.push(mass);
            p.inv_mass.push(im);
            p.inv_inertia.push(ii);
            p.force.push(f);
            p.torque.push(t);
            if let (true, Some((u, pf, dr, rh, e))) = (with_gas, r.gas) {
                gas.u.push(u);
                gas.pressure_force.push(pf);
                gas.drag.push(dr);
                gas.rho.push(rh);
                gas.eps.push(e);
            }
            if with_rates {
                heat_rate.push(r.heat_rate.unwrap_or(0.0));
            }
        }
        let bins: Vec<usize> = p.x.iter().map(|&x| grid.flat(grid.of(x))).collect();
        let index = BinStarts::new(bins.iter().copied());
        let bin_start = |b: usize| index.start(b);
        let by_old: HashMap<u64, usize> =
            recs.iter().enumerate().map(|(k, r)| (r.old, k)).collect();
        let old_xi = |owner: u64, key: u32| -> V3 {
            by_old
                .get(&owner)
                .and_then(|&k| recs[k].entries.iter().find(|e| e.0 == key))
                .map_or([0.0; 3], |e| e.1)
        };
        // The left ghost chunk and the own ones are listed (the right ghost's job runs on the
        // next rank), as the threaded rebuild lists them.
        let listed = part.own.end - part.lo;
        let mut start = Vec::with_capacity(m + 1);
        start.push(0u32);
        let mut out = Vec::new();
        for i in 0..listed {
            entries_of(i, &p, grid, g, bin_start, |k| recs[k].old, old_xi, &mut out);
            start.push(out.len() as u32);
        }
        start.resize(m + 1, out.len() as u32);
        let js: Vec<u32> = out.iter().map(|e| e.0).collect();
        let keys: Vec<u32> = out.iter().map(|e| e.1).collect();
        let xis: Vec<V3> = out.iter().map(|e| e.2).collect();
        let c1 = if part.chunks.is_empty() {
            part.first_chunk
        } else {
            (part.chunks.end + 1).min(cs.len() - 1)
        };
        let list = NeighbourList {
            start,
            touch: xis
                .iter()
                .map(|x: &V3| x.iter().any(|c| c.to_bits() != 0) as u8)
                .collect(),
            j: js,
            key: keys,
            xi: xis,
            chunk_start: cs[part.first_chunk..=c1]
                .iter()
                .map(|&c| c - part.lo as u32)
                .collect(),
            x_ref: p.x.clone(),
            builds: self.list.builds + 1,
            checked: Checked(true),
        };
        let mut ctx = self.window.take().expect("a window");
        ctx.parts = parts.to_vec();
        ctx.chunk_walls = vec![[[0.0; 3]; 6]; ctx.part().chunks.len()];
        ctx.restructured = true;
        ctx.chunk_start = cs.to_vec();
        let mut w = self.empty_like();
        w.particles = p;
        w.list = list;
        w.gas = gas;
        w.heat_rate = heat_rate;
        w.moved = None;
        (w.time, w.steps) = (self.time, self.steps);
        (w.heat_rate_valid, w.forces_valid) = (self.heat_rate_valid, self.forces_valid);
        (w.drifted, w.max_overlap_ratio) = (self.drifted, self.max_overlap_ratio);
        w.wall_force = self.wall_force;
        w.all_fixed = self.all_fixed;
        w.window = Some(ctx);
        w
    }
}

/// For particles sorted by bin: the first one in bin b or above, for every b (a table over
/// the bins they span, not a search).
struct BinStarts {
    b0: usize,
    table: Vec<usize>,
    len: usize,
}

impl BinStarts {
    fn new(sorted: impl Iterator<Item = usize> + Clone) -> BinStarts {
        let len = sorted.clone().count();
        let b0 = sorted.clone().next().unwrap_or(0);
        let last = sorted.clone().last();
        let mut table = vec![0usize; last.map_or(0, |b| b + 2 - b0)];
        let mut it = sorted.peekable();
        let mut k = 0;
        for (b, t) in table.iter_mut().enumerate() {
            while it.next_if(|&c| c < b0 + b).is_some() {
                k += 1;
            }
            *t = k;
        }
        BinStarts { b0, table, len }
    }

    fn start(&self, b: usize) -> usize {
        if b < self.b0 {
            0
        } else {
            self.table.get(b - self.b0).copied().unwrap_or(self.len)
        }
    }
}
