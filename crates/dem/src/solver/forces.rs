//! The force pass: the chunks of the neighbour list in two colours (even chunks in parallel,
//! then odd ones), each job the contact forces of its chunk ([`super::contacts`]) and then the
//! finish of the particles it completes ([`super::integration::Finish`]); the job scheduler that
//! keeps the threads awake between the colours; the pass's reductions (wall forces, worst
//! overlap, escapes). The same bits for any thread count.

use super::contacts::{contact_chunk, ChunkJob, ChunkOut};
use super::integration::{After, Finish};
use super::params::{DemParams, MAX_OVERLAP_RATIO};
use super::{DemSolver, PassOut};
use crate::contact::ContactModel;
use crate::contact_law::ContactLaw;
use crate::neighbour::WALL_KEY0;
use crate::particles::Particles;
use crate::vec3::{add, V3};
use crate::DemError;
use hotbed_stages::Stage;
use rayon::prelude::*;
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
    /// Whether a job finishes the particles it completes (not in a window of a decomposed
    /// run: there the owned particles are finished after both colours).
    finish_in_job: bool,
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
            _ if !self.finish_in_job => 0,
            (0, 0) => cs[1] - cs[0],
            (0, _) => 0,
            _ => job.f.len(),
        };
        let (escaped, moved) = self.fin.apply(self.p, cs[c], &mut job, end);
        out.escaped = escaped;
        out.moved = moved;
        (c, out)
    }

    /// [`ForceTask::run`] compiled for x86-64-v3 ([`crate::isa`]).
    ///
    /// # Safety
    /// The CPU must have AVX2, FMA, BMI1, BMI2, LZCNT and MOVBE ([`crate::isa::has_v3`]).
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

impl DemSolver {
    /// Evaluate all forces and torques at the current positions and velocities.
    pub fn compute_forces(&mut self) -> Result<(), DemError> {
        self.forces_then(After::Nothing).map(|_| ())
    }

    /// Forces, then the integrator's update of each particle in the same pass.
    pub(super) fn forces_then(&mut self, after: After) -> Result<Option<(u32, V3)>, DemError> {
        hotbed_stages::time(Stage::ForcePass, || match self.params.contact.clone() {
            ContactModel::LinearSpringDashpot(law) => {
                self.forces_then_with(&law, &law.wall_law(), after)
            }
            ContactModel::LiggghtsHistory(law) => {
                self.forces_then_with(&law, &law.wall_law(), after)
            }
        })
    }

    /// The force pass, chunk by chunk (see [`crate::neighbour`]): the even chunks in parallel,
    /// then the odd ones; each pair force goes to both particles at once (Newton's third law) in
    /// the chunk's fixed order. A chunk is finished (gas and damping forces, then `after`: kick
    /// or kick + drift) by the job that completes its force, while its data is still in cache:
    /// chunk 0 by its own even job, every other chunk by the odd job of itself or of the chunk
    /// before it (nothing reads it after that job). The order of every sum is fixed by the
    /// chunks, so the result does not depend on the number of threads.
    ///
    /// An overlap beyond [`MAX_OVERLAP_RATIO`] is reported after the step (the particles have
    /// moved; [`crate::unit::DemUnit`] restores its copy of the state on any error).
    fn forces_then_with<L: ContactLaw + Sync>(
        &mut self,
        law: &L,
        wall_law: &L,
        after: After,
    ) -> Result<Option<(u32, V3)>, DemError> {
        let n = self.particles.len();
        let local = self.local();
        let decomposed = self.window.is_some();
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
            // A window runs the jobs of its own chunks and of the ghost chunk before them, each
            // in its global colour.
            let own: Vec<usize> = local
                .jobs
                .clone()
                .filter(|c| (c + local.parity) % 2 == colour)
                .collect();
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
                finish_in_job: !decomposed,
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
        let mut escaped = None;
        let mut moved = false;
        if decomposed {
            // The owned particles, complete now (nothing reads them in this pass any more).
            let o = local.owned.clone();
            let mut job = ChunkJob {
                c: 0,
                x: &mut x[o.clone()],
                v: &mut v[o.clone()],
                w: &mut w[o.clone()],
                f: &mut force[o.clone()],
                t: &mut torque[o.clone()],
                xi: &mut [],
                touch: &mut [],
            };
            (escaped, moved) = fin.apply(&self.particles, o.start, &mut job, o.len());
        }
        let p = &mut self.particles;
        (p.x, p.v, p.w, p.force, p.torque) = (x, v, w, force, torque);
        self.list.x_ref = x_ref;
        let mut wall = [[0.0; 3]; 6];
        let mut worst3 = (0.0, u32::MAX, u32::MAX);
        if let Some(ctx) = self.window.as_mut() {
            ctx.chunk_walls = outs[local.owned_chunks.clone()]
                .iter()
                .map(|o| o.wall)
                .collect();
        }
        for o in &outs[local.owned_chunks.clone()] {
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
        let lo = self.window.as_ref().map_or(0, |w| w.part().lo);
        let found = self.reduce_pass(PassOut {
            escaped: escaped.map(|i| (lo + i, self.particles.id[i], self.particles.x[i])),
            moved,
            worst: worst3,
            stop: false,
        });
        let escaped = found.escaped.map(|(_, id, x)| (id, x));
        let (moved, worst3) = (found.moved, found.worst);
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
}
