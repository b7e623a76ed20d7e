//! Cundall-Strack linear spring-dashpot with a tangential spring and Coulomb sliding
//! (seed Section 3.2, MODEL.md section 3).
//!
//! ```text
//! F_n = k_n delta + eta_n v_n            (v_n = approach speed), clipped at 0 if `clip`
//! eta_n = 2 gamma(e_n) sqrt(m_eff k_n),  gamma(e) = -ln e / sqrt(pi^2 + ln^2 e)
//! F_t = -k_t xi - eta_t v_t,  eta_t = 2 gamma(beta_0) sqrt(2/7 m_eff k_t)
//! |F_t| <= mu_f F_n; when sliding F_t = -mu_f F_n t and the spring is reset to xi = -F_t / k_t.
//! ```
//!
//! The tangential damping uses the tangential effective mass 2/7 m_eff of two solid spheres, the
//! mass for which the seed's k_t makes the tangential period equal to the normal contact time, so
//! that a sticking contact reverses its contact-point tangential velocity by beta_0.
//!
//! **Clipping** (`clip = true`, the default): the normal force is never attractive. The dashpot
//! would otherwise pull the spheres together at the end of a contact; with clipping the realised
//! restitution is larger than e_n (see [`LinearSpringDashpot::clipped_restitution`]) and the
//! force ends a little before the overlap vanishes.

use super::contact_law::{ContactInput, ContactLaw};
use super::vec3::{axpy, dot, norm2, scale, V3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearSpringDashpot {
    /// Normal stiffness k_n \[N/m\].
    pub k_n: f64,
    /// Tangential stiffness k_t \[N/m\].
    pub k_t: f64,
    /// Normal restitution e_n.
    pub e_n: f64,
    /// Tangential restitution beta_0.
    pub beta_0: f64,
    /// Coulomb friction coefficient mu_f.
    pub friction: f64,
    /// Coulomb friction of particle-wall contacts (`friction` unless set).
    pub wall_friction: f64,
    /// Clip attractive normal forces to zero.
    pub clip: bool,
    /// Cached gamma(e_n), gamma(beta_0).
    gamma_n: f64,
    gamma_t: f64,
}

/// Damping ratio of a linear oscillator with restitution e: -ln e / sqrt(pi^2 + ln^2 e).
pub fn damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

impl LinearSpringDashpot {
    pub fn new(k_n: f64, k_t: f64, e_n: f64, beta_0: f64, friction: f64) -> Self {
        LinearSpringDashpot {
            k_n,
            k_t,
            e_n,
            beta_0,
            friction,
            wall_friction: friction,
            clip: true,
            gamma_n: damping_ratio(e_n),
            gamma_t: damping_ratio(beta_0),
        }
    }

    /// The same law with particle-wall friction `mu`.
    pub fn with_wall_friction(mut self, mu: f64) -> Self {
        self.wall_friction = mu;
        self
    }

    /// Normal damping eta_n \[kg/s\] for effective mass `m_eff`.
    pub fn eta_n(&self, m_eff: f64) -> f64 {
        2.0 * self.gamma_n * (m_eff * self.k_n).sqrt()
    }

    /// F_n = k_n delta + eta_n v_n, clipped at 0 if `clip` \[N\].
    #[inline(always)]
    pub fn normal_force(&self, c: &ContactInput, eta_n: f64) -> f64 {
        let f_n = self.k_n * c.overlap + eta_n * c.v_n;
        if self.clip && f_n < 0.0 {
            0.0
        } else {
            f_n
        }
    }

    /// Restitution realised with a clipped normal force (analytic): the force vanishes when
    /// delta'' = 0, i.e. at omega t* = pi - atan2(2 g w, w^2 - g^2) (g = eta/2m, w the damped
    /// frequency), and the separation speed is frozen there: e* = e^{-g t*} |cos w t* - g/w sin w t*|.
    pub fn clipped_restitution(&self, m_eff: f64) -> (f64, f64) {
        let w0 = (self.k_n / m_eff).sqrt();
        let g = self.gamma_n * w0;
        let w = (w0 * w0 - g * g).sqrt();
        let t_star = (PI - (2.0 * g * w).atan2(w * w - g * g)) / w;
        let e = (-g * t_star).exp() * ((w * t_star).cos() - g / w * (w * t_star).sin()).abs();
        (e, t_star)
    }
}

impl ContactLaw for LinearSpringDashpot {
    /// (eta_n, eta_t) \[kg/s\].
    type Pair = [f64; 2];
    fn wall_law(&self) -> Self {
        LinearSpringDashpot {
            friction: self.wall_friction,
            ..self.clone()
        }
    }
    #[inline(always)]
    fn pair(&self, m_eff: f64) -> [f64; 2] {
        [
            self.eta_n(m_eff),
            2.0 * self.gamma_t * (2.0 / 7.0 * m_eff * self.k_t).sqrt(),
        ]
    }

    #[inline(always)]
    fn force_pair(&self, c: &ContactInput, pair: &[f64; 2], xi: &mut V3) -> (f64, V3) {
        let [eta_n, eta_t] = *pair;
        let f_n = self.normal_force(c, eta_n);
        // Rotate the spring into the current tangent plane, keeping its length.
        let xn = dot(*xi, c.n);
        if xn != 0.0 {
            let len0 = norm2(*xi);
            let mut t = axpy(*xi, -xn, c.n);
            let len1 = norm2(t);
            if len1 > 0.0 {
                t = scale(t, (len0 / len1).sqrt());
            }
            *xi = t;
        }
        *xi = axpy(*xi, c.dt, c.v_t);
        let mut f_t = axpy(scale(*xi, -self.k_t), -eta_t, c.v_t);
        let limit = self.friction * f_n.abs();
        let ft2 = norm2(f_t);
        // sqrt is correctly rounded and monotone, so below (1 - 1e-12) limit^2 the rounded |F_t|
        // cannot exceed the limit: the sqrt is only taken near or beyond it (same bits).
        if ft2 > limit * limit * (1.0 - 1e-12) && ft2.sqrt() > limit {
            let ft = ft2.sqrt();
            // Gross sliding: Coulomb force along the trial direction, spring at the limit.
            f_t = if ft > 0.0 {
                scale(f_t, limit / ft)
            } else {
                [0.0; 3]
            };
            *xi = scale(f_t, -1.0 / self.k_t);
        }
        (f_n, f_t)
    }

    /// [`ContactLaw::force_pair`] with each branch a select of values computed either way.
    /// (Flagging the contacts near the Coulomb limit for force_pair instead, to spare the lanes
    /// their sliding square root and division, was about 10 % slower on a settled bed: with mu_f 0.1
    /// too many contacts are near it.)
    #[inline(always)]
    fn force_lane(&self, c: &ContactInput, pair: &[f64; 2], xi: V3) -> (f64, V3, V3) {
        let [eta_n, eta_t] = *pair;
        let f_n = self.normal_force(c, eta_n);
        let xn = dot(xi, c.n);
        let len0 = norm2(xi);
        let t = axpy(xi, -xn, c.n);
        let len1 = norm2(t);
        let r = (len0 / len1).sqrt();
        let t = if len1 > 0.0 { scale(t, r) } else { t };
        let s = if xn != 0.0 { t } else { xi };
        let s = axpy(s, c.dt, c.v_t);
        let f_t = axpy(scale(s, -self.k_t), -eta_t, c.v_t);
        let limit = self.friction * f_n.abs();
        let ft2 = norm2(f_t);
        let ft = ft2.sqrt();
        let slide = ft2 > limit * limit * (1.0 - 1e-12) && ft > limit;
        let f_s = if ft > 0.0 {
            scale(f_t, limit / ft)
        } else {
            [0.0; 3]
        };
        if slide {
            (f_n, f_s, scale(f_s, -1.0 / self.k_t))
        } else {
            (f_n, f_t, s)
        }
    }

    fn contact_time(&self, m_eff: f64) -> f64 {
        let l = self.e_n.ln();
        (m_eff / self.k_n).sqrt() * (PI * PI + l * l).sqrt()
    }
}
