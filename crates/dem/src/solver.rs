//! The DEM solver: forces, integration, sub-stepping and the exchange with the gas.
//!
//! One DEM step (dt = dt_fluid / dem_substeps):
//! * `Euler` (seed, Hoomans et al. 1996): rebuild check, forces F(x^n, v^n), v += F/m dt,
//!   x += v dt (symplectic Euler), w += T/I dt.
//! * `VelocityVerlet`: v += F/m dt/2, x += v dt, rebuild check, F(x^{n+1}, v^{n+1/2}),
//!   v += F/m dt/2 (the dashpot sees the half-step velocity, as in LIGGGHTS).
//!
//! Forces per particle: gravity m g, contacts, drag B_a (u_a - v_a) with B_a = beta_a V_a/(1-eps_a)
//! re-evaluated every DEM step with the current slip, and -V_a grad p_a. The gas quantities at a
//! particle are interpolated once per macro step (the gas fields are constant over it).
//!
//! Parallel force evaluation is deterministic for any thread count: the particles are cut into
//! chunks (see [`super::neighbour`]) whose pairs reach at most into the next chunk; the even
//! chunks run together, then the odd ones, each in a fixed order and applying every pair force
//! to both particles, so every sum has the same order whatever the threads.

use super::batch::{contact_lanes, resultant, ContactPath, LaneOut, LaneSource};
use super::contact::{ContactInput, ContactLaw, ContactModel};
use super::coupling::{DemFields, GasFields, Kernel, EPS_MIN_CLOSURE};
use super::drag::{DragModel, FrozenDrag};
use super::heat::{effective_rate, gunn_nusselt_pr3};
use super::isa::ForceIsa;
use super::linear_spring::LinearSpringDashpot;
use super::neighbour::{NeighbourList, SearchBox, BLOCK, WALL_KEY0};
use super::particles::Particles;
use super::vec3::*;
use super::DemError;
use hotbed_model::scene::{Integrator, Scene, Skips};
use hotbed_stages::Stage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What every job of one colour of the force pass shares.
struct ForceTask<'a, L> {
    /// Particle-particle and particle-wall law.
    laws: [&'a L; 2],
    p: &'a Particles,
    params: &'a DemParams,
    /// The list's entry starts, partners and partner keys.
    lists: [&'a [u32]; 3],
    /// Chunk starts.
    cs: &'a [usize],
    fin: &'a Finish<'a>,
    colour: usize,
    lanes: bool,
}

impl<L: ContactLaw> ForceTask<'_, L> {
    /// One job: the contacts of chunk `job.c`, then the particles it completes (see
    /// [`DemSolver::forces_then_with`]); inlined whole into both compiled copies.
    #[inline(always)]
    fn run(&self, mut job: ChunkJob) -> (usize, ChunkOut) {
        let c = job.c;
        let [start, js, keys] = self.lists;
        let mut out = contact_chunk(
            self.laws,
            self.p,
            self.params,
            start,
            js,
            keys,
            self.cs,
            &mut job,
            self.colour,
            self.lanes,
        );
        // The chunks this job completes (module notes).
        let cs = self.cs;
        let end = match (self.colour, c) {
            (0, 0) => cs[1] - cs[0],
            (0, _) => 0,
            _ => job.f.len(),
        };
        let (escaped, moved) = self.fin.apply(self.p, cs[c], &mut job, end);
        out.escaped = escaped;
        out.moved = moved;
        (c, out)
    }

    /// [`ForceTask::run`] compiled for x86-64-v3 ([`super::isa`]).
    ///
    /// # Safety
    /// The CPU must have AVX2, FMA, BMI1, BMI2, LZCNT and MOVBE ([`super::isa::has_v3`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,movbe")]
    unsafe fn run_v3(&self, job: ChunkJob) -> (usize, ChunkOut) {
        self.run(job)
    }
}

/// `s` cut into the given disjoint, increasing `[lo, hi)` ranges.
fn split_ranges<'a, T>(mut s: &'a mut [T], ranges: &[(usize, usize)]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(ranges.len());
    let mut at = 0;
    for &(lo, hi) in ranges {
        let (_, r) = std::mem::take(&mut s).split_at_mut(lo - at);
        let (a, r) = r.split_at_mut(hi - lo);
        out.push(a);
        s = r;
        at = hi;
    }
    out
}

/// What one force chunk found: the worst overlap (ratio, particle id, partner key), the force
/// of its particles on each wall, and of the particles it finished the first that left the box
/// and whether one moved more than skin/2 since the list build.
#[derive(Clone, Copy, Debug)]
struct ChunkOut {
    worst: (f64, u32, u32),
    wall: [V3; 6],
    escaped: Option<usize>,
    moved: bool,
}

impl Default for ChunkOut {
    fn default() -> Self {
        ChunkOut {
            worst: (0.0, u32::MAX, u32::MAX),
            wall: [[0.0; 3]; 6],
            escaped: None,
            moved: false,
        }
    }
}

/// Mutable pieces of one force chunk c: state, forces and torques of its particles and the next
/// chunk's (index `lo = chunk_start[c]` at offset 0), springs and touch flags of its own entries
/// (entry `start[lo]` at offset 0).
struct ChunkJob<'a> {
    c: usize,
    x: &'a mut [V3],
    v: &'a mut [V3],
    w: &'a mut [V3],
    f: &'a mut [V3],
    t: &'a mut [V3],
    xi: &'a mut [V3],
    touch: &'a mut [u8],
}

/// The per-particle end of the force pass: gas and damping forces, torque = r sum n x F_t, and
/// the integrator's update.
struct Finish<'a> {
    after: After,
    gas: &'a GasAtParticles,
    drag: DragModel,
    damping: f64,
    /// (skin/2)^2 \[m2\].
    lim: f64,
    size: V3,
    x_ref: &'a [V3],
}

impl Finish<'_> {
    /// Finish the first `count` particles of `job` (global index `lo + k`); the first that left
    /// the box and whether one moved more than skin/2 since the list build.
    #[inline(always)]
    fn apply(
        &self,
        p: &Particles,
        lo: usize,
        job: &mut ChunkJob,
        count: usize,
    ) -> (Option<usize>, bool) {
        // One loop per variant, so that none carries the others' branches.
        match self.after {
            After::Nothing => self.run::<0>(p, lo, job, count, 0.0, 0.0),
            After::Kick(h) => self.run::<1>(p, lo, job, count, h, 0.0),
            After::KickDrift(h) => self.run::<2>(p, lo, job, count, h, h),
            After::KickKickDrift(h, dt) => self.run::<3>(p, lo, job, count, h, dt),
        }
    }

    /// MODE 0: forces only; 1: kick by h; 2: kick by h, drift by dt; 3: kick twice by h, drift
    /// by dt.
    #[inline(always)]
    fn run<const MODE: u8>(
        &self,
        p: &Particles,
        lo: usize,
        job: &mut ChunkJob,
        count: usize,
        h: f64,
        dt: f64,
    ) -> (Option<usize>, bool) {
        let has_gas = !self.gas.u.is_empty();
        let gas = self.gas;
        let mut out = None;
        let mut moved = false;
        let (x, v, w) = (
            &mut job.x[..count],
            &mut job.v[..count],
            &mut job.w[..count],
        );
        let (f, t) = (&mut job.f[..count], &mut job.t[..count]);
        for k in 0..count {
            let i = lo + k;
            let mut fs = f[k];
            if has_gas {
                let d = p.diameter[i];
                let vol = PI / 6.0 * d * d * d;
                let slip = sub(gas.u[i], v[k]);
                let beta = vol * self.drag.frozen_beta_per_solid(&gas.drag[i], norm(slip));
                fs = axpy(fs, beta, slip);
                fs = add(fs, gas.pressure_force[i]);
            }
            if self.damping > 0.0 {
                fs = axpy(fs, -self.damping * p.mass[i], v[k]);
            }
            let ts = scale(t[k], 0.5 * p.diameter[i]);
            f[k] = fs;
            t[k] = ts;
            if MODE == 0 {
                continue;
            }
            let (hm, hi) = (h * p.inv_mass[i], h * p.inv_inertia[i]);
            let mut vk = axpy(v[k], hm, fs);
            let mut wk = axpy(w[k], hi, ts);
            if MODE == 3 {
                vk = axpy(vk, hm, fs);
                wk = axpy(wk, hi, ts);
            }
            v[k] = vk;
            w[k] = wk;
            if MODE >= 2 {
                let xk = axpy(x[k], dt, vk);
                x[k] = xk;
                moved |= norm2(sub(xk, self.x_ref[i])) > self.lim;
                if out.is_none() && outside(xk, self.size) {
                    out = Some(i);
                }
            }
        }
        (out, moved)
    }
}

/// Run `work` on every job on the current rayon pool, jobs taken in order by whichever thread is
/// free, results in job order. Every thread waits (spinning) until all jobs are done before it
/// returns to the pool: an idle rayon worker soon goes to sleep, and waking a sleeping CPU costs
/// hundreds of microseconds on a virtual machine, so the force pass, a few milliseconds between
/// two such joins, would otherwise lose a good part of its second thread.
fn run_jobs<J: Send, R: Send>(jobs: Vec<J>, work: impl Fn(J) -> R + Sync) -> Vec<R> {
    let n = jobs.len();
    let threads = rayon::current_num_threads().min(n);
    if threads <= 1 {
        return jobs.into_iter().map(work).collect();
    }
    let slots: Vec<Mutex<Option<J>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    /// Counts a job as done even if it panics, so that no thread waits for it forever.
    struct Done<'a>(&'a AtomicUsize);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.fetch_add(1, Ordering::Release);
        }
    }
    (0..threads).into_par_iter().for_each(|_| {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= n {
                break;
            }
            let _done = Done(&done);
            let job = slots[k].lock().unwrap_or_else(|e| e.into_inner()).take();
            if let Some(job) = job {
                let r = work(job);
                *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            }
        }
        // Only jobs already taken are outstanding, and their threads are running them. Spin
        // briefly, then yield: a yielding thread stays runnable (no wake-up cost) but gives its
        // core away when another thread needs it (the Jacobi master steps units side by side).
        let mut spins = 0u32;
        while done.load(Ordering::Acquire) < n {
            spins += 1;
            if spins < 1 << 10 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    });
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every job ran")
        })
        .collect()
}

/// Contact geometry of one touching entry: unit normal, overlap, relative contact velocity,
/// 1/m_i + 1/m_j, smaller diameter.
type Geo = (V3, f64, V3, f64, f64);

/// What the force pass does to each particle once its force is known.
#[derive(Clone, Copy, Debug)]
enum After {
    Nothing,
    /// v += F/m h, w += T/I h.
    Kick(f64),
    /// Kick by h, then x += v h (symplectic Euler).
    KickDrift(f64),
    /// Velocity Verlet: the closing kick by h of this step, then already the next step's
    /// opening kick by h and drift x += v dt (same arithmetic as the two passes apart).
    KickKickDrift(f64, f64),
}

/// Particles per stage block of the force loop: their staged contacts (~125 bytes each, ~3 per
/// particle) stay in the L1 cache.
const STAGE: usize = 64;

/// Kernel stencils (cell, weight) of every particle at the positions of one moment, and the
/// porosity field they map: the coupling maps the same positions four times per macro step
/// (porosity, the coupling fields' interpolation and spreading, and the next step's
/// interpolation). Valid while `key` = (steps, list builds, N) of the solver (a step moves the
/// particles, a build re-sorts them). A cache: never saved, never compared.
#[derive(Clone, Debug, Default)]
struct Stencils {
    key: Option<(u64, u64, usize)>,
    /// One per [`BLOCK`] particles, filled in parallel and kept between refreshes (no
    /// reallocation, no serial concatenation).
    blocks: Vec<StencilBlock>,
    porosity: Vec<f64>,
}

/// The stencils of one block of particles: particle k's cells are `cell[start[k]..start[k+1]]`,
/// all within `lo..=hi` (`lo > hi`: no cells).
#[derive(Clone, Debug, Default)]
struct StencilBlock {
    start: Vec<u32>,
    cell: Vec<u32>,
    w: Vec<f64>,
    lo: u32,
    hi: u32,
}

impl StencilBlock {
    /// The stencils of the particles at `xb` (`dx` = [`hotbed_model::grid::Grid::dx`]), in place.
    fn fill(&mut self, k: &Kernel, dx: [f64; 3], xb: &[V3]) {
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
    fn gather<const Q: usize>(&self, k: usize, cells: &[[f64; Q]]) -> [f64; Q] {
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

    /// Particle k's cells and weights.
    #[inline]
    fn of(&self, k: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[k] as usize, self.start[k + 1] as usize);
        (&self.cell[a..b], &self.w[a..b])
    }
}

impl PartialEq for Stencils {
    fn eq(&self, _: &Stencils) -> bool {
        true
    }
}

/// Whether centre `x` lies outside the box [0, size] (NaN counts as outside).
#[inline]
fn outside(x: V3, size: V3) -> bool {
    (0..3).any(|a| !(x[a] >= 0.0 && x[a] <= size[a]))
}

/// Largest overlap allowed, as a fraction of the smaller diameter.
pub const MAX_OVERLAP_RATIO: f64 = 0.05;

/// Physical and numerical settings of a solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemParams {
    pub contact: ContactModel,
    pub drag: DragModel,
    pub integrator: Integrator,
    /// DEM time step \[s\].
    pub dt: f64,
    /// Gravity \[m/s2\].
    pub gravity: V3,
    /// Box \[0, size\] \[m\]; its six faces are walls.
    pub size: V3,
    /// Verlet skin \[m\].
    pub skin: f64,
    /// Particle heat capacity Cp_p \[J/(kg K)\].
    pub cp: f64,
    /// Extra linear velocity damping \[1/s\] (bed settling only; 0 in a simulation).
    pub damping: f64,
}

impl DemParams {
    /// Settings from a scene.
    pub fn from_scene(scene: &Scene) -> DemParams {
        let sp = &scene.particles;
        let d_min = sp
            .size_distribution
            .iter()
            .map(|p| p[0])
            .fold(sp.diameter, f64::min);
        DemParams {
            contact: ContactModel::new(
                sp.tangential,
                LinearSpringDashpot::new(sp.k_n, sp.k_t(), sp.e_n, sp.beta_0, sp.friction)
                    .with_wall_friction(sp.wall_friction_for(sp.friction)),
            ),
            drag: DragModel::from_scene(sp.drag),
            integrator: sp.integrator,
            dt: scene.time.dt_dem(),
            gravity: scene.gas.gravity,
            size: [scene.domain.lx, scene.domain.ly, scene.domain.lz],
            skin: sp.skin * d_min,
            cp: sp.cp,
            damping: 0.0,
        }
    }
}

/// Gas quantities interpolated to the particles for one macro step (particle order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GasAtParticles {
    /// Gas velocity \[m/s\].
    pub u: Vec<V3>,
    /// Pressure-gradient force -V grad p \[N\].
    pub pressure_force: Vec<V3>,
    /// The drag law's slip-independent factors (eps, rho, mu and d are fixed over the step).
    pub drag: Vec<FrozenDrag>,
    /// Gas density \[kg/m3\].
    pub rho: Vec<f64>,
    /// Porosity at the particle, clamped for the closures.
    pub eps: Vec<f64>,
}

impl GasAtParticles {
    fn permute(&mut self, perm: &[u32]) {
        if self.u.is_empty() {
            return;
        }
        self.u = perm.iter().map(|&k| self.u[k as usize]).collect();
        self.pressure_force = perm
            .iter()
            .map(|&k| self.pressure_force[k as usize])
            .collect();
        self.drag = perm.iter().map(|&k| self.drag[k as usize]).collect();
        self.rho = perm.iter().map(|&k| self.rho[k as usize]).collect();
        self.eps = perm.iter().map(|&k| self.eps[k as usize]).collect();
    }
}

/// Contact time t_c \[s\] of the lightest pair the scene's bed will hold (the smallest diameter
/// of its size distribution, else `diameter`), as [`DemSolver::contact_time`] finds it once the
/// bed is built: for choosing DEM steps before any particle exists.
pub fn scene_contact_time(scene: &Scene) -> f64 {
    let sp = &scene.particles;
    let d_min = if sp.size_distribution.iter().map(|p| p[1]).sum::<f64>() > 0.0 {
        sp.size_distribution
            .iter()
            .filter(|p| p[1] > 0.0)
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min)
    } else {
        sp.diameter
    };
    let m = sp.density * PI / 6.0 * d_min.powi(3);
    DemParams::from_scene(scene).contact.contact_time(0.5 * m)
}

/// The fewest DEM steps per fluid step with a DEM step <= t_c/10 (the seed's criterion), if
/// there is such a whole number.
pub fn tenth_tc_substeps(scene: &Scene) -> Option<usize> {
    let n = (scene.time.dt_fluid / (0.1 * scene_contact_time(scene))).ceil();
    (n.is_finite() && n >= 1.0).then_some(n as usize)
}

/// The complete DEM state (Clone + serde: restoring it gives bit-identical continuations).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemSolver {
    pub params: DemParams,
    pub particles: Particles,
    pub list: NeighbourList,
    pub kernel: Kernel,
    /// Time \[s\].
    pub time: f64,
    /// DEM steps taken.
    pub steps: u64,
    /// Gas at the particles (empty: no gas).
    pub gas: GasAtParticles,
    /// h_eff A per particle \[W/K\] as used for the last coupling fields (particle order).
    pub heat_rate: Vec<f64>,
    heat_rate_valid: bool,
    forces_valid: bool,
    /// Whether some particle moved more than skin/2 since the list build, as found by the last
    /// Euler step's drift (None: unknown, check). Edit positions only through a new solver or
    /// call [`DemSolver::rebuild`] after editing them.
    moved: Option<bool>,
    /// Kernel stencils at the current positions (a cache, see [`Stencils`]).
    #[serde(skip)]
    stencils: Stencils,
    /// Velocity Verlet inside a communication step only: x and v already include the next
    /// step's opening kick and drift (false at every communication point).
    #[serde(default)]
    drifted: bool,
    /// Largest overlap / d of the last force evaluation.
    pub max_overlap_ratio: f64,
    /// Force of the particles on each wall at the last force evaluation \[N\] (x_min, x_max,
    /// y_min, y_max, z_min, z_max).
    wall_force: [V3; 6],
    /// Time-step warnings found at construction.
    pub warnings: Vec<String>,
    all_fixed: bool,
    /// How the force pass runs the contact law (the same bits on every path; set for tests
    /// and benchmarks).
    #[serde(skip)]
    contact_path: ContactPath,
    /// Which compiled copy of the force pass runs (the same bits either way).
    #[serde(skip)]
    force_isa: ForceIsa,
    /// The skips in use (the scene's `particles.skips`; not part of the saved state: the
    /// unit sets them from its scene, also when it restores a state).
    #[serde(skip)]
    pub skips: Skips,
}

impl DemSolver {
    /// A solver for `scene` with the given particles (from [`super::bed`]).
    pub fn new(scene: &Scene, particles: Particles) -> Result<DemSolver, DemError> {
        let kernel = Kernel::new(scene.domain.grid(), scene.particles.kernel_width)
            .map_err(DemError::Setup)?;
        let mut s = DemSolver::with_params(DemParams::from_scene(scene), particles, kernel)?;
        s.skips = scene.particles.skips;
        Ok(s)
    }

    /// A solver from explicit settings.
    pub fn with_params(
        params: DemParams,
        mut particles: Particles,
        kernel: Kernel,
    ) -> Result<DemSolver, DemError> {
        particles.refresh_all();
        let all_fixed = particles.fixed.iter().all(|f| *f);
        let mut warnings = Vec::new();
        for (i, x) in particles.x.iter().enumerate() {
            if outside(*x, params.size) {
                return Err(DemError::Setup(format!(
                    "particle {} at ({:.6e}, {:.6e}, {:.6e}) m lies outside the box {:?} m",
                    particles.id[i], x[0], x[1], x[2], params.size
                )));
            }
        }
        if !all_fixed && !particles.is_empty() {
            let m_min = particles
                .mass
                .iter()
                .zip(&particles.fixed)
                .filter(|(_, f)| !**f)
                .map(|(m, _)| *m)
                .fold(f64::INFINITY, f64::min);
            let t_c = params.contact.contact_time(0.5 * m_min);
            let dt = params.dt;
            if dt > t_c / 5.0 {
                return Err(DemError::Setup(format!(
                    "DEM time step {dt:e} s exceeds t_c/5 = {:e} s (contact time t_c = {t_c:e} s \
                     for the smallest particle, m = {m_min:e} kg); reduce dt_fluid or raise \
                     dem_substeps",
                    t_c / 5.0
                )));
            }
            if dt > t_c / 10.0 {
                warnings.push(format!(
                    "DEM time step {dt:e} s exceeds t_c/10 = {:e} s (t_c = {t_c:e} s); the seed \
                     uses t_c/10",
                    t_c / 10.0
                ));
            }
        }
        let mut s = DemSolver {
            params,
            particles,
            list: NeighbourList::default(),
            kernel,
            time: 0.0,
            steps: 0,
            gas: GasAtParticles::default(),
            heat_rate: Vec::new(),
            heat_rate_valid: false,
            forces_valid: false,
            moved: None,
            stencils: Stencils::default(),
            drifted: false,
            max_overlap_ratio: 0.0,
            wall_force: [[0.0; 3]; 6],
            warnings,
            all_fixed,
            contact_path: ContactPath::Auto,
            force_isa: ForceIsa::Auto,
            skips: Skips::default(),
        };
        s.rebuild();
        Ok(s)
    }

    /// Contact time t_c for the smallest moving particle pair \[s\] (infinite if all fixed).
    pub fn contact_time(&self) -> f64 {
        let m_min = self
            .particles
            .mass
            .iter()
            .zip(&self.particles.fixed)
            .filter(|(_, f)| !**f)
            .map(|(m, _)| *m)
            .fold(f64::INFINITY, f64::min);
        self.params.contact.contact_time(0.5 * m_min)
    }

    fn search_box(&self) -> SearchBox {
        SearchBox {
            size: self.params.size,
            skin: self.params.skin,
            d_max: self.particles.diameter.iter().cloned().fold(0.0, f64::max),
            full_fixed: !self.skips.fixed_particles,
        }
    }

    /// Force a neighbour-list rebuild (and spatial re-sort) now.
    pub fn rebuild(&mut self) {
        hotbed_stages::time(Stage::NeighbourRebuild, || self.rebuild_now());
    }

    fn rebuild_now(&mut self) {
        let g = self.search_box();
        let perm = self.list.rebuild(&mut self.particles, &g);
        self.moved = None;
        self.gas.permute(&perm);
        if self.heat_rate.len() == perm.len() {
            self.heat_rate = perm.iter().map(|&k| self.heat_rate[k as usize]).collect();
        }
    }

    fn maybe_rebuild(&mut self) {
        if !self.skips.half_skin_rebuild {
            self.rebuild();
            return;
        }
        let moved = match self.moved.take() {
            Some(m) if self.list.x_ref.len() == self.particles.len() => m,
            _ => self.list.needs_rebuild(&self.particles, self.params.skin),
        };
        if moved {
            self.rebuild();
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Bytes held per particle (particle arrays, list, history, gas-at-particle arrays).
    pub fn bytes_per_particle(&self) -> f64 {
        let gas = self.gas.u.capacity() * 24
            + self.gas.pressure_force.capacity() * 24
            + self.gas.drag.capacity() * std::mem::size_of::<FrozenDrag>()
            + (self.gas.rho.capacity() + self.gas.eps.capacity() + self.heat_rate.capacity()) * 8;
        (self.particles.bytes() + self.list.bytes() + gas) as f64 / self.len().max(1) as f64
    }

    /// Evaluate all forces and torques at the current positions and velocities.
    pub fn compute_forces(&mut self) -> Result<(), DemError> {
        self.forces_then(After::Nothing).map(|_| ())
    }

    /// Forces, then the integrator's update of each particle in the same pass.
    fn forces_then(&mut self, after: After) -> Result<Option<usize>, DemError> {
        hotbed_stages::time(Stage::ForcePass, || match self.params.contact.clone() {
            ContactModel::LinearSpringDashpot(law) => {
                self.forces_then_with(&law, &law.wall_law(), after)
            }
            ContactModel::LiggghtsHistory(law) => {
                self.forces_then_with(&law, &law.wall_law(), after)
            }
        })
    }

    /// The force pass, chunk by chunk (see [`super::neighbour`]): the even chunks in parallel,
    /// then the odd ones; each pair force goes to both particles at once (Newton's third law) in
    /// the chunk's fixed order. A chunk is finished (gas and damping forces, then `after`: kick
    /// or kick + drift) by the job that completes its force, while its data is still in cache:
    /// chunk 0 by its own even job, every other chunk by the odd job of itself or of the chunk
    /// before it (nothing reads it after that job). The order of every sum is fixed by the
    /// chunks, so the result does not depend on the number of threads.
    ///
    /// An overlap beyond [`MAX_OVERLAP_RATIO`] is reported after the step (the particles have
    /// moved; [`super::unit::DemUnit`] restores its copy of the state on any error).
    fn forces_then_with<L: ContactLaw + Sync>(
        &mut self,
        law: &L,
        wall_law: &L,
        after: After,
    ) -> Result<Option<usize>, DemError> {
        let n = self.particles.len();
        if self.list.touch.len() != self.list.j.len() {
            // Unknown (a state saved without it): 1 is always safe, stage 1 fixes it.
            self.list.touch = vec![1; self.list.j.len()];
        }
        if !self.list.checked.0 {
            if !self.list.chunks_valid() {
                // One chunk is always valid.
                self.list.chunk_start = vec![0, n as u32];
            }
            self.list.checked.0 = true;
        }
        let x_ref = std::mem::take(&mut self.list.x_ref);
        let p = &mut self.particles;
        let mut x = std::mem::take(&mut p.x);
        let mut v = std::mem::take(&mut p.v);
        let mut w = std::mem::take(&mut p.w);
        let mut force = std::mem::take(&mut p.force);
        let mut torque = std::mem::take(&mut p.torque);
        let cs: Vec<usize> = self.list.chunk_start.iter().map(|&c| c as usize).collect();
        let m = cs.len() - 1;
        let lanes = self.contact_lanes();
        let v3 = self.force_isa.v3();
        let mut outs = vec![ChunkOut::default(); m];
        let fin = Finish {
            after,
            gas: &self.gas,
            drag: self.params.drag,
            damping: self.params.damping,
            lim: 0.25 * self.params.skin * self.params.skin,
            size: self.params.size,
            x_ref: &x_ref,
        };
        for colour in 0..2 {
            let list = &mut self.list;
            let start = &list.start;
            let own: Vec<usize> = (colour..m).step_by(2).collect();
            let prange: Vec<(usize, usize)> =
                own.iter().map(|&c| (cs[c], cs[(c + 2).min(m)])).collect();
            let erange: Vec<(usize, usize)> = own
                .iter()
                .map(|&c| (start[cs[c]] as usize, start[cs[c + 1]] as usize))
                .collect();
            let jobs: Vec<ChunkJob> = split_ranges(&mut x, &prange)
                .into_iter()
                .zip(split_ranges(&mut v, &prange))
                .zip(split_ranges(&mut w, &prange))
                .zip(split_ranges(&mut force, &prange))
                .zip(split_ranges(&mut torque, &prange))
                .zip(split_ranges(&mut list.xi, &erange))
                .zip(split_ranges(&mut list.touch, &erange))
                .zip(&own)
                .map(|(((((((x, v), w), f), t), xi), touch), &c)| ChunkJob {
                    c,
                    x,
                    v,
                    w,
                    f,
                    t,
                    xi,
                    touch,
                })
                .collect();
            let (p, params, js, keys) = (&self.particles, &self.params, &list.j, &list.key);
            let fin = &fin;
            let task = ForceTask {
                laws: [law, wall_law],
                p,
                params,
                lists: [start, js, keys],
                cs: &cs,
                fin,
                colour,
                lanes,
            };
            let done = run_jobs(jobs, |job| {
                #[cfg(target_arch = "x86_64")]
                if v3 {
                    // SAFETY: the CPU has the x86-64-v3 features (ForceIsa::v3 checked them).
                    return unsafe { task.run_v3(job) };
                }
                task.run(job)
            });
            for (c, o) in done {
                outs[c] = o;
            }
        }
        let p = &mut self.particles;
        (p.x, p.v, p.w, p.force, p.torque) = (x, v, w, force, torque);
        self.list.x_ref = x_ref;
        let mut wall = [[0.0; 3]; 6];
        let mut worst3 = (0.0, u32::MAX, u32::MAX);
        let (mut escaped, mut moved) = (None, false);
        for o in &outs {
            for (w, f) in wall.iter_mut().zip(&o.wall) {
                *w = add(*w, *f);
            }
            let b = o.worst;
            // Ties broken by ids.
            if b.0 > worst3.0 || (b.0 == worst3.0 && (b.1, b.2) < (worst3.1, worst3.2)) {
                worst3 = b;
            }
            escaped = escaped.or(o.escaped);
            moved |= o.moved;
        }
        self.wall_force = wall;
        let (max_ratio, worst) = (worst3.0, (worst3.1, worst3.2));
        self.max_overlap_ratio = max_ratio;
        if matches!(after, After::KickDrift(_) | After::KickKickDrift(..)) {
            self.moved = Some(moved);
        }
        self.forces_valid = true;
        if max_ratio > MAX_OVERLAP_RATIO {
            self.forces_valid = false;
            let (a, b) = worst;
            let partner = if b >= WALL_KEY0 {
                format!(
                    "wall {}",
                    ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]
                        [(b - WALL_KEY0) as usize]
                )
            } else {
                format!("particle {b}")
            };
            return Err(DemError::Overlap(format!(
                "t = {:.9} s: particle {a} overlaps {partner} by {:.2} % of its diameter (limit \
                 {:.0} %): the time step is too large or the stiffness too low",
                self.time,
                100.0 * max_ratio,
                100.0 * MAX_OVERLAP_RATIO
            )));
        }
        Ok(escaped)
    }

    /// The error for particle `i` that left the box.
    fn escaped(&self, i: usize) -> DemError {
        let x = self.particles.x[i];
        DemError::Escaped(format!(
            "t = {:.9} s: particle {} left the box at ({:.6e}, {:.6e}, {:.6e}) m",
            self.time + self.params.dt,
            self.particles.id[i],
            x[0],
            x[1],
            x[2]
        ))
    }

    /// v += F/m h, w += T/I h, then x += v dt for every particle (one pass); the first particle
    /// outside the box, if any.
    fn kick_drift(&mut self, h: f64, dt: f64) -> Option<usize> {
        hotbed_stages::time(Stage::Integration, || self.kick_drift_now(h, dt))
    }

    fn kick_drift_now(&mut self, h: f64, dt: f64) -> Option<usize> {
        let size = self.params.size;
        let p = &mut self.particles;
        let (f, t, im, ii) = (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia);
        p.x.par_chunks_mut(BLOCK)
            .zip(p.v.par_chunks_mut(BLOCK))
            .zip(p.w.par_chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, ((xb, vb), wb))| {
                let mut out = None;
                for k in 0..xb.len() {
                    let i = b * BLOCK + k;
                    let v = axpy(vb[k], h * im[i], f[i]);
                    vb[k] = v;
                    wb[k] = axpy(wb[k], h * ii[i], t[i]);
                    let x = axpy(xb[k], dt, v);
                    xb[k] = x;
                    if out.is_none() && outside(x, size) {
                        out = Some(i);
                    }
                }
                out
            })
            .reduce(|| None, |a, b| a.or(b))
    }

    /// One DEM step of `params.dt`.
    pub fn step(&mut self) -> Result<(), DemError> {
        self.step_with(false)
    }

    /// One DEM step; with `fuse_next` (velocity Verlet, another step follows at once) the
    /// force pass also does the next step's opening kick and drift, saving a pass over the
    /// particles (the state in between is then half a step ahead, see `drifted`).
    fn step_with(&mut self, fuse_next: bool) -> Result<(), DemError> {
        let dt = self.params.dt;
        if self.all_fixed && self.skips.fixed_particles {
            self.time += dt;
            self.steps += 1;
            return Ok(());
        }
        match self.params.integrator {
            Integrator::Euler => {
                self.maybe_rebuild();
                if let Some(i) = self.forces_then(After::KickDrift(dt))? {
                    return Err(self.escaped(i));
                }
            }
            Integrator::VelocityVerlet => {
                if !self.forces_valid {
                    self.drifted = false;
                    self.maybe_rebuild();
                    self.compute_forces()?;
                }
                if !std::mem::take(&mut self.drifted) {
                    if let Some(i) = self.kick_drift(0.5 * dt, dt) {
                        return Err(self.escaped(i));
                    }
                }
                self.maybe_rebuild();
                if fuse_next {
                    let escaped = self.forces_then(After::KickKickDrift(0.5 * dt, dt))?;
                    self.drifted = true;
                    if let Some(i) = escaped {
                        self.time += dt;
                        self.steps += 1;
                        return Err(self.escaped(i));
                    }
                } else {
                    self.forces_then(After::Kick(0.5 * dt))?;
                }
            }
        }
        self.time += dt;
        self.steps += 1;
        Ok(())
    }

    /// Number of DEM steps in a communication step `h`, or an error if `h` is not a whole multiple.
    pub fn substeps(&self, h: f64) -> Result<usize, DemError> {
        let r = h / self.params.dt;
        let n = r.round();
        if n < 1.0 || r.is_nan() || (r - n).abs() > 1e-6 {
            return Err(DemError::Step(format!(
                "communication step {h:e} s is not a whole multiple of the DEM step {:e} s \
                 (ratio {r})",
                self.params.dt
            )));
        }
        Ok(n as usize)
    }

    /// The kernel stencils of the current positions, computed if the cache is stale.
    fn refresh_stencils(&mut self) {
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
        self.stencils.porosity = self.mapped_porosity();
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

    fn stencils_current(&self) -> bool {
        self.stencils.key == Some(self.stencil_key())
    }

    /// Interpolate the gas and the porosity to the particles (weights at the current positions)
    /// and store what the drag needs; returns the interpolated gas temperature per particle.
    fn interpolate_gas(&mut self, gas: &GasFields) -> Vec<f64> {
        self.refresh_stencils();
        hotbed_stages::time(Stage::InterpolateGas, || self.interpolate_now(gas))
    }

    /// The gas at the particles' current positions (velocity, pressure force, porosity,
    /// density and drag factors) as the next DEM step's forces use it: [`DemSolver::advance`]
    /// interpolates the same, with the same bits, as do [`DemSolver::coupling_fields`]'s
    /// drag and heat rates.
    pub fn gas_at_particles(&mut self, gas: &GasFields) -> &GasAtParticles {
        let _ = self.interpolate_gas(gas);
        &self.gas
    }

    fn interpolate_now(&mut self, gas: &GasFields) -> Vec<f64> {
        debug_assert!(self.stencils_current());
        let grad = self.kernel.gradient(&gas.p);
        let porosity = &self.stencils.porosity;
        // One record per cell (u, grad p, rho, porosity, T): a stencil cell is one contiguous
        // read instead of nine scattered ones.
        let cells: Vec<[f64; 9]> = (0..self.kernel.grid.cells())
            .map(|c| {
                [
                    gas.u[0][c],
                    gas.u[1][c],
                    gas.u[2][c],
                    grad[0][c],
                    grad[1][c],
                    grad[2][c],
                    gas.rho[c],
                    porosity[c],
                    gas.t[c],
                ]
            })
            .collect();
        let n = self.particles.len();
        // Filled in place (the arrays are reused from the last call).
        let mut at = std::mem::take(&mut self.gas);
        at.u.resize(n, [0.0; 3]);
        at.pressure_force.resize(n, [0.0; 3]);
        let no_drag = self.params.drag.freeze(1.0, 1.0, 1.0, 1.0);
        at.drag.resize(n, no_drag);
        at.rho.resize(n, 0.0);
        at.eps.resize(n, 0.0);
        let mut t_f = vec![0.0; n];
        let this = &*self;
        let (p, drag, props) = (&self.particles, self.params.drag, gas.gas_properties());
        at.u.par_chunks_mut(BLOCK)
            .zip(at.pressure_force.par_chunks_mut(BLOCK))
            .zip(at.drag.par_chunks_mut(BLOCK))
            .zip(at.rho.par_chunks_mut(BLOCK))
            .zip(at.eps.par_chunks_mut(BLOCK))
            .zip(t_f.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (((((u, pf), dr), rho), eps), tf))| {
                let blk = &this.stencils.blocks[b];
                for k in 0..u.len() {
                    let i = b * BLOCK + k;
                    let r = blk.gather(k, &cells);
                    let vol = p.volume(i);
                    let e = r[7].clamp(EPS_MIN_CLOSURE, 1.0);
                    u[k] = [r[0], r[1], r[2]];
                    pf[k] = [-vol * r[3], -vol * r[4], -vol * r[5]];
                    rho[k] = r[6];
                    eps[k] = e;
                    // mu at the gas temperature interpolated to the particle.
                    dr[k] = drag.freeze(e, r[6], props.viscosity(r[8]), p.diameter[i]);
                    tf[k] = r[8];
                }
            });
        self.gas = at;
        t_f
    }

    /// `sum_i w_ic v_i[k]` for every cell c and k: blocks of [`BLOCK`] particles in parallel,
    /// each summing its particles into its own span of cells (the particles are sorted in
    /// space, so a span is a few layers); the spans are then added in block order, so the sums
    /// are the same for any number of threads.
    fn map_to_cells<const K: usize>(&self, v: impl Fn(usize) -> [f64; K] + Sync) -> [Vec<f64>; K] {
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

    /// The coupling fields for the gas from the current state and gas fields, for a macro step
    /// `dt_macro`; also fixes the particle heat rates used by the next [`DemSolver::advance`].
    pub fn coupling_fields(&mut self, gas: &GasFields, dt_macro: f64) -> DemFields {
        self.refresh_stencils();
        hotbed_stages::time(Stage::CouplingFields, || self.map_coupling(gas, dt_macro))
    }

    /// [`DemSolver::coupling_fields`] with the stencils current. The gas velocity, density and
    /// porosity at each particle are interpolated here, as [`DemSolver::interpolate_gas`] does
    /// (the same sums in the same order, so the same bits), and used at once: the pressure
    /// gradient and temperature, and the stored [`GasAtParticles`], are not needed for the
    /// fields (the next step interpolates its own gas).
    fn map_coupling(&mut self, gas: &GasFields, dt_macro: f64) -> DemFields {
        debug_assert!(self.stencils_current());
        let g = self.kernel.grid;
        let vc = g.cell_volume();
        let p = &self.particles;
        let n = p.len();
        let props = gas.gas_properties();
        let pr3_ref = (gas.mu * gas.cp / gas.k_f).cbrt();
        let (drag, cp, cp_p) = (self.params.drag, gas.cp, self.params.cp);
        let porosity = &self.stencils.porosity;
        // One record per cell (u, rho, porosity, T): see interpolate_now.
        let cells: Vec<[f64; 6]> = (0..g.cells())
            .map(|c| {
                [
                    gas.u[0][c],
                    gas.u[1][c],
                    gas.u[2][c],
                    gas.rho[c],
                    porosity[c],
                    gas.t[c],
                ]
            })
            .collect();
        // Per particle: B_a = beta V/(1-eps) and H_a = h_eff A.
        let mut bh = vec![(0.0, 0.0); n];
        let blocks = &self.stencils.blocks;
        bh.par_chunks_mut(BLOCK).enumerate().for_each(|(b, out)| {
            let blk = &blocks[b];
            for (k, o) in out.iter_mut().enumerate() {
                let i = b * BLOCK + k;
                let r = blk.gather(k, &cells);
                let d = p.diameter[i];
                let eps = r[4].clamp(EPS_MIN_CLOSURE, 1.0);
                // mu, k_f and Pr at the gas temperature interpolated to the particle.
                let (mu, k_f, pr3) = if props.is_constant() {
                    (gas.mu, gas.k_f, pr3_ref)
                } else {
                    let (mu, k_f) = (props.viscosity(r[5]), props.conductivity(r[5]));
                    (mu, k_f, (mu * cp / k_f).cbrt())
                };
                let frozen = drag.freeze(eps, r[3], mu, d);
                let slip = norm(sub([r[0], r[1], r[2]], p.v[i]));
                let beta = p.volume(i) * drag.frozen_beta_per_solid(&frozen, slip);
                let re = eps * r[3] * slip * d / mu;
                let h = gunn_nusselt_pr3(eps, re, pr3) * k_f / d;
                let m_cp = p.mass[i] * cp_p;
                *o = (beta, effective_rate(h * PI * d * d, m_cp, dt_macro));
            }
        });
        let [beta, a0, a1, a2, hc, hs] = self.map_to_cells(|i| {
            let (b, h) = (bh[i].0 / vc, bh[i].1 / vc);
            let v = p.v[i];
            [b, b * v[0], b * v[1], b * v[2], h, h * p.temperature[i]]
        });
        let out = DemFields {
            porosity: self.stencils.porosity.clone(),
            beta,
            alpha: [a0, a1, a2],
            heat_source: hs,
            heat_coeff: hc,
        };
        self.heat_rate.clear();
        self.heat_rate.extend(bh.iter().map(|r| r.1));
        self.heat_rate_valid = true;
        out
    }

    /// Advance by a communication step `h` (a whole number of DEM steps). With gas: particle
    /// temperatures take the exponential-exact step with the heat rates of the last
    /// [`DemSolver::coupling_fields`] (computed now if there were none) and the gas temperature
    /// interpolated with the same weights; then the mechanical sub-steps with drag and pressure.
    pub fn advance(&mut self, h: f64, gas: Option<&GasFields>) -> Result<(), DemError> {
        self.advance_polled(h, gas, &|| None)
    }

    /// [`DemSolver::advance`], asking `stop` before each DEM step: a reason from it ends the
    /// call with [`DemError::Stopped`] (the particles part-way; the caller restores them).
    pub fn advance_polled(
        &mut self,
        h: f64,
        gas: Option<&GasFields>,
        stop: &dyn Fn() -> Option<String>,
    ) -> Result<(), DemError> {
        let nsub = self.substeps(h)?;
        let t0 = self.time;
        match gas {
            Some(gas) => {
                if !self.heat_rate_valid {
                    let _ = self.coupling_fields(gas, h);
                }
                let t_f = self.interpolate_gas(gas);
                let cp = self.params.cp;
                let p = &mut self.particles;
                let rate = &self.heat_rate;
                let mass = &p.mass;
                hotbed_stages::time(Stage::ParticleHeat, || {
                    p.temperature
                        .par_iter_mut()
                        .enumerate()
                        .with_min_len(BLOCK)
                        .for_each(|(i, t)| *t += rate[i] * h / (mass[i] * cp) * (t_f[i] - *t))
                });
            }
            None => self.gas = GasAtParticles::default(),
        }
        self.heat_rate_valid = false;
        for k in 0..nsub {
            if let Some(why) = stop() {
                return Err(DemError::Stopped(format!(
                    "{why}, after {k} of {nsub} DEM steps"
                )));
            }
            self.step_with(k + 1 < nsub)?;
        }
        self.time = t0 + h;
        Ok(())
    }

    /// Force exerted by the particles on each wall at the last force evaluation \[N\] (x_min,
    /// x_max, y_min, y_max, z_min, z_max).
    pub fn wall_forces(&self) -> [V3; 6] {
        self.wall_force
    }

    /// Total kinetic energy (translation + rotation) \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy()
    }

    /// Particle enthalpy sum m Cp_p T \[J\].
    pub fn enthalpy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| p.mass[i] * self.params.cp * p.temperature[i])
            .sum()
    }

    /// Mean particle temperature \[K\].
    pub fn mean_temperature(&self) -> f64 {
        let p = &self.particles;
        p.temperature.iter().sum::<f64>() / p.len().max(1) as f64
    }

    /// How the force pass runs the contact law (default [`ContactPath::Auto`]: lane by lane
    /// where the CPU has AVX-512); results are the same bits.
    pub fn set_contact_path(&mut self, path: ContactPath) {
        self.contact_path = path;
    }

    /// Which compiled copy of the force pass runs (default [`ForceIsa::Auto`]: x86-64-v3 where
    /// the CPU has it, [`super::isa`]); results are the same bits.
    pub fn set_force_isa(&mut self, isa: ForceIsa) {
        self.force_isa = isa;
    }

    /// The force pass's instruction set as set by [`DemSolver::set_force_isa`].
    pub fn force_isa(&self) -> ForceIsa {
        self.force_isa
    }

    /// Whether the force pass runs the contact law's lane stages ([`super::batch`]).
    pub fn contact_lanes(&self) -> bool {
        self.contact_path.lanes()
    }

    /// Particle indices in id order (index of particle with id k is `order[k]`).
    pub fn index_of_id(&self) -> Vec<usize> {
        let mut out = vec![0; self.len()];
        for (i, &id) in self.particles.id.iter().enumerate() {
            out[id as usize] = i;
        }
        out
    }
}

/// The contact forces of one chunk (see [`DemSolver::forces_then_with`]): in the even colour
/// (`colour` 0), first gravity into the forces of the chunk and the next one and zero torques;
/// then, per block of [`STAGE`] particles, in three stages so that the sqrt and divisions of
/// independent contacts overlap (one contact is a long chain of them): which entries touch,
/// their geometry, then per particle in entry order the contact law and the force into both
/// particles. With `lanes` the last two stages are [`lane_stages`] (the law 8 contacts at a
/// time, same bits). `job.t` collects sum n x F_t; [`Finish`] scales it by the radius.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn contact_chunk<L: ContactLaw>(
    [law, wall_law]: [&L; 2],
    p: &Particles,
    params: &DemParams,
    start: &[u32],
    js: &[u32],
    keys: &[u32],
    cs: &[usize],
    job: &mut ChunkJob,
    colour: usize,
    lanes: bool,
) -> ChunkOut {
    let init = colour == 0;
    let c = job.c;
    let (x, v, w) = (&*job.x, &*job.v, &*job.w);
    let (f, t, xi, touch) = (&mut *job.f, &mut *job.t, &mut *job.xi, &mut *job.touch);
    let (dt, size, g) = (params.dt, params.size, params.gravity);
    let (p0, p1) = (cs[c], cs[c + 1]);
    let ebase = start[p0] as usize;
    if init {
        for (k, (fk, tk)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
            *fk = scale(g, p.mass[p0 + k]);
            *tk = [0.0; 3];
        }
    }
    let mut out = ChunkOut::default();
    // (1/m_i + 1/m_j, m_eff, pair constants) of the last contact.
    let mut memo = (f64::NAN, 0.0, law.pair(1.0));
    let mut ck: Vec<u32> = Vec::new();
    let (mut ci, mut cj): (Vec<u32>, Vec<u32>) = Default::default();
    let mut lane_out = LaneOut::default();
    // One particle size (masses equal) shares one set of pair constants: the scalar memo's.
    let inv = &p.inv_mass[p0..p0 + x.len()];
    let uniform = (lanes && !inv.is_empty() && inv.iter().all(|&a| a == inv[0]))
        .then(|| law.pair(1.0 / (inv[0] + inv[0])));
    let mut cstart: Vec<usize> = Vec::with_capacity(STAGE + 1);
    let mut geo: Vec<Geo> = Vec::new();
    for i0 in (p0..p1).step_by(STAGE) {
        let i1 = (i0 + STAGE).min(p1);
        // Stage 1: the touching entries, per particle in entry order, found without a branch on
        // it (about half of the entries within the skin do not touch); the others lose history.
        cstart.clear();
        let (eb0, eb1) = (start[i0] as usize, start[i1] as usize);
        ck.resize(eb1 - eb0, 0);
        if lanes {
            ci.resize(eb1 - eb0, 0);
            cj.resize(eb1 - eb0, 0);
        }
        let mut nc = 0;
        for i in i0..i1 {
            cstart.push(nc);
            let (s, e) = (start[i] as usize, start[i + 1] as usize);
            let xi_i = x[i - p0];
            let ri = 0.5 * p.diameter[i];
            let ents = js[s..e]
                .iter()
                .zip(&mut xi[s - ebase..e - ebase])
                .zip(&mut touch[s - ebase..e - ebase]);
            for (k, ((&jj, h), tch)) in (s..e).zip(ents) {
                let touching = if jj < WALL_KEY0 {
                    let j = jj as usize;
                    let rs = ri + 0.5 * p.diameter[j];
                    norm2(sub(x[j - p0], xi_i)) < rs * rs
                } else {
                    let w = (jj - WALL_KEY0) as usize;
                    let a = w / 2;
                    let gap = if w.is_multiple_of(2) {
                        xi_i[a]
                    } else {
                        size[a] - xi_i[a]
                    };
                    gap < ri
                };
                // One that stopped touching loses its spring (rare per entry, so the branch
                // predicts well); the others are +0 already (`touch` is 0 only then).
                if *tch > touching as u8 {
                    *h = [0.0; 3];
                }
                *tch = touching as u8;
                // Branch-free compaction: always write, advance only if touching.
                ck[nc] = k as u32;
                if lanes {
                    // A wall's lane takes the particle itself as its partner (stage 2 redoes it).
                    let jl = if jj < WALL_KEY0 { jj as usize } else { i };
                    (ci[nc], cj[nc]) = ((i - p0) as u32, (jl - p0) as u32);
                }
                nc += touching as usize;
            }
        }
        cstart.push(nc);
        ck.truncate(nc);
        if lanes {
            lane_stages(
                [law, wall_law],
                p,
                params,
                [js, keys],
                [&ck, &ci[..nc], &cj[..nc]],
                uniform,
                [i0, i1, p0, ebase],
                &cstart,
                [x, v, w],
                [&mut *f, &mut *t, &mut *xi],
                &mut lane_out,
                &mut out,
            );
            continue;
        }
        // Stage 2: contact geometry (normal, overlap, relative contact velocity).
        geo.clear();
        for i in i0..i1 {
            let xi_i = x[i - p0];
            let vi = v[i - p0];
            let wi = w[i - p0];
            let ri = 0.5 * p.diameter[i];
            let inv_i = p.inv_mass[i];
            for &k in &ck[cstart[i - i0]..cstart[i - i0 + 1]] {
                let jj = js[k as usize];
                geo.push(if jj < WALL_KEY0 {
                    let j = jj as usize;
                    let dvec = sub(x[j - p0], xi_i);
                    let rj = 0.5 * p.diameter[j];
                    let rs = ri + rj;
                    let dist = norm2(dvec).sqrt();
                    let nrm = scale(dvec, 1.0 / dist);
                    let rw = axpy(scale(wi, ri), rj, w[j - p0]);
                    let vrel = add(sub(vi, v[j - p0]), cross(rw, nrm));
                    (
                        nrm,
                        rs - dist,
                        vrel,
                        inv_i + p.inv_mass[j],
                        2.0 * ri.min(rj),
                    )
                } else {
                    let wn = (jj - WALL_KEY0) as usize;
                    let (nrm, overlap, vrel) = wall_geometry(wn, [xi_i, vi, wi], ri, size);
                    (nrm, overlap, vrel, inv_i, 2.0 * ri)
                });
            }
        }
        // Stage 3: per particle in order, the contact law of its contacts in entry order, each
        // force into both partners.
        for i in i0..i1 {
            let mut fs = f[i - p0];
            let mut ts = t[i - p0];
            for q in cstart[i - i0]..cstart[i - i0 + 1] {
                let k = ck[q] as usize;
                let (nrm, overlap, vrel, inv_sum, _) = geo[q];
                if inv_sum != memo.0 {
                    let m_eff = 1.0 / inv_sum;
                    memo = (inv_sum, m_eff, law.pair(m_eff));
                }
                let ci = ContactInput::new(nrm, overlap, vrel, memo.1, dt);
                let jj = js[k];
                let l = if jj < WALL_KEY0 { law } else { wall_law };
                let (f_n, f_t) = l.force_pair(&ci, &memo.2, &mut xi[k - ebase]);
                let (fc, cc) = resultant(f_n, f_t, nrm);
                fs = add(fs, fc);
                ts = add(ts, cc);
                into_partner(jj, p0, [fc, cc], [&mut *f, &mut *t], &mut out);
                let (overlap, d_min) = (geo[q].1, geo[q].4);
                worst_overlap(&mut out, overlap, d_min, [p.id[i], keys[k]]);
            }
            f[i - p0] = fs;
            t[i - p0] = ts;
        }
    }
    out
}

/// Unit normal (an axis, out of the box), overlap and contact-point velocity of a particle at
/// `xi_i` with velocity `vi`, spin `wi` and radius `ri` against wall `wn` (x_min, x_max, y_min,
/// ...) of a box of `size`.
#[inline(always)]
fn wall_geometry(wn: usize, [xi_i, vi, wi]: [V3; 3], ri: f64, size: V3) -> (V3, f64, V3) {
    let a = wn / 2;
    let (gap, sign) = if wn.is_multiple_of(2) {
        (xi_i[a], -1.0)
    } else {
        (size[a] - xi_i[a], 1.0)
    };
    let mut nrm = [0.0; 3];
    nrm[a] = sign;
    let rw = scale(wi, ri);
    (nrm, ri - gap, add(vi, cross(rw, nrm)))
}

/// The reaction of a contact's force on i, `fc`, and its n x F_t, `cc`, on the partner `jj`
/// (a particle at local index jj - p0, or a wall).
#[inline(always)]
fn into_partner(jj: u32, p0: usize, [fc, cc]: [V3; 2], [f, t]: [&mut [V3]; 2], out: &mut ChunkOut) {
    if jj < WALL_KEY0 {
        let j = jj as usize - p0;
        f[j] = sub(f[j], fc);
        t[j] = add(t[j], cc);
    } else {
        let w = (jj - WALL_KEY0) as usize;
        out.wall[w] = sub(out.wall[w], fc);
    }
}

/// Keep the largest overlap / d_min with its (particle id, partner key). The division only
/// near a new maximum: overlap/d > worst implies, with correctly rounded operations,
/// overlap > worst d (1 - 1e-12).
#[inline(always)]
fn worst_overlap(out: &mut ChunkOut, overlap: f64, d_min: f64, [id, key]: [u32; 2]) {
    if overlap > out.worst.0 * d_min * (1.0 - 1e-12) {
        let ratio = overlap / d_min;
        if ratio > out.worst.0 {
            out.worst = (ratio, id, key);
        }
    }
}

/// Stages 2-3 of [`contact_chunk`] for one block with the contact law lane by lane
/// ([`super::batch`], vectorised with AVX-512): the particle-particle contacts in one loop, then
/// each wall contact as in the scalar stages, then per particle in entry order each force
/// into both partners. Same arithmetic, same order of the sums: the scalar stages' bits.
#[allow(clippy::too_many_arguments)]
fn lane_stages<L: ContactLaw>(
    [law, wall_law]: [&L; 2],
    p: &Particles,
    params: &DemParams,
    [js, keys]: [&[u32]; 2],
    [ck, ci, cj]: [&[u32]; 3],
    pair: Option<L::Pair>,
    [i0, i1, p0, ebase]: [usize; 4],
    cstart: &[usize],
    [x, v, w]: [&[V3]; 3],
    [f, t, xi]: [&mut [V3]; 3],
    lo: &mut LaneOut,
    out: &mut ChunkOut,
) {
    let m = x.len();
    let (dt, size) = (params.dt, params.size);
    let inv = &p.inv_mass[p0..p0 + m];
    let src = LaneSource {
        x,
        v,
        w,
        diameter: &p.diameter[p0..p0 + m],
        inv_mass: inv,
        xi,
        entry0: ebase,
        dt,
    };
    contact_lanes(law, src, [ci, cj, ck], pair, lo);
    // The wall contacts one at a time (their normal is an axis), as in the scalar stages.
    let mut memo = (f64::NAN, 0.0, law.pair(1.0));
    for (q, &k) in ck.iter().enumerate() {
        let jj = js[k as usize];
        if jj < WALL_KEY0 {
            continue;
        }
        let k = k as usize;
        let il = ci[q] as usize;
        let i = il + p0;
        let ri = 0.5 * p.diameter[i];
        let wn = (jj - WALL_KEY0) as usize;
        let (nrm, overlap, vrel) = wall_geometry(wn, [x[il], v[il], w[il]], ri, size);
        let inv_i = p.inv_mass[i];
        if inv_i != memo.0 {
            let m_eff = 1.0 / inv_i;
            memo = (inv_i, m_eff, law.pair(m_eff));
        }
        let c = ContactInput::new(nrm, overlap, vrel, memo.1, dt);
        let mut s = xi[k - ebase];
        let (f_n, f_t) = wall_law.force_pair(&c, &memo.2, &mut s);
        let (fc, cc) = resultant(f_n, f_t, nrm);
        for a in 0..3 {
            (lo.fc[a][q], lo.cc[a][q], lo.xi[a][q]) = (fc[a], cc[a], s[a]);
        }
        (lo.overlap[q], lo.d_min[q]) = (overlap, 2.0 * ri);
    }
    for i in i0..i1 {
        let mut fs = f[i - p0];
        let mut ts = t[i - p0];
        let (q0, q1) = (cstart[i - i0], cstart[i - i0 + 1]);
        for (q, &k) in (q0..q1).zip(&ck[q0..q1]) {
            let k = k as usize;
            let (fc, cc, s) = lo.get(q);
            xi[k - ebase] = s;
            fs = add(fs, fc);
            ts = add(ts, cc);
            into_partner(js[k], p0, [fc, cc], [&mut *f, &mut *t], out);
            worst_overlap(out, lo.overlap[q], lo.d_min[q], [p.id[i], keys[k]]);
        }
        f[i - p0] = fs;
        t[i - p0] = ts;
    }
}
