//! The contact forces of one force chunk (the first part of the force pass, [`super::forces`]):
//! gravity, then per block of particles which entries touch, their geometry (particle-particle
//! and particle-wall) and the contact law, each pair force into both partners; with lanes the
//! law runs 8 contacts at a time ([`crate::batch`], the same bits). Also what a chunk's job holds
//! ([`ChunkJob`]) and finds ([`ChunkOut`]: worst overlap, wall forces).

use super::params::DemParams;
use crate::batch::{contact_lanes, resultant, LaneOut, LaneSource};
use crate::contact_law::{ContactInput, ContactLaw};
use crate::neighbour::WALL_KEY0;
use crate::particles::Particles;
use crate::vec3::*;

/// What one force chunk found: the worst overlap (ratio, particle id, partner key), the force
/// of its particles on each wall, and of the particles it finished the first that left the box
/// and whether one moved more than skin/2 since the list build.
#[derive(Clone, Copy, Debug)]
pub(super) struct ChunkOut {
    pub(super) worst: (f64, u32, u32),
    pub(super) wall: [V3; 6],
    pub(super) escaped: Option<usize>,
    pub(super) moved: bool,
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
pub(super) struct ChunkJob<'a> {
    pub(super) c: usize,
    pub(super) x: &'a mut [V3],
    pub(super) v: &'a mut [V3],
    pub(super) w: &'a mut [V3],
    pub(super) f: &'a mut [V3],
    pub(super) t: &'a mut [V3],
    pub(super) xi: &'a mut [V3],
    pub(super) touch: &'a mut [u8],
}

/// Contact geometry of one touching entry: unit normal, overlap, relative contact velocity,
/// 1/m_i + 1/m_j, smaller diameter.
type Geo = (V3, f64, V3, f64, f64);

/// Particles per stage block of the force loop: their staged contacts (~125 bytes each, ~3 per
/// particle) stay in the L1 cache.
const STAGE: usize = 64;

/// The contact forces of one chunk (see [`super::DemSolver::forces_then_with`]): in the even colour
/// (`colour` 0), first gravity into the forces of the chunk and the next one and zero torques;
/// then, per block of [`STAGE`] particles, in three stages so that the sqrt and divisions of
/// independent contacts overlap (one contact is a long chain of them): which entries touch,
/// their geometry, then per particle in entry order the contact law and the force into both
/// particles. With `lanes` the last two stages are [`lane_stages`] (the law 8 contacts at a
/// time, same bits). `job.t` collects sum n x F_t; [`Finish`] scales it by the radius.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn contact_chunk<L: ContactLaw>(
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
/// ([`crate::batch`], vectorised with AVX-512): the particle-particle contacts in one loop, then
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
