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
//!
//! One stage per file (private modules; the public items are re-exported here):
//! * `params`: [`DemParams`] from a scene, the overlap limit, the scene's contact time.
//! * `forces`: the force pass (two colours of chunks, the job scheduler, the reductions).
//! * `contacts`: one chunk's contact forces (touch test, geometry, law; lane by lane or not).
//! * `integration`: the per-particle finish of the force pass, kick and drift, one DEM step.
//! * `stencils`: the kernel stencils cache, gathering and spreading, the porosity.
//! * `coupling_map`: gas at the particles, the coupling fields for the gas.
//! * `heat_step`: the particles' temperature step, enthalpy.
//! * this file: [`DemSolver`], its construction, the neighbour list and a communication step.

mod contacts;
mod coupling_map;
mod forces;
mod heat_step;
mod integration;
mod params;
mod stencils;
mod window;
mod window_rebuild;

pub use coupling_map::GasAtParticles;
pub use params::{scene_contact_time, tenth_tc_substeps, DemParams, MAX_OVERLAP_RATIO};
pub use window::{chunk_work, partition, partition_by_work, Part};
pub(crate) use window::{PassOut, WindowCtx};

use crate::batch::ContactPath;
use crate::coupling::{GasFields, Kernel};
use crate::drag::FrozenDrag;
use crate::isa::ForceIsa;
use crate::neighbour::{NeighbourList, SearchBox};
use crate::particles::Particles;
use crate::vec3::V3;
use crate::DemError;
use hotbed_model::scene::{Scene, Skips};
use hotbed_stages::Stage;
use integration::outside;
use serde::{Deserialize, Serialize};
use stencils::Stencils;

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
    /// This rank's share of a decomposed run ([`crate::cluster`]); None: the whole state.
    #[serde(skip)]
    pub(crate) window: Option<Box<WindowCtx>>,
    /// The tag of the decomposed run's collection this state came from (rank 0: the ranks'
    /// windows still hold it while the tags agree; a copy keeps the tag of its moment).
    #[serde(skip)]
    sync: SyncTag,
    /// The coupling fields a decomposed run's ranks mapped with the last step.
    #[serde(skip)]
    precomputed: window::PrecomputedSlot,
}

/// A tag that takes no part in comparisons of states.
#[derive(Clone, Copy, Debug, Default)]
struct SyncTag(Option<u64>);

impl PartialEq for SyncTag {
    fn eq(&self, _: &SyncTag) -> bool {
        true
    }
}

impl DemSolver {
    /// A solver for `scene` with the given particles (from [`crate::bed`]).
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
            window: None,
            sync: SyncTag::default(),
            precomputed: Default::default(),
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
        self.precomputed = Default::default();
        let g = self.search_box();
        let perm = self.list.rebuild(&mut self.particles, &g);
        self.moved = None;
        self.gas.permute(&perm);
        if self.heat_rate.len() == perm.len() {
            self.heat_rate = perm.iter().map(|&k| self.heat_rate[k as usize]).collect();
        }
    }

    fn maybe_rebuild(&mut self) {
        let decomposed = self.window.is_some();
        let rebuild = |s: &mut DemSolver| {
            if decomposed {
                hotbed_stages::time(Stage::NeighbourRebuild, || s.distributed_rebuild());
            } else {
                s.rebuild();
            }
        };
        if !self.skips.half_skin_rebuild {
            rebuild(self);
            return;
        }
        // Decomposed: `moved` is the ranks' reduced flag, and the check runs on all of them.
        let moved = match self.moved.take() {
            Some(m) if self.list.x_ref.len() == self.particles.len() => m,
            _ if decomposed => self.window_needs_rebuild(),
            _ => self.list.needs_rebuild(&self.particles, self.params.skin),
        };
        if moved {
            rebuild(self);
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
        self.precomputed = Default::default();
        self.clear_stop();
        let t0 = self.time;
        match gas {
            Some(gas) => self.heat_particles(gas, h),
            None => self.gas = GasAtParticles::default(),
        }
        self.heat_rate_valid = false;
        for k in 0..nsub {
            if let Some(why) = self.window_stop(stop) {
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

    /// How the force pass runs the contact law (default [`ContactPath::Auto`]: lane by lane
    /// where the CPU has AVX-512); results are the same bits.
    pub fn set_contact_path(&mut self, path: ContactPath) {
        self.contact_path = path;
    }

    /// Which compiled copy of the force pass runs (default [`ForceIsa::Auto`]: x86-64-v3 where
    /// the CPU has it, [`crate::isa`]); results are the same bits.
    pub fn set_force_isa(&mut self, isa: ForceIsa) {
        self.force_isa = isa;
    }

    /// The force pass's instruction set as set by [`DemSolver::set_force_isa`].
    pub fn force_isa(&self) -> ForceIsa {
        self.force_isa
    }

    /// Whether the heat rates of the last coupling fields are the ones in use.
    pub(crate) fn heat_rate_valid(&self) -> bool {
        self.heat_rate_valid
    }

    /// The tag of the decomposed run's collection this state came from ([`crate::cluster`]).
    pub(crate) fn sync_tag(&self) -> Option<u64> {
        self.sync.0
    }

    pub(crate) fn set_sync_tag(&mut self, tag: u64) {
        self.sync = SyncTag(Some(tag));
    }

    /// The contact path as set by [`DemSolver::set_contact_path`].
    pub fn contact_path(&self) -> ContactPath {
        self.contact_path
    }

    /// Whether the force pass runs the contact law's lane stages ([`crate::batch`]).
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
