//! One rank's window of a decomposed DEM ([`crate::cluster`]): how the particles are cut
//! ([`Part`]), a window cut from the whole state and put back into it, and the collectives of
//! a DEM step (the pass reduction, the ghost exchange, the rebuild on rank 0).

use super::DemSolver;
use crate::batch::ContactPath;
use crate::comm::{sent, Comm, Traffic};
use crate::coupling::{DemFields, GasFields};
use crate::isa::ForceIsa;
use crate::neighbour::BLOCK;
use crate::neighbour::{Checked, NeighbourList, WALL_KEY0};
use crate::vec3::{add, V3};
use hotbed_model::scene::Skips;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::sync::Arc;
use std::time::Instant;

/// One rank's share of the particles (global indices of the sorted order): it owns the
/// particles of chunks `chunks` and holds `lo..hi`, one more chunk on each side as ghosts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    pub lo: usize,
    pub hi: usize,
    pub own: Range<usize>,
    /// Owned chunks (global).
    pub chunks: Range<usize>,
    /// First chunk of the window (global).
    pub first_chunk: usize,
}

/// The ranks' parts for the chunks `cs` (starts, n at the end): rank r owns chunks
/// m r / N .. m (r + 1) / N, so the ranks hold equal numbers of particles to within a chunk.
pub fn partition(cs: &[u32], ranks: usize) -> Vec<Part> {
    let m = cs.len() - 1;
    parts_at(cs, &(0..=ranks).map(|r| m * r / ranks).collect::<Vec<_>>())
}

/// The ranks' parts for the chunks `cs` with `work` per chunk (list entries and particles):
/// contiguous runs of chunks with the busiest rank's work as small as a greedy cut makes it,
/// a rank's work counting the ghost chunk whose contact job it repeats (the chunk before its
/// first). Which rank owns which chunks changes no sum (the chunks fix them), so any cut gives
/// the same bits.
pub fn partition_by_work(cs: &[u32], ranks: usize, work: &[u64]) -> Vec<Part> {
    let m = cs.len() - 1;
    let w = |c: usize| work.get(c).copied().unwrap_or(1) as u128;
    // Ranks a..: the cuts if no rank may pass `limit`, each keeping a chunk for every rank
    // after it while there are chunks enough; None if the chunks do not fit.
    let cut = |limit: u128| -> Option<Vec<usize>> {
        let mut cuts = vec![0usize; ranks + 1];
        let mut a = 0;
        for r in 0..ranks {
            let keep = (ranks - r - 1).min(m - a);
            let mut b = a;
            let mut load = if a > 0 { w(a - 1) } else { 0 };
            while b < m - keep && (b == a || load + w(b) <= limit) {
                load += w(b);
                b += 1;
            }
            cuts[r + 1] = b;
            a = b;
        }
        (a == m).then_some(cuts)
    };
    let total: u128 = (0..m).map(w).sum();
    let (mut lo, mut hi) = (0u128, 2 * total + 1);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if cut(mid).is_some() {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let cuts = cut(lo).unwrap_or_else(|| (0..=ranks).map(|r| m * r / ranks).collect());
    parts_at(cs, &cuts)
}

/// The work of each chunk of a list: its entries and its particles.
pub fn chunk_work(list: &NeighbourList) -> Vec<u64> {
    let cs = &list.chunk_start;
    cs.windows(2)
        .map(|c| {
            let (a, b) = (c[0] as usize, c[1] as usize);
            (list.start[b] - list.start[a]) as u64 + (b - a) as u64
        })
        .collect()
}

/// Parts with rank r owning chunks `cuts[r]..cuts[r + 1]`.
fn parts_at(cs: &[u32], cuts: &[usize]) -> Vec<Part> {
    let m = cs.len() - 1;
    let at = |c: usize| cs[c] as usize;
    cuts.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            if a == b {
                return Part {
                    lo: at(a),
                    hi: at(a),
                    own: at(a)..at(a),
                    chunks: a..a,
                    first_chunk: a,
                };
            }
            let (c0, c1) = (a.saturating_sub(1), (b + 1).min(m));
            Part {
                lo: at(c0),
                hi: at(c1),
                own: at(a)..at(b),
                chunks: a..b,
                first_chunk: c0,
            }
        })
        .collect()
}

/// What a window knows of the decomposition (not part of any saved state).
pub(crate) struct WindowCtx {
    pub(crate) comm: Arc<dyn Comm>,
    pub(crate) traffic: Arc<Traffic>,
    pub(crate) parts: Vec<Part>,
    /// The global porosity field at the current positions (mapped on rank 0).
    pub(crate) porosity: Vec<f64>,
    /// Wall forces of the owned chunks at the last force pass, in chunk order.
    pub(crate) chunk_walls: Vec<[V3; 6]>,
    /// Rank 0: the whole state between collections (for the rebuilds).
    pub(crate) mirror: Option<Box<DemSolver>>,
    /// The own particles' heat rates of the last [`DemSolver::window_coupling`] (for the
    /// collection).
    pub(crate) new_rates: Vec<f64>,
    /// Rank 0: the coupling fields of the last [`DemSolver::window_coupling`] (step, gas,
    /// fields).
    pub(crate) fields: Option<(f64, GasFields, DemFields)>,
    /// Whether the ranks rebuilt the list since the windows were handed out or collected
    /// whole: rank 0's whole state then needs everything, not only what steps change.
    pub(crate) restructured: bool,
    /// The chunk starts of the whole state (n at the end) at the last rebuild.
    pub(crate) chunk_start: Vec<u32>,
    /// Rank 0: why it was asked to stop, polled before the current DEM step; it goes to the
    /// other ranks with the step's reductions.
    pub(crate) stop_asked: Option<String>,
    /// Whether a rank asked to stop, as the last reduction found.
    pub(crate) stop_seen: std::sync::atomic::AtomicBool,
}

impl Clone for WindowCtx {
    fn clone(&self) -> Self {
        WindowCtx {
            comm: self.comm.clone(),
            traffic: self.traffic.clone(),
            parts: self.parts.clone(),
            porosity: self.porosity.clone(),
            chunk_walls: self.chunk_walls.clone(),
            mirror: None,
            new_rates: Vec::new(),
            fields: None,
            restructured: self.restructured,
            chunk_start: self.chunk_start.clone(),
            stop_asked: None,
            stop_seen: Default::default(),
        }
    }
}

impl std::fmt::Debug for WindowCtx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "WindowCtx(rank {} of {})", self.me(), self.parts.len())
    }
}

impl WindowCtx {
    /// A window's place on `comm` (its parts come with the windows handed out).
    pub(crate) fn new(
        comm: Arc<dyn Comm>,
        traffic: Arc<Traffic>,
        porosity: Vec<f64>,
        mirror: Option<Box<DemSolver>>,
    ) -> Box<WindowCtx> {
        Box::new(WindowCtx {
            comm,
            traffic,
            parts: Vec::new(),
            porosity,
            chunk_walls: Vec::new(),
            mirror,
            new_rates: Vec::new(),
            fields: None,
            restructured: false,
            chunk_start: Vec::new(),
            stop_asked: None,
            stop_seen: Default::default(),
        })
    }

    pub(crate) fn me(&self) -> usize {
        self.comm.rank()
    }
    pub(crate) fn part(&self) -> &Part {
        &self.parts[self.me()]
    }

    /// A collective with its time and the bytes it sent counted.
    fn timed<R>(&self, f: impl FnOnce() -> R) -> R {
        let t = Instant::now();
        let r = f();
        self.traffic.add(
            &self.traffic.wait_ns,
            t.elapsed().as_nanos().min(usize::MAX as u128) as usize,
        );
        r
    }

    pub(crate) fn all_gather(
        &self,
        what: &std::sync::atomic::AtomicU64,
        b: Vec<u8>,
    ) -> Vec<Vec<u8>> {
        self.traffic
            .add(what, b.len() * (self.parts.len().saturating_sub(1)));
        self.timed(|| self.comm.all_gather(b))
    }

    pub(crate) fn all_to_all(
        &self,
        what: &std::sync::atomic::AtomicU64,
        to: Vec<Vec<u8>>,
    ) -> Vec<Vec<u8>> {
        self.traffic.add(what, sent(self.me(), &to));
        self.timed(|| self.comm.all_to_all(to))
    }

    pub(crate) fn broadcast(&self, what: &std::sync::atomic::AtomicU64, b: Vec<u8>) -> Vec<u8> {
        if self.me() == 0 {
            self.traffic
                .add(what, b.len() * (self.parts.len().saturating_sub(1)));
        }
        self.timed(|| self.comm.broadcast(0, b))
    }
}

/// The window's particle ranges in local indices.
#[derive(Clone, Debug)]
pub(crate) struct Local {
    pub(crate) owned: Range<usize>,
    /// Global chunk index of local chunk 0, mod 2 (the colour of a local chunk c is
    /// (c + parity) mod 2).
    pub(crate) parity: usize,
    /// Local chunks whose contact jobs run here (the ghost chunk before the owned ones, and
    /// those).
    pub(crate) jobs: Range<usize>,
    /// Local chunks owned.
    pub(crate) owned_chunks: Range<usize>,
}

impl Part {
    pub(crate) fn local(&self) -> Local {
        let lo = self.lo;
        let jobs0 = self.chunks.start.saturating_sub(1).max(self.first_chunk) - self.first_chunk;
        Local {
            owned: self.own.start - lo..self.own.end - lo,
            parity: self.first_chunk % 2,
            jobs: if self.chunks.is_empty() {
                0..0
            } else {
                jobs0..self.chunks.end - self.first_chunk
            },
            owned_chunks: self.chunks.start - self.first_chunk..self.chunks.end - self.first_chunk,
        }
    }
}

/// What changes in one rank's owned particles while they step (the rest, ids, sizes, list
/// partners and reference positions, changes only at a rebuild, which rank 0 does itself).
#[derive(Serialize, Deserialize)]
struct Collected {
    /// Global index of the first owned particle.
    lo: usize,
    x: Vec<V3>,
    v: Vec<V3>,
    w: Vec<V3>,
    temperature: Vec<f64>,
    force: Vec<V3>,
    torque: Vec<V3>,
    /// Springs and touch flags of the owned particles' entries.
    xi: Vec<V3>,
    touch: Vec<u8>,
    gas: super::GasAtParticles,
    /// Heat rates of the coupling fields mapped at the end of the step (empty: none).
    rates: Vec<f64>,
    /// After a rebuild on the ranks: what else rank 0 needs.
    whole: Option<Whole>,
}

/// The own particles' fixed quantities and list structure (after a rebuild on the ranks).
#[derive(Serialize, Deserialize)]
struct Whole {
    id: Vec<u32>,
    /// diameter, density, mass, 1/m, 1/I.
    scalars: [Vec<f64>; 5],
    fixed: Vec<bool>,
    /// Entries per own particle, partners in global indices, keys.
    counts: Vec<u32>,
    j: Vec<u32>,
    key: Vec<u32>,
    x_ref: Vec<V3>,
    /// The list's build count and the whole chunk starts (rank 0's are used).
    builds: u64,
    chunk_start: Vec<u32>,
}

/// What rank 0 keeps of rank 0's window scalars when it collects (the others' are equal).
#[derive(Serialize, Deserialize)]
struct Scalars {
    time: f64,
    steps: u64,
    heat_rate_valid: bool,
    forces_valid: bool,
    moved: Option<bool>,
    drifted: bool,
    max_overlap_ratio: f64,
}

impl DemSolver {
    /// The window of `part` cut from this (whole) state: particles `lo..hi` with their list
    /// entries (the right ghost chunk without its own, whose job runs on the next rank), the
    /// gas at them and their heat rates.
    pub(crate) fn cut_window(&self, part: &Part) -> DemSolver {
        let (lo, hi) = (part.lo, part.hi);
        let l = &self.list;
        let e0 = l.start.get(lo).copied().unwrap_or(0) as usize;
        let e1 = l.start.get(part.own.end).copied().unwrap_or(0) as usize;
        let mut start: Vec<u32> = (lo..=part.own.end)
            .map(|i| l.start[i] - e0 as u32)
            .collect();
        start.resize(hi - lo + 1, (e1 - e0) as u32);
        let j = l.j[e0..e1]
            .iter()
            .map(|&j| if j >= WALL_KEY0 { j } else { j - lo as u32 })
            .collect();
        let cs = &l.chunk_start;
        let c1 = if part.chunks.is_empty() {
            part.first_chunk
        } else {
            (part.chunks.end + 1).min(cs.len() - 1)
        };
        let chunk_start = cs[part.first_chunk..=c1]
            .iter()
            .map(|&c| c - lo as u32)
            .collect();
        let heat_rate = if self.heat_rate.len() == self.len() {
            self.heat_rate[lo..hi].to_vec()
        } else {
            Vec::new()
        };
        let x_ref = if l.x_ref.len() == self.len() {
            l.x_ref[lo..hi].to_vec()
        } else {
            Vec::new()
        };
        DemSolver {
            params: self.params.clone(),
            particles: self.particles.slice(lo..hi),
            list: NeighbourList {
                start,
                j,
                key: l.key[e0..e1].to_vec(),
                xi: l.xi[e0..e1].to_vec(),
                touch: l.touch.get(e0..e1).map(|t| t.to_vec()).unwrap_or_default(),
                chunk_start,
                x_ref,
                builds: l.builds,
                checked: Checked(true),
            },
            kernel: self.kernel.clone(),
            time: self.time,
            steps: self.steps,
            gas: self.gas.slice(lo..hi),
            heat_rate,
            heat_rate_valid: self.heat_rate_valid,
            forces_valid: self.forces_valid,
            moved: self.moved,
            stencils: Default::default(),
            drifted: self.drifted,
            max_overlap_ratio: self.max_overlap_ratio,
            wall_force: self.wall_force,
            warnings: Vec::new(),
            all_fixed: self.all_fixed,
            contact_path: self.contact_path,
            force_isa: self.force_isa,
            skips: self.skips,
            window: None,
            sync: Default::default(),
            precomputed: Default::default(),
        }
    }

    /// The own particles' changing state; heat rates those of the last coupling fields if
    /// `new_rates`, else the ones in use.
    fn collected(&self, new_rates: bool) -> Collected {
        let own = self.local().owned;
        let l = &self.list;
        let (e0, e1) = (l.start[own.start] as usize, l.start[own.end] as usize);
        let p = &self.particles;
        Collected {
            lo: self.window_part().own.start,
            x: p.x[own.clone()].to_vec(),
            v: p.v[own.clone()].to_vec(),
            w: p.w[own.clone()].to_vec(),
            temperature: p.temperature[own.clone()].to_vec(),
            force: p.force[own.clone()].to_vec(),
            torque: p.torque[own.clone()].to_vec(),
            xi: l.xi[e0..e1].to_vec(),
            touch: l.touch[e0..e1].to_vec(),
            gas: self.gas.slice(own.clone()),
            rates: match &self.window {
                Some(w) if new_rates => w.new_rates.clone(),
                _ => self
                    .heat_rate
                    .get(own.clone())
                    .map(|r| r.to_vec())
                    .unwrap_or_default(),
            },
            whole: self.window.as_ref().filter(|w| w.restructured).map(|w| {
                let lo = w.part().lo as u32;
                Whole {
                    id: p.id[own.clone()].to_vec(),
                    scalars: [
                        p.diameter[own.clone()].to_vec(),
                        p.density[own.clone()].to_vec(),
                        p.mass[own.clone()].to_vec(),
                        p.inv_mass[own.clone()].to_vec(),
                        p.inv_inertia[own.clone()].to_vec(),
                    ],
                    fixed: p.fixed[own.clone()].to_vec(),
                    counts: (own.start..own.end)
                        .map(|i| l.start[i + 1] - l.start[i])
                        .collect(),
                    j: l.j[e0..e1]
                        .iter()
                        .map(|&j| if j >= WALL_KEY0 { j } else { j + lo })
                        .collect(),
                    key: l.key[e0..e1].to_vec(),
                    x_ref: l.x_ref[own.clone()].to_vec(),
                    builds: l.builds,
                    chunk_start: w.chunk_start.clone(),
                }
            }),
        }
    }

    fn scalars(&self) -> Scalars {
        Scalars {
            time: self.time,
            steps: self.steps,
            heat_rate_valid: self.heat_rate_valid,
            forces_valid: self.forces_valid,
            moved: self.moved,
            drifted: self.drifted,
            max_overlap_ratio: self.max_overlap_ratio,
        }
    }

    /// Put the ranks' collected windows (rank order) back into this whole state, which
    /// holds everything else as the windows were handed out from it (or, after a rebuild on
    /// the ranks, gets it from them too).
    fn put_back(&mut self, mut parts: Vec<Collected>) {
        let n = self.len();
        if parts.iter().any(|c| c.whole.is_some()) {
            self.put_back_structure(&mut parts);
        }
        let with_gas = parts.iter().any(|c| !c.gas.u.is_empty());
        let with_rates = parts.iter().any(|c| !c.rates.is_empty());
        let mut gas = super::GasAtParticles::default();
        let mut rates = Vec::with_capacity(if with_rates { n } else { 0 });
        for c in parts {
            let r = c.lo..c.lo + c.x.len();
            let p = &mut self.particles;
            p.x[r.clone()].copy_from_slice(&c.x);
            p.v[r.clone()].copy_from_slice(&c.v);
            p.w[r.clone()].copy_from_slice(&c.w);
            p.temperature[r.clone()].copy_from_slice(&c.temperature);
            p.force[r.clone()].copy_from_slice(&c.force);
            p.torque[r.clone()].copy_from_slice(&c.torque);
            let l = &mut self.list;
            let (e0, e1) = (l.start[r.start] as usize, l.start[r.end] as usize);
            l.xi[e0..e1].copy_from_slice(&c.xi);
            l.touch[e0..e1].copy_from_slice(&c.touch);
            if with_gas {
                gas.append(c.gas);
            }
            rates.extend(c.rates);
        }
        debug_assert!(!with_gas || gas.u.len() == n);
        self.gas = gas;
        if with_rates {
            self.heat_rate = rates;
        }
    }

    /// The particles' order, fixed quantities and list structure from the ranks, after a
    /// rebuild on them (the changing state follows in [`DemSolver::put_back`]).
    fn put_back_structure(&mut self, parts: &mut [Collected]) {
        let n = self.len();
        let p = &mut self.particles;
        let l = &mut self.list;
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let (mut j, mut key, mut x_ref) = (Vec::new(), Vec::new(), Vec::with_capacity(n));
        let mut at = 0;
        for c in parts.iter_mut() {
            let w = c.whole.take().expect("every rank sends the structure");
            let r = at..at + w.id.len();
            at = r.end;
            p.id[r.clone()].copy_from_slice(&w.id);
            let [d, rho, m, im, ii] = &w.scalars;
            p.diameter[r.clone()].copy_from_slice(d);
            p.density[r.clone()].copy_from_slice(rho);
            p.mass[r.clone()].copy_from_slice(m);
            p.inv_mass[r.clone()].copy_from_slice(im);
            p.inv_inertia[r.clone()].copy_from_slice(ii);
            p.fixed[r].copy_from_slice(&w.fixed);
            for k in w.counts {
                start.push(start.last().copied().unwrap_or(0) + k);
            }
            j.extend(w.j);
            key.extend(w.key);
            x_ref.extend(w.x_ref);
            if c.lo == 0 {
                l.builds = w.builds;
                l.chunk_start = w.chunk_start;
            }
        }
        let e = j.len();
        (l.start, l.j, l.key, l.x_ref) = (start, j, key, x_ref);
        l.xi.resize(e, [0.0; 3]);
        l.touch.resize(e, 0);
        l.checked = Checked(true);
        self.precomputed = Default::default();
    }

    /// The scalars of a step (equal on every rank) into this whole state.
    fn set_scalars(&mut self, s: Scalars, wall: [V3; 6]) {
        self.wall_force = wall;
        self.time = s.time;
        self.steps = s.steps;
        self.heat_rate_valid = s.heat_rate_valid;
        self.forces_valid = s.forces_valid;
        self.moved = s.moved;
        self.drifted = s.drifted;
        self.max_overlap_ratio = s.max_overlap_ratio;
    }

    pub(crate) fn window_part(&self) -> &Part {
        self.window.as_ref().expect("a window").part()
    }

    /// Local ranges of this window (the whole solver when not decomposed).
    pub(crate) fn local(&self) -> Local {
        match &self.window {
            Some(w) => w.part().local(),
            None => {
                let m = self.list.chunks();
                Local {
                    owned: 0..self.len(),
                    parity: 0,
                    jobs: 0..m,
                    owned_chunks: 0..m,
                }
            }
        }
    }

    /// Bring rank 0's whole state (its mirror), behind its windows, up to them: every rank
    /// sends its own particles (the heat rates of the last coupling fields if `new_rates`:
    /// the whole state took them up); the windows stay. The step's scalars are rank 0's
    /// already ([`DemSolver::report_step`]).
    pub(crate) fn collect(&mut self, new_rates: bool) {
        let Some(ctx) = self.window.as_ref() else {
            return;
        };
        let c = bincode::serialize(&self.collected(new_rates)).expect("plain data serializes");
        let mut to = vec![Vec::new(); ctx.parts.len()];
        to[0] = c;
        let got = ctx.all_to_all(&ctx.traffic.refreshes, to);
        let ctx = self.window.as_mut().expect("a window");
        // Rank 0's whole state has the structure now.
        ctx.restructured = false;
        if ctx.me() != 0 {
            return;
        }
        let parts = got
            .iter()
            .map(|b| bincode::deserialize(b).expect("a rank's window decodes"))
            .collect();
        ctx.mirror
            .as_mut()
            .expect("rank 0 holds the mirror")
            .put_back(parts);
    }

    /// The end of a step on every rank: rank 0's whole state takes the step's scalars, the
    /// wall forces of every rank's chunks and the coupling fields the ranks mapped; the
    /// particles stay on the ranks (the whole state is behind them until a refresh).
    pub(crate) fn report_step(&mut self) {
        let ctx = self.window.as_ref().expect("a window");
        let mut to = vec![Vec::new(); ctx.parts.len()];
        to[0] = bincode::serialize(&ctx.chunk_walls).expect("serializes");
        let got = ctx.all_to_all(&ctx.traffic.macro_steps, to);
        if ctx.me() != 0 {
            return;
        }
        let mut wall = [[0.0; 3]; 6];
        for b in &got {
            let walls: Vec<[V3; 6]> = bincode::deserialize(b).expect("wall forces decode");
            for cw in &walls {
                for (w, f) in wall.iter_mut().zip(cw) {
                    *w = add(*w, *f);
                }
            }
        }
        let s = self.scalars();
        let ctx = self.window.as_mut().expect("a window");
        let fields = ctx.fields.take();
        let mirror = ctx.mirror.as_mut().expect("rank 0 holds the mirror");
        mirror.set_scalars(s, wall);
        if let Some((h, gas, fields)) = fields {
            mirror.precomputed = PrecomputedSlot(Some(Box::new(Precomputed { h, gas, fields })));
        }
    }

    /// A window the ranks kept, at the start of the next step: the heat rates of the last
    /// coupling fields if the whole state took them up (`consumed`), else mapped now as the
    /// threaded step's heat_particles does (with gas); the porosity at the current
    /// positions, mapped by the ranks if rank 0 does not have it.
    pub(crate) fn resume_window(
        &mut self,
        gas: Option<&GasFields>,
        h: f64,
        porosity: Option<Vec<f64>>,
        consumed: bool,
    ) {
        if let Some(p) = porosity {
            self.window.as_mut().expect("a window").porosity = p;
        }
        match gas {
            Some(g) if !consumed => {
                // Also maps the porosity; the fields themselves are not needed.
                self.window_coupling(g, h);
                self.window.as_mut().expect("a window").fields = None;
            }
            Some(_) if self.window.as_ref().is_some_and(|w| w.porosity.is_empty()) => {
                let p = self.window_porosity_map();
                self.window.as_mut().expect("a window").porosity = p;
            }
            _ => {}
        }
        if consumed || gas.is_some() {
            let own = self.local().owned;
            let ctx = self.window.as_mut().expect("a window");
            let rates = std::mem::take(&mut ctx.new_rates);
            if rates.len() == own.len() {
                // Ghosts' rates do not matter: their temperatures come from their owners.
                self.heat_rate.resize(self.len(), 0.0);
                self.heat_rate[own].copy_from_slice(&rates);
                self.heat_rate_valid = true;
            }
        }
        // The stencils of the last step's positions are no longer current.
        self.stencils.key = None;
    }

    /// The porosity the window holds (mapped at its current positions by the last coupling).
    pub(crate) fn window_porosity(&self) -> Vec<f64> {
        self.window
            .as_ref()
            .map(|w| w.porosity.clone())
            .unwrap_or_default()
    }

    /// The kinetic energy, temperature and enthalpy sums of all particles in the threaded
    /// sums' order (a left fold in index order): each rank goes on from the rank before's
    /// sums over its own particles and passes them on; the last sends them to rank 0
    /// (collective; None on the other ranks). One message of 24 bytes per rank.
    pub(crate) fn window_sums(&self) -> Option<[f64; 3]> {
        let ctx = self.window.as_ref().expect("a window");
        let (me, ranks) = (ctx.me(), ctx.parts.len());
        let decode = |b: Vec<u8>| -> [f64; 3] { bincode::deserialize(&b).expect("sums decode") };
        // Where std's sum starts (the fold of no values).
        let start = std::iter::empty::<f64>().sum::<f64>();
        let mut acc = if me == 0 {
            [start; 3]
        } else {
            let t = std::time::Instant::now();
            let a = decode(ctx.comm.recv(me - 1));
            ctx.traffic
                .add(&ctx.traffic.wait_ns, t.elapsed().as_nanos() as usize);
            a
        };
        let p = &self.particles;
        let cp = self.params.cp;
        for i in self.local().owned {
            let m = p.mass[i];
            let d = p.diameter[i];
            let inertia = m * d * d / 10.0;
            let ke =
                0.5 * m * crate::vec3::norm2(p.v[i]) + 0.5 * inertia * crate::vec3::norm2(p.w[i]);
            acc[0] += ke;
            acc[1] += p.temperature[i];
            acc[2] += m * cp * p.temperature[i];
        }
        let b = bincode::serialize(&acc).expect("serializes");
        if ranks == 1 {
            return Some(acc);
        }
        let next = (me + 1) % ranks;
        ctx.traffic.add(&ctx.traffic.macro_steps, b.len());
        if me + 1 < ranks {
            ctx.comm.send(next, b);
        } else {
            ctx.comm.send(0, b);
        }
        (me == 0).then(|| decode(ctx.comm.recv(ranks - 1)))
    }

    /// Hand out the windows of rank 0's mirror (cut anew: after a rebuild the chunks
    /// change); returns this rank's window, holding `ctx`.
    pub(crate) fn hand_out(mut ctx: Box<WindowCtx>, like: Settings) -> DemSolver {
        let ranks = ctx.comm.size();
        let mut to = vec![Vec::new(); ranks];
        if let Some(m) = &ctx.mirror {
            let parts = partition_by_work(&m.list.chunk_start, ranks, &chunk_work(&m.list));
            for (r, t) in to.iter_mut().enumerate() {
                *t = bincode::serialize(&(m.cut_window(&parts[r]), &parts))
                    .expect("plain data serializes");
            }
        }
        let got = ctx.all_to_all(&ctx.traffic.handouts, to);
        let (mut w, parts): (DemSolver, Vec<Part>) =
            bincode::deserialize(&got[0]).expect("rank 0's window decodes");
        (w.skips, w.contact_path, w.force_isa) = like;
        ctx.parts = parts;
        ctx.chunk_walls = vec![[[0.0; 3]; 6]; ctx.part().chunks.len()];
        w.window = Some(ctx);
        w
    }

    /// A solver with no particles and this one's settings (a place holder).
    pub(crate) fn empty_like(&self) -> DemSolver {
        let none = Part {
            lo: 0,
            hi: 0,
            own: 0..0,
            chunks: 0..0,
            first_chunk: 0,
        };
        let mut e = self.cut_window(&none);
        e.list.chunk_start = vec![0];
        e
    }

    /// The ghosts' positions, velocities, spins and temperatures from their owners.
    pub(crate) fn exchange_ghosts(&mut self) {
        let Some(ctx) = self.window.as_ref() else {
            return;
        };
        let me = ctx.me();
        let mine = ctx.part().clone();
        let p = &self.particles;
        let to: Vec<Vec<u8>> = ctx
            .parts
            .iter()
            .enumerate()
            .map(|(s, q)| {
                let (a, b) = (mine.own.start.max(q.lo), mine.own.end.min(q.hi));
                if s == me || a >= b {
                    return Vec::new();
                }
                let r = a - mine.lo..b - mine.lo;
                bincode::serialize(&(
                    a,
                    &p.x[r.clone()],
                    &p.v[r.clone()],
                    &p.w[r.clone()],
                    &p.temperature[r],
                ))
                .expect("plain data serializes")
            })
            .collect();
        let got = ctx.all_to_all(&ctx.traffic.ghosts, to);
        let p = &mut self.particles;
        for b in got.iter().filter(|b| !b.is_empty()) {
            type Ghosts = (usize, Vec<V3>, Vec<V3>, Vec<V3>, Vec<f64>);
            let (a, x, v, w, t): Ghosts = bincode::deserialize(b).expect("ghosts decode");
            let k = a - mine.lo;
            p.x[k..k + x.len()].copy_from_slice(&x);
            p.v[k..k + v.len()].copy_from_slice(&v);
            p.w[k..k + w.len()].copy_from_slice(&w);
            p.temperature[k..k + t.len()].copy_from_slice(&t);
        }
    }

    /// The pass reduction: the first escaped particle (lowest global index: id, position),
    /// whether one moved more than skin/2, the worst overlap (ratio, ids; ties by ids).
    pub(crate) fn reduce_pass(&self, mut local: PassOut) -> PassOut {
        let Some(ctx) = self.window.as_ref() else {
            return local;
        };
        local.stop = ctx.stop_asked.is_some();
        let b = bincode::serialize(&local).expect("plain data serializes");
        let all: Vec<PassOut> = ctx
            .all_gather(&ctx.traffic.reductions, b)
            .iter()
            .map(|b| bincode::deserialize(b).expect("a reduction decodes"))
            .collect();
        let mut out = PassOut::default();
        for o in all {
            out.stop |= o.stop;
            if let Some(e) = o.escaped {
                if out.escaped.is_none_or(|f| e.0 < f.0) {
                    out.escaped = Some(e);
                }
            }
            out.moved |= o.moved;
            let b = o.worst;
            if b.0 > out.worst.0 || (b.0 == out.worst.0 && (b.1, b.2) < (out.worst.1, out.worst.2))
            {
                out.worst = b;
            }
        }
        if out.stop {
            ctx.stop_seen
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        out
    }

    /// Whether to stop before the next DEM step. Decomposed: rank 0 polls `stop` now and
    /// its answer goes to the others with the step's reductions, so a request stops the
    /// ranks one DEM step later than it would the threaded run (the step is thrown away
    /// either way), without a message of its own per step.
    pub(crate) fn window_stop(&mut self, stop: &dyn Fn() -> Option<String>) -> Option<String> {
        let Some(ctx) = self.window.as_mut() else {
            return stop();
        };
        if ctx.stop_seen.load(std::sync::atomic::Ordering::Relaxed) {
            return Some(
                ctx.stop_asked
                    .clone()
                    .unwrap_or_else(|| "stopped by rank 0".into()),
            );
        }
        if ctx.me() == 0 && ctx.stop_asked.is_none() {
            ctx.stop_asked = stop();
        }
        None
    }

    /// A new communication step starts with no stop request.
    pub(crate) fn clear_stop(&mut self) {
        if let Some(ctx) = self.window.as_mut() {
            ctx.stop_asked = None;
            ctx.stop_seen = Default::default();
        }
    }

    /// Whether some particle moved more than skin/2 since the list build, on any rank.
    pub(crate) fn window_needs_rebuild(&self) -> bool {
        let own = self.local().owned;
        let lim = 0.25 * self.params.skin * self.params.skin;
        let l = &self.list;
        let moved = l.x_ref.len() != self.len()
            || own.clone().any(|i| {
                crate::vec3::norm2(crate::vec3::sub(self.particles.x[i], l.x_ref[i])) > lim
            });
        self.reduce_pass(PassOut {
            moved,
            ..PassOut::default()
        })
        .moved
    }
}

/// What a window takes from its rank's solver rather than from rank 0 (not saved state).
pub(crate) type Settings = (Skips, ContactPath, ForceIsa);

/// What a force or drift pass found, to be reduced over the ranks.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(crate) struct PassOut {
    /// (global index, id, position) of the first particle outside the box.
    pub(crate) escaped: Option<(usize, u32, V3)>,
    pub(crate) moved: bool,
    pub(crate) worst: (f64, u32, u32),
    /// Whether a rank asked to stop.
    pub(crate) stop: bool,
}

impl Default for PassOut {
    fn default() -> Self {
        PassOut {
            escaped: None,
            moved: false,
            worst: (0.0, u32::MAX, u32::MAX),
            stop: false,
        }
    }
}

impl PartialEq for WindowCtx {
    /// A window's place takes no part in comparisons of states.
    fn eq(&self, _: &WindowCtx) -> bool {
        true
    }
}

/// The coupling fields the ranks mapped at the end of a communication step, for the
/// [`DemSolver::coupling_fields`] call that follows it on rank 0 (with the same gas and step).
#[derive(Clone, Debug)]
pub(crate) struct Precomputed {
    h: f64,
    gas: GasFields,
    fields: DemFields,
}

/// A cache that takes no part in comparisons of states.
#[derive(Clone, Debug, Default)]
pub(crate) struct PrecomputedSlot(pub(crate) Option<Box<Precomputed>>);

impl PartialEq for PrecomputedSlot {
    fn eq(&self, _: &PrecomputedSlot) -> bool {
        true
    }
}

impl DemSolver {
    /// The fields mapped by the ranks for this gas and step (once); taken up, their heat
    /// rates count as this state's.
    pub(super) fn take_precomputed(&mut self, gas: &GasFields, h: f64) -> Option<DemFields> {
        let pc = self.precomputed.0.take()?;
        if pc.h != h || pc.gas != *gas {
            return None;
        }
        // Its heat rates stay on the ranks until a refresh brings them.
        self.heat_rate_valid = true;
        Some(pc.fields)
    }

    /// The owned global blocks' first index and stencils (see [`DemSolver::global_blocks`]).
    fn owned_blocks(&self) -> (usize, Vec<super::stencils::StencilBlock>) {
        let ctx = self.window.as_ref().expect("a window");
        let part = ctx.part();
        let n = ctx.parts.last().map_or(0, |p| p.own.end);
        let blocks = part.own.start.div_ceil(BLOCK)..part.own.end.div_ceil(BLOCK);
        let b0 = blocks.start;
        (b0, self.global_blocks(blocks, part.lo, n))
    }

    /// The windows' sums over their own blocks of `v` (a value per local particle), folded on
    /// rank 0 in block order as the threaded map does (None on the other ranks).
    fn window_map<const K: usize>(
        &self,
        (b0, blks): &(usize, Vec<super::stencils::StencilBlock>),
        v: impl Fn(usize) -> [f64; K] + Sync,
    ) -> Option<[Vec<f64>; K]> {
        let ctx = self.window.as_ref().expect("a window");
        let spans = DemSolver::spans_of(blks, [*b0, ctx.part().lo], v);
        let mut to = vec![Vec::new(); ctx.parts.len()];
        to[0] = bincode::serialize(&spans).expect("plain data serializes");
        let got = ctx.all_to_all(&ctx.traffic.macro_steps, to);
        if ctx.me() != 0 {
            return None;
        }
        let cells = self.kernel.grid.cells();
        let mut out: [Vec<f64>; K] = std::array::from_fn(|_| vec![0.0; cells]);
        for b in &got {
            let spans: Vec<(usize, Vec<f64>)> =
                bincode::deserialize(b).expect("a rank's spans decode");
            for (lo, acc) in &spans {
                for (j, s) in acc.chunks_exact(K).enumerate() {
                    for k in 0..K {
                        out[k][lo + j] += s[k];
                    }
                }
            }
        }
        Some(out)
    }

    /// The porosity at the current positions, mapped by the ranks (collective).
    pub(crate) fn window_porosity_map(&self) -> Vec<f64> {
        let blocks = self.owned_blocks();
        self.porosity_of(&blocks)
    }

    /// The porosity from the windows' own blocks `blocks`, folded on rank 0 and sent to all.
    fn porosity_of(&self, blocks: &(usize, Vec<super::stencils::StencilBlock>)) -> Vec<f64> {
        let vc = self.kernel.grid.cell_volume();
        let p = &self.particles;
        let solid = self.window_map(blocks, |i| [p.volume(i)]);
        let porosity = solid.map(|[s]| s.iter().map(|s| 1.0 - s / vc).collect::<Vec<_>>());
        let ctx = self.window.as_ref().expect("a window");
        let b = ctx.broadcast(
            &ctx.traffic.macro_steps,
            bincode::serialize(&porosity.unwrap_or_default()).expect("serializes"),
        );
        bincode::deserialize(&b).expect("the porosity decodes")
    }

    /// The coupling fields at the end of a communication step `h`, mapped by the ranks
    /// (collective): the porosity from every window's blocks (sent back to all), the drag and
    /// heat rates of each window's particles, their fields. Rank 0 keeps the fields for its
    /// [`DemSolver::coupling_fields`]; every rank keeps its own particles' heat rates for the
    /// collection.
    pub(crate) fn window_coupling(&mut self, gas: &GasFields, h: f64) {
        hotbed_stages::time(hotbed_stages::Stage::CouplingFields, || {
            let vc = self.kernel.grid.cell_volume();
            let blocks = self.owned_blocks();
            let porosity = self.porosity_of(&blocks);
            let ctx = self.window.as_ref().expect("a window");
            // The rates of the particles of the owned blocks (local a0..).
            let rg = super::coupling_map::RateGas::new(gas, &porosity);
            let (b0, blks) = &blocks;
            let a0 = b0 * BLOCK - ctx.part().lo;
            let rates: Vec<Vec<(f64, f64)>> = blks
                .par_iter()
                .enumerate()
                .map(|(k, blk)| {
                    let a = a0 + k * BLOCK;
                    (0..blk.len())
                        .map(|q| self.particle_rates(&rg, h, a + q, blk.gather(q, &rg.cells)))
                        .collect()
                })
                .collect();
            let bh: Vec<(f64, f64)> = rates.into_iter().flatten().collect();
            let p = &self.particles;
            let fields = self.window_map(&blocks, |i| {
                let (b, h) = (bh[i - a0].0 / vc, bh[i - a0].1 / vc);
                let v = p.v[i];
                [b, b * v[0], b * v[1], b * v[2], h, h * p.temperature[i]]
            });
            // The own particles before the first own block (in the block of the rank before)
            // with stencils of their own: the same per particle.
            let own = self.local().owned;
            let head = own.start..a0.clamp(own.start, own.end);
            let mut blk = super::stencils::StencilBlock::default();
            blk.fill(&self.kernel, self.kernel.grid.dx(), &p.x[head.clone()]);
            let mut new_rates: Vec<f64> = head
                .clone()
                .map(|i| {
                    let r = blk.gather(i - head.start, &rg.cells);
                    self.particle_rates(&rg, h, i, r).1
                })
                .collect();
            if own.end > head.end {
                new_rates.extend(bh[head.end - a0..own.end - a0].iter().map(|r| r.1));
            }
            let ctx = self.window.as_mut().expect("a window");
            ctx.porosity = porosity.clone();
            ctx.new_rates = new_rates;
            ctx.fields = fields.map(|[beta, a0, a1, a2, hc, hs]| {
                (
                    h,
                    gas.clone(),
                    DemFields {
                        porosity,
                        beta,
                        alpha: [a0, a1, a2],
                        heat_source: hs,
                        heat_coeff: hc,
                    },
                )
            });
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The busiest rank's work (with the ghost chunk it repeats) under `parts`.
    fn busiest(parts: &[Part], work: &[u64]) -> u64 {
        parts
            .iter()
            .map(|p| {
                let ghost = if p.chunks.start > 0 && !p.chunks.is_empty() {
                    work[p.chunks.start - 1]
                } else {
                    0
                };
                ghost + work[p.chunks.clone()].iter().sum::<u64>()
            })
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn cuts_by_work_cover_every_chunk_once_and_count_the_ghost_job() {
        let cs: Vec<u32> = (0..=16).map(|c| c * 100).collect();
        let uniform = vec![10u64; 16];
        let parts = partition_by_work(&cs, 2, &uniform);
        // Rank 1 repeats chunk c - 1: 9 chunks for rank 0, 7 + 1 for rank 1.
        assert_eq!(parts[0].chunks, 0..9);
        assert_eq!(parts[1].chunks, 9..16);
        // Every split of a skewed load: contiguous, complete, and no worse than the even cut.
        let skewed: Vec<u64> = (0..16).map(|c| 1 + c * c).collect();
        for ranks in 1..=20 {
            let parts = partition_by_work(&cs, ranks, &skewed);
            assert_eq!(parts.len(), ranks);
            let mut at = 0;
            for p in &parts {
                assert_eq!(p.chunks.start, at);
                at = p.chunks.end;
                if ranks <= 16 {
                    assert!(!p.chunks.is_empty(), "{ranks} ranks: an idle rank");
                }
            }
            assert_eq!(at, 16);
            assert!(busiest(&parts, &skewed) <= busiest(&partition(&cs, ranks), &skewed));
        }
    }
}
