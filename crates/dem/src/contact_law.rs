//! The contact-law interface every law implements: [`ContactInput`], what a law needs to know
//! about one contact, and the [`ContactLaw`] trait (pair constants, force, lane-wise force,
//! contact time). Conventions in [`super::contact`].

use super::vec3::{axpy, dot, V3};

/// What a contact law needs to know about one contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Overlap delta \[m\] (> 0).
    pub overlap: f64,
    /// Approach speed along n \[m/s\].
    pub v_n: f64,
    /// Tangential relative velocity of the contact point \[m/s\].
    pub v_t: V3,
    /// Unit normal from i to its partner.
    pub n: V3,
    /// Effective mass m_i m_j/(m_i + m_j) (a wall: m_i) \[kg\].
    pub m_eff: f64,
    /// Time step \[s\].
    pub dt: f64,
}

impl ContactInput {
    /// The input from the unit normal `n`, the overlap and the relative velocity `vrel` of the
    /// contact point of i (split here into v_n and v_t).
    #[inline(always)]
    pub fn new(n: V3, overlap: f64, vrel: V3, m_eff: f64, dt: f64) -> ContactInput {
        let v_n = dot(vrel, n);
        ContactInput {
            overlap,
            v_n,
            v_t: axpy(vrel, -v_n, n),
            n,
            m_eff,
            dt,
        }
    }
}

/// A contact law: the force on particle i, normal magnitude (> 0 = repulsive) and tangential
/// vector, updating the tangential spring `xi` in place.
pub trait ContactLaw {
    /// Constants of a pair that depend only on its effective mass (damping coefficients); the
    /// force loop reuses them while consecutive contacts share m_eff (always, for one size).
    type Pair: Copy;
    /// The law of particle-wall contacts (its own friction, say); its `pair` must equal this
    /// law's, since the force loop shares one memo of pair constants.
    fn wall_law(&self) -> Self
    where
        Self: Sized;
    fn pair(&self, m_eff: f64) -> Self::Pair;
    /// The force with the pair constants `pair(c.m_eff)`.
    fn force_pair(&self, c: &ContactInput, pair: &Self::Pair, xi: &mut V3) -> (f64, V3);
    /// [`ContactLaw::force_pair`] as a function of the spring, (F_n, F_t, new spring), for the
    /// lane-wise force kernel ([`super::batch`]). A law vectorises by writing it without
    /// branches (selects of values computed either way); it must give force_pair's bits
    /// (`tests/dem_parallel.rs`). This default calls force_pair: right, but not vectorised.
    #[inline(always)]
    fn force_lane(&self, c: &ContactInput, pair: &Self::Pair, xi: V3) -> (f64, V3, V3) {
        let mut s = xi;
        let (f_n, f_t) = self.force_pair(c, pair, &mut s);
        (f_n, f_t, s)
    }
    #[inline(always)]
    fn force(&self, c: &ContactInput, xi: &mut V3) -> (f64, V3) {
        self.force_pair(c, &self.pair(c.m_eff), xi)
    }
    /// Duration of a binary contact for effective mass `m_eff` \[s\] (for the time-step check).
    fn contact_time(&self, m_eff: f64) -> f64;
}
