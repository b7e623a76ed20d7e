//! The contact law of a block's touching particle-particle contacts lane by lane (SIMD), on CPUs
//! with AVX-512; the force pass keeps its scalar stages everywhere else ([`ContactPath`]: the
//! lane stages can also run without AVX-512, unvectorised, so the tests check them on any CPU).
//!
//! One loop over the contacts reads both partners by index (vector gathers), computes the
//! geometry and the law without branches ([`ContactLaw::force_lane`]) and writes the force on i,
//! n x F_t, the new spring, the overlap and the smaller diameter per contact into arrays
//! ([`LaneOut`]); the force pass then adds them to both partners in entry order as before.
//!
//! Lane-wise add, multiply, divide and square root are IEEE operations rounded the same in a
//! vector register as in a scalar one, and nothing here is fused into an FMA, so the lanes give
//! the bits of the scalar path (`tests/dem_parallel.rs` checks it on random contacts, and the
//! solver's state hash is unchanged).

use super::contact_law::ContactLaw;
use super::vec3::{add, axpy, cross, dot, scale, V3};

/// Per-contact results of the lanes (index q of the block's touching entries).
#[derive(Clone, Debug, Default)]
pub struct LaneOut {
    /// Force on i, F_t - F_n n \[N\].
    pub fc: [Vec<f64>; 3],
    /// n x F_t \[N\] (the torque on i over r_i).
    pub cc: [Vec<f64>; 3],
    /// The updated tangential spring \[m\].
    pub xi: [Vec<f64>; 3],
    /// Overlap r_i + r_j - |x_j - x_i| \[m\].
    pub overlap: Vec<f64>,
    /// The smaller diameter \[m\].
    pub d_min: Vec<f64>,
}

impl LaneOut {
    /// Make room for `n` contacts.
    pub fn reserve(&mut self, n: usize) {
        if self.overlap.len() < n {
            let arrays = [&mut self.overlap, &mut self.d_min]
                .into_iter()
                .chain(&mut self.fc)
                .chain(&mut self.cc)
                .chain(&mut self.xi);
            for a in arrays {
                a.resize(n, 0.0);
            }
        }
    }

    /// (force on i, n x F_t, spring) of contact q.
    #[inline(always)]
    pub fn get(&self, q: usize) -> (V3, V3, V3) {
        let at = |a: &[Vec<f64>; 3]| [a[0][q], a[1][q], a[2][q]];
        (at(&self.fc), at(&self.cc), at(&self.xi))
    }
}

/// One contact's geometry: unit normal n from i to j, overlap and relative velocity of the
/// contact point of i, from x_j - x_i, v_i - v_j, r_i w_i + r_j w_j and r_i + r_j (the scalar
/// force pass's arithmetic, in its order).
#[inline(always)]
pub fn geometry(d: V3, vd: V3, rw: V3, rs: f64) -> (V3, f64, V3) {
    let dist = dot(d, d).sqrt();
    let n = scale(d, 1.0 / dist);
    (n, rs - dist, add(vd, cross(rw, n)))
}

/// The force on i and n x F_t from the law's (F_n, F_t).
#[inline(always)]
pub fn resultant(f_n: f64, f_t: V3, n: V3) -> (V3, V3) {
    (axpy(f_t, -f_n, n), cross(n, f_t))
}

/// Where the lanes read: a force chunk's particles (local index, as `x`, `v`, `w`) and its
/// entries' springs.
#[derive(Clone, Copy)]
pub struct LaneSource<'a> {
    pub x: &'a [V3],
    pub v: &'a [V3],
    pub w: &'a [V3],
    pub diameter: &'a [f64],
    pub inv_mass: &'a [f64],
    pub xi: &'a [V3],
    /// Index of the entry at `xi[0]`.
    pub entry0: usize,
    pub dt: f64,
}

/// How the force pass runs the contact law ([`crate::solver::DemSolver::set_contact_path`]).
/// Every path gives the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ContactPath {
    /// Lane by lane where the CPU has AVX-512F, else one contact at a time (the default).
    #[default]
    Auto,
    /// One contact at a time.
    Scalar,
    /// Lane by lane on any CPU: vectorised where it has AVX-512F, else the same loop compiled
    /// for the baseline target (no faster than scalar; it lets the tests check the lane
    /// stages' bits on every CPU).
    Lanes,
}

impl ContactPath {
    /// Whether the force pass takes the lane stages on this CPU.
    pub fn lanes(self) -> bool {
        match self {
            ContactPath::Auto => has_lanes(),
            ContactPath::Scalar => false,
            ContactPath::Lanes => true,
        }
    }

    /// Short name: `scalar`, `lanes` (AVX-512) or `lanes-base` (the lanes' loop without it).
    pub fn label(self) -> &'static str {
        match (self.lanes(), has_lanes()) {
            (false, _) => "scalar",
            (true, true) => "lanes",
            (true, false) => "lanes-base",
        }
    }
}

/// Contacts of particles `i[q]` and `j[q]` (local indices) with spring entry `k[q]`, by
/// the law's [`ContactLaw::force_lane`], into `out`. With `pair` the pair constants of every
/// contact (one particle size); without, computed per contact. Vectorised where the CPU has
/// AVX-512F ([`has_lanes`]), else the same loop for the baseline target (the same bits).
pub fn contact_lanes<L: ContactLaw>(
    law: &L,
    src: LaneSource,
    idx: [&[u32]; 3],
    pair: Option<L::Pair>,
    out: &mut LaneOut,
) {
    let n = idx[0].len();
    out.reserve(n);
    let LaneOut {
        fc: [f0, f1, f2],
        cc: [c0, c1, c2],
        xi: [s0, s1, s2],
        overlap,
        d_min,
    } = out;
    #[cfg(target_arch = "x86_64")]
    if has_lanes() {
        // SAFETY: the CPU has AVX-512F (checked above).
        unsafe {
            lanes_avx512(
                law, src, idx, pair, f0, f1, f2, c0, c1, c2, s0, s1, s2, overlap, d_min,
            )
        };
        return;
    }
    lanes_base(
        law, src, idx, pair, f0, f1, f2, c0, c1, c2, s0, s1, s2, overlap, d_min,
    )
}

/// [`lanes_loop`] with each output a separate `&mut` argument, so that the compiler knows no
/// store aliases a load (what lets it vectorise); compiled with the given attributes.
macro_rules! flat_lanes {
    ($(#[$attr:meta])* $name:ident) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        fn $name<L: ContactLaw>(
            law: &L,
            src: LaneSource,
            idx: [&[u32]; 3],
            pair: Option<L::Pair>,
            f0: &mut [f64],
            f1: &mut [f64],
            f2: &mut [f64],
            c0: &mut [f64],
            c1: &mut [f64],
            c2: &mut [f64],
            s0: &mut [f64],
            s1: &mut [f64],
            s2: &mut [f64],
            overlap: &mut [f64],
            d_min: &mut [f64],
        ) {
            lanes_loop(
                law,
                src,
                idx,
                pair,
                [f0, f1, f2],
                [c0, c1, c2],
                [s0, s1, s2],
                [overlap, d_min],
            )
        }
    };
}

// The loop vectorised for AVX-512F.
flat_lanes!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    lanes_avx512
);
// The same loop for the baseline target (no AVX-512: `ContactPath::Lanes` only).
flat_lanes!(lanes_base);

/// Whether [`contact_lanes`] can run here.
pub fn has_lanes() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The loop of [`contact_lanes`]: no branches and no bounds checks (indices clamped into
/// their slices, which they are in already), so that it vectorises with gathers.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn lanes_loop<L: ContactLaw>(
    law: &L,
    src: LaneSource,
    [ii, jj, kk]: [&[u32]; 3],
    pair: Option<L::Pair>,
    [f0, f1, f2]: [&mut [f64]; 3],
    [c0, c1, c2]: [&mut [f64]; 3],
    [s0, s1, s2]: [&mut [f64]; 3],
    [overlap, d_min]: [&mut [f64]; 2],
) {
    use super::contact_law::ContactInput;
    use super::vec3::sub;
    let n = ii.len();
    let (jj, kk) = (&jj[..n], &kk[..n]);
    let (f0, f1, f2, c0, c1, c2) = (
        &mut f0[..n],
        &mut f1[..n],
        &mut f2[..n],
        &mut c0[..n],
        &mut c1[..n],
        &mut c2[..n],
    );
    let (s0, s1, s2) = (&mut s0[..n], &mut s1[..n], &mut s2[..n]);
    let (overlap, d_min) = (&mut overlap[..n], &mut d_min[..n]);
    let m = src.x.len().min(src.v.len()).min(src.w.len());
    let m = m.min(src.diameter.len()).min(src.inv_mass.len());
    let ne = src.xi.len();
    // A contact has two particles and a spring entry, so both are there whenever n > 0.
    debug_assert!(
        n == 0 || (m > 0 && ne > 0),
        "contacts without particles or entries"
    );
    if m == 0 || ne == 0 {
        return;
    }
    for q in 0..n {
        let (i, j) = ((ii[q] as usize).min(m - 1), (jj[q] as usize).min(m - 1));
        let k = (kk[q] as usize).wrapping_sub(src.entry0).min(ne - 1);
        let (ri, rj) = (0.5 * src.diameter[i], 0.5 * src.diameter[j]);
        let rw = axpy(scale(src.w[i], ri), rj, src.w[j]);
        let (nrm, ov, vrel) = geometry(
            sub(src.x[j], src.x[i]),
            sub(src.v[i], src.v[j]),
            rw,
            ri + rj,
        );
        let inv_sum = src.inv_mass[i] + src.inv_mass[j];
        let m_eff = 1.0 / inv_sum;
        let pq = match pair {
            Some(p) => p,
            None => law.pair(m_eff),
        };
        let c = ContactInput::new(nrm, ov, vrel, m_eff, src.dt);
        let (f_n, f_t, s) = law.force_lane(&c, &pq, src.xi[k]);
        let (f, t) = resultant(f_n, f_t, nrm);
        (f0[q], f1[q], f2[q]) = (f[0], f[1], f[2]);
        (c0[q], c1[q], c2[q]) = (t[0], t[1], t[2]);
        (s0[q], s1[q], s2[q]) = (s[0], s[1], s[2]);
        overlap[q] = ov;
        d_min[q] = 2.0 * ri.min(rj);
    }
}
