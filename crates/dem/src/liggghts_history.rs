//! The linear spring-dashpot with LIGGGHTS 3.8's tangential history model (`pair_style gran
//! model hooke/stiffness tangential history`), for comparing with LIGGGHTS on the same contact
//! model (scene `particles.tangential = "liggghts_history"`; the seed's is
//! [`super::linear_spring`]).
//!
//! ```text
//! F_n as in LinearSpringDashpot (k_n delta + eta_n v_n, clipped at 0 if `clip`)
//! xi <- xi + v_t dt, then xi <- xi - (xi.n) n      (projected: no rescale to the old length)
//! if k_t |xi| > mu_f |F_n|:  F_t = -mu_f |F_n| xi/|xi|,  xi <- -F_t / k_t   (no dashpot)
//! else:                      F_t = -k_t xi - eta_t v_t
//! ```
//!
//! Against the rescaled law this spares a division and a square root per contact (the rescale)
//! and takes the Coulomb test on the spring force alone. While the contact plane does not turn
//! and the contact sticks the two laws are the same.

use super::contact_law::{ContactInput, ContactLaw};
use super::linear_spring::LinearSpringDashpot;
use super::vec3::{axpy, dot, norm2, scale, V3};
use serde::{Deserialize, Serialize};

/// [`LinearSpringDashpot`]'s constants with the LIGGGHTS tangential history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiggghtsHistory(pub LinearSpringDashpot);

impl LiggghtsHistory {
    /// What both outcomes start from: F_n, the trial spring xi + v_t dt projected onto the
    /// tangent plane, the Coulomb limit mu_f |F_n| and the spring force squared (k_t |xi|)^2.
    #[inline(always)]
    fn trial(&self, c: &ContactInput, pair: &[f64; 2], xi: V3) -> (f64, V3, f64, f64) {
        let l = &self.0;
        let f_n = l.normal_force(c, pair[0]);
        let s = axpy(xi, c.dt, c.v_t);
        let s = axpy(s, -dot(s, c.n), c.n);
        let limit = l.friction * f_n.abs();
        (f_n, s, limit, l.k_t * l.k_t * norm2(s))
    }
}

impl ContactLaw for LiggghtsHistory {
    type Pair = [f64; 2];
    fn wall_law(&self) -> Self {
        LiggghtsHistory(self.0.wall_law())
    }
    #[inline(always)]
    fn pair(&self, m_eff: f64) -> [f64; 2] {
        self.0.pair(m_eff)
    }

    #[inline(always)]
    fn force_pair(&self, c: &ContactInput, pair: &[f64; 2], xi: &mut V3) -> (f64, V3) {
        let l = &self.0;
        let eta_t = pair[1];
        let (f_n, s, limit, spring2) = self.trial(c, pair, *xi);
        if spring2 > limit * limit {
            // Gross sliding: the Coulomb force along the spring, the spring at the limit.
            let ratio = limit / spring2.sqrt();
            *xi = scale(s, ratio);
            (f_n, scale(s, -l.k_t * ratio))
        } else {
            *xi = s;
            (f_n, axpy(scale(s, -l.k_t), -eta_t, c.v_t))
        }
    }

    /// [`ContactLaw::force_pair`] without branches (both outcomes computed, one selected), so
    /// that the lanes vectorise it; the same operations, so the same bits.
    #[inline(always)]
    fn force_lane(&self, c: &ContactInput, pair: &[f64; 2], xi: V3) -> (f64, V3, V3) {
        let l = &self.0;
        let eta_t = pair[1];
        let (f_n, s, limit, spring2) = self.trial(c, pair, xi);
        let ratio = limit / spring2.sqrt();
        let sliding = (scale(s, -l.k_t * ratio), scale(s, ratio));
        let sticking = (axpy(scale(s, -l.k_t), -eta_t, c.v_t), s);
        let (f_t, s) = if spring2 > limit * limit {
            sliding
        } else {
            sticking
        };
        (f_n, f_t, s)
    }

    fn contact_time(&self, m_eff: f64) -> f64 {
        self.0.contact_time(m_eff)
    }
}
