//! Gas-particle drag closures behind one trait: Beetstra or Koch-Hill is one new file plus a
//! variant of [`DragModel`].
//!
//! The force on particle a is F = beta V_a/(1-eps) (u - v_a) (MODEL.md section 2).

use serde::{Deserialize, Serialize};

pub trait DragLaw {
    /// Interphase momentum-exchange coefficient beta \[kg/(m3 s)\] at porosity `eps`, gas density
    /// `rho` \[kg/m3\], viscosity `mu` \[Pa s\], slip speed |u - v| `slip` \[m/s\], diameter `d` \[m\].
    fn beta(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64;
    /// beta/(1-eps) \[kg/(m3 s)\]: the per-particle-volume coefficient; finite as eps -> 1.
    fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        self.beta(eps, rho, mu, slip, d) / (1.0 - eps)
    }
}

/// Standard drag coefficient of a sphere (Schiller-Naumann up to Re 1000, then 0.44).
pub fn drag_coefficient(re: f64) -> f64 {
    if re < 1000.0 {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44
    }
}

/// Ergun (eps < 0.8) / Wen-Yu (eps >= 0.8), seed Eq. 4.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErgunWenYu;

impl DragLaw for ErgunWenYu {
    fn beta(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        self.beta_per_solid(eps, rho, mu, slip, d) * (1.0 - eps)
    }
    fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        if eps < 0.8 {
            150.0 * (1.0 - eps) * mu / (eps * d * d) + 1.75 * rho * slip / d
        } else {
            let re = eps * rho * slip * d / mu;
            // C_D Re stays finite as Re -> 0 (Stokes: 24): write the product.
            let cd_re = if re < 1000.0 {
                24.0 * (1.0 + 0.15 * re.powf(0.687))
            } else {
                0.44 * re
            };
            // 3/4 C_D eps rho slip eps^-2.65 / d with C_D slip = cd_re mu/(eps rho d).
            0.75 * cd_re * mu / (d * d) * eps.powf(-2.65)
        }
    }
}

/// The drag closures a solver can use.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DragModel {
    ErgunWenYu(ErgunWenYu),
}

impl DragModel {
    pub fn from_scene(d: crate::scene::DragLaw) -> DragModel {
        match d {
            crate::scene::DragLaw::ErgunWenYu => DragModel::ErgunWenYu(ErgunWenYu),
        }
    }
    #[inline]
    pub fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        match self {
            DragModel::ErgunWenYu(l) => l.beta_per_solid(eps, rho, mu, slip, d),
        }
    }
}
