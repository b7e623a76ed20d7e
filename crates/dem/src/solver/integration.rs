//! Integration: what the force pass does to each particle once its force is known ([`After`],
//! [`Finish`]: gas and damping forces, torque, then the kick and drift), the separate
//! kick-drift pass of velocity Verlet, and one DEM step (Euler or velocity Verlet, the
//! neighbour-list check, the fused next-step drift) with the sub-step count of a communication
//! step.

use super::contacts::ChunkJob;
use super::coupling_map::GasAtParticles;
use super::{DemSolver, PassOut};
use crate::drag::DragModel;
use crate::neighbour::BLOCK;
use crate::particles::Particles;
use crate::vec3::*;
use crate::DemError;
use hotbed_model::scene::Integrator;
use hotbed_stages::Stage;
use rayon::prelude::*;
use std::f64::consts::PI;

/// What the force pass does to each particle once its force is known.
#[derive(Clone, Copy, Debug)]
pub(super) enum After {
    Nothing,
    /// v += F/m h, w += T/I h.
    Kick(f64),
    /// Kick by h, then x += v h (symplectic Euler).
    KickDrift(f64),
    /// Velocity Verlet: the closing kick by h of this step, then already the next step's
    /// opening kick by h and drift x += v dt (same arithmetic as the two passes apart).
    KickKickDrift(f64, f64),
}

/// The per-particle end of the force pass: gas and damping forces, torque = r sum n x F_t, and
/// the integrator's update.
pub(super) struct Finish<'a> {
    pub(super) after: After,
    pub(super) gas: &'a GasAtParticles,
    pub(super) drag: DragModel,
    pub(super) damping: f64,
    /// (skin/2)^2 \[m2\].
    pub(super) lim: f64,
    pub(super) size: V3,
    pub(super) x_ref: &'a [V3],
}

impl Finish<'_> {
    /// Finish the first `count` particles of `job` (global index `lo + k`); the first that left
    /// the box and whether one moved more than skin/2 since the list build.
    #[inline(always)]
    pub(super) fn apply(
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

/// Whether centre `x` lies outside the box [0, size] (NaN counts as outside).
#[inline]
pub(super) fn outside(x: V3, size: V3) -> bool {
    (0..3).any(|a| !(x[a] >= 0.0 && x[a] <= size[a]))
}

impl DemSolver {
    /// The error for the particle (id, position) that left the box.
    fn escaped(&self, (id, x): (u32, V3)) -> DemError {
        DemError::Escaped(format!(
            "t = {:.9} s: particle {} left the box at ({:.6e}, {:.6e}, {:.6e}) m",
            self.time + self.params.dt,
            id,
            x[0],
            x[1],
            x[2]
        ))
    }

    /// v += F/m h, w += T/I h, then x += v dt for every particle (one pass); the first particle
    /// outside the box, if any.
    fn kick_drift(&mut self, h: f64, dt: f64) -> Option<(u32, V3)> {
        let i = hotbed_stages::time(Stage::Integration, || self.kick_drift_now(h, dt));
        let lo = self.window.as_ref().map_or(0, |w| w.part().lo);
        let p = &self.particles;
        let found = self.reduce_pass(PassOut {
            escaped: i.map(|i| (lo + i, p.id[i], p.x[i])),
            ..PassOut::default()
        });
        self.exchange_ghosts();
        found.escaped.map(|(_, id, x)| (id, x))
    }

    /// The kick-drift of the owned particles (all of them when not decomposed).
    fn kick_drift_now(&mut self, h: f64, dt: f64) -> Option<usize> {
        let size = self.params.size;
        let own = self.local().owned;
        let p = &mut self.particles;
        let (f, t, im, ii) = (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia);
        let o0 = own.start;
        p.x[own.clone()]
            .par_chunks_mut(BLOCK)
            .zip(p.v[own.clone()].par_chunks_mut(BLOCK))
            .zip(p.w[own].par_chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, ((xb, vb), wb))| {
                let mut out = None;
                for k in 0..xb.len() {
                    let i = o0 + b * BLOCK + k;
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
    pub(super) fn step_with(&mut self, fuse_next: bool) -> Result<(), DemError> {
        let dt = self.params.dt;
        if self.all_fixed && self.skips.fixed_particles {
            self.time += dt;
            self.steps += 1;
            return Ok(());
        }
        match self.params.integrator {
            Integrator::Euler => {
                self.maybe_rebuild();
                let escaped = self.forces_then(After::KickDrift(dt))?;
                self.exchange_ghosts();
                if let Some(i) = escaped {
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
                    self.exchange_ghosts();
                    self.drifted = true;
                    if let Some(i) = escaped {
                        self.time += dt;
                        self.steps += 1;
                        return Err(self.escaped(i));
                    }
                } else {
                    self.forces_then(After::Kick(0.5 * dt))?;
                    self.exchange_ghosts();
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
}
