//! Gas-particle drag closures behind one trait: Beetstra or Koch-Hill is one new file plus a
//! variant of [`DragModel`].
//!
//! The force on particle a is F = beta V_a/(1-eps) (u - v_a) (MODEL.md section 2).

mod huilin_gidaspow;

pub use huilin_gidaspow::{wen_yu_share, HuilinGidaspow, HuilinGidaspowFrozen};
use serde::{Deserialize, Serialize};

pub trait DragLaw {
    /// Interphase momentum-exchange coefficient beta \[kg/(m3 s)\] at porosity `eps`, gas density
    /// `rho` \[kg/m3\], viscosity `mu` \[Pa s\], slip speed |u - v| `slip` \[m/s\], diameter `d` \[m\].
    fn beta(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64;
    /// beta/(1-eps) \[kg/(m3 s)\]: the per-particle-volume coefficient; finite as eps -> 1.
    fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        self.beta(eps, rho, mu, slip, d) / (1.0 - eps)
    }
    /// The slip-independent factors of beta/(1-eps) at one particle. The porosity, density,
    /// viscosity and diameter are fixed over a macro step, the slip changes every DEM step: the
    /// force loop then evaluates only [`DragLaw::frozen_beta_per_solid`] (no division or power
    /// of the porosity per step).
    type Frozen: Copy;
    fn freeze(&self, eps: f64, rho: f64, mu: f64, d: f64) -> Self::Frozen;
    /// beta/(1-eps) \[kg/(m3 s)\] at slip speed `slip` \[m/s\] from [`DragLaw::freeze`]'s factors;
    /// equals [`DragLaw::beta_per_solid`] to round-off.
    fn frozen_beta_per_solid(&self, f: &Self::Frozen, slip: f64) -> f64;
}

/// [`ErgunWenYu`]'s slip-independent factors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ErgunWenYuFrozen {
    /// Ergun: beta/(1-eps) = a + b slip.
    Ergun { a: f64, b: f64 },
    /// Wen-Yu: beta/(1-eps) = a C_D Re with Re = r slip.
    WenYu { a: f64, r: f64 },
}

/// Standard drag coefficient of a sphere (Schiller-Naumann up to Re 1000, then 0.44).
pub fn drag_coefficient(re: f64) -> f64 {
    if re < 1000.0 {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44
    }
}

/// C_D Re of a sphere (Schiller-Naumann up to Re 1000, then 0.44): finite as Re -> 0 (Stokes: 24).
#[inline(always)]
pub fn cd_re(re: f64) -> f64 {
    if re < 1000.0 {
        24.0 * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44 * re
    }
}

/// Ergun's beta/(1-eps) = a + b slip: [a, b].
pub fn ergun_factors(eps: f64, rho: f64, mu: f64, d: f64) -> [f64; 2] {
    [150.0 * (1.0 - eps) * mu / (eps * d * d), 1.75 * rho / d]
}

/// Wen-Yu's beta/(1-eps) = a C_D Re with Re = r slip: [a, r]. (3/4 C_D eps rho slip eps^-2.65 / d
/// with C_D slip = C_D Re mu/(eps rho d).)
pub fn wen_yu_factors(eps: f64, rho: f64, mu: f64, d: f64) -> [f64; 2] {
    [0.75 * mu / (d * d) * eps.powf(-2.65), eps * rho * d / mu]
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
            0.75 * cd_re(re) * mu / (d * d) * eps.powf(-2.65)
        }
    }
    type Frozen = ErgunWenYuFrozen;
    fn freeze(&self, eps: f64, rho: f64, mu: f64, d: f64) -> ErgunWenYuFrozen {
        if eps < 0.8 {
            let [a, b] = ergun_factors(eps, rho, mu, d);
            ErgunWenYuFrozen::Ergun { a, b }
        } else {
            let [a, r] = wen_yu_factors(eps, rho, mu, d);
            ErgunWenYuFrozen::WenYu { a, r }
        }
    }
    #[inline(always)]
    fn frozen_beta_per_solid(&self, f: &ErgunWenYuFrozen, slip: f64) -> f64 {
        match *f {
            ErgunWenYuFrozen::Ergun { a, b } => a + b * slip,
            ErgunWenYuFrozen::WenYu { a, r } => a * cd_re(r * slip),
        }
    }
}

/// The drag closures a solver can use.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DragModel {
    ErgunWenYu(ErgunWenYu),
    HuilinGidaspow(HuilinGidaspow),
}

impl DragModel {
    pub fn from_scene(d: hotbed_model::scene::DragLaw) -> DragModel {
        match d {
            hotbed_model::scene::DragLaw::ErgunWenYu => DragModel::ErgunWenYu(ErgunWenYu),
            hotbed_model::scene::DragLaw::HuilinGidaspow => {
                DragModel::HuilinGidaspow(HuilinGidaspow)
            }
        }
    }
    #[inline]
    pub fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        match self {
            DragModel::ErgunWenYu(l) => l.beta_per_solid(eps, rho, mu, slip, d),
            DragModel::HuilinGidaspow(l) => l.beta_per_solid(eps, rho, mu, slip, d),
        }
    }
    /// The law's slip-independent factors at one particle ([`DragLaw::freeze`]).
    pub fn freeze(&self, eps: f64, rho: f64, mu: f64, d: f64) -> FrozenDrag {
        match self {
            DragModel::ErgunWenYu(l) => FrozenDrag::ErgunWenYu(l.freeze(eps, rho, mu, d)),
            DragModel::HuilinGidaspow(l) => FrozenDrag::HuilinGidaspow(l.freeze(eps, rho, mu, d)),
        }
    }
    /// beta/(1-eps) \[kg/(m3 s)\] from factors of [`DragModel::freeze`] of this model.
    #[inline(always)]
    pub fn frozen_beta_per_solid(&self, f: &FrozenDrag, slip: f64) -> f64 {
        match (self, f) {
            (DragModel::ErgunWenYu(l), FrozenDrag::ErgunWenYu(f)) => {
                l.frozen_beta_per_solid(f, slip)
            }
            (DragModel::HuilinGidaspow(l), FrozenDrag::HuilinGidaspow(f)) => {
                l.frozen_beta_per_solid(f, slip)
            }
            // Factors of another model: never made by the solver (it freezes with its own).
            _ => f64::NAN,
        }
    }
}

/// A drag model's slip-independent factors at one particle (see [`DragLaw::freeze`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum FrozenDrag {
    ErgunWenYu(ErgunWenYuFrozen),
    HuilinGidaspow(HuilinGidaspowFrozen),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frozen factors give the direct closure to round-off on both sides of eps = 0.8 and
    /// of Re = 1000 (relative 1e-14: a few roundings of a handful of operations).
    #[test]
    fn frozen_equals_direct() {
        for m in [
            DragModel::ErgunWenYu(ErgunWenYu),
            DragModel::HuilinGidaspow(HuilinGidaspow),
        ] {
            frozen_equals_direct_for(m);
        }
    }

    fn frozen_equals_direct_for(m: DragModel) {
        let (mu, d) = (1.8e-5, 2e-3);
        for eps in [0.2, 0.4, 0.6, 0.79, 0.8, 0.9, 0.99, 1.0] {
            for rho in [0.39, 1.17] {
                let f = m.freeze(eps, rho, mu, d);
                for slip in [0.0, 1e-3, 0.1, 1.0, 5.0, 20.0, 200.0] {
                    let direct = m.beta_per_solid(eps, rho, mu, slip, d);
                    let frozen = m.frozen_beta_per_solid(&f, slip);
                    assert!(
                        (frozen - direct).abs() <= 1e-14 * direct.abs(),
                        "eps {eps} rho {rho} slip {slip}: {frozen} against {direct}"
                    );
                }
            }
        }
    }
}
