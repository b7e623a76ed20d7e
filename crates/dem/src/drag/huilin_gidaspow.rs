//! Ergun and Wen-Yu blended smoothly across eps = 0.8 (Huilin & Gidaspow, Chem. Eng. Sci. 58,
//! 2003): beta = (1 - phi) beta_Ergun + phi beta_WenYu with phi = 1/2 + arctan(262.5 (eps - 0.8))/pi.
//!
//! The seed's switch (Eq. 4, [`super::ErgunWenYu`]) jumps at eps = 0.8: at the slip of a bubble
//! boundary in the 3 mm bed (Re ~ 500) Ergun's beta is about three times Wen-Yu's there. This law
//! removes the jump and is a check of how much the bubbles depend on it, not the seed's model.

use super::{cd_re, ergun_factors, wen_yu_factors, DragLaw};
use serde::{Deserialize, Serialize};

/// Huilin-Gidaspow: the blend of [`super::ErgunWenYu`]'s two branches (see the module notes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HuilinGidaspow;

/// Wen-Yu's share phi of the blend at porosity `eps`.
pub fn wen_yu_share(eps: f64) -> f64 {
    0.5 + (262.5 * (eps - 0.8)).atan() / std::f64::consts::PI
}

/// [`HuilinGidaspow`]'s slip-independent factors, the shares folded in:
/// beta/(1-eps) = ergun\[0\] + ergun\[1\] slip + wen_yu\[0\] C_D Re with Re = wen_yu\[1\] slip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HuilinGidaspowFrozen {
    pub ergun: [f64; 2],
    pub wen_yu: [f64; 2],
}

impl DragLaw for HuilinGidaspow {
    fn beta(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        self.beta_per_solid(eps, rho, mu, slip, d) * (1.0 - eps)
    }
    fn beta_per_solid(&self, eps: f64, rho: f64, mu: f64, slip: f64, d: f64) -> f64 {
        let f = self.freeze(eps, rho, mu, d);
        self.frozen_beta_per_solid(&f, slip)
    }
    type Frozen = HuilinGidaspowFrozen;
    fn freeze(&self, eps: f64, rho: f64, mu: f64, d: f64) -> HuilinGidaspowFrozen {
        let phi = wen_yu_share(eps);
        let [a, b] = ergun_factors(eps, rho, mu, d);
        let [c, r] = wen_yu_factors(eps, rho, mu, d);
        HuilinGidaspowFrozen {
            ergun: [(1.0 - phi) * a, (1.0 - phi) * b],
            wen_yu: [phi * c, r],
        }
    }
    #[inline(always)]
    fn frozen_beta_per_solid(&self, f: &HuilinGidaspowFrozen, slip: f64) -> f64 {
        f.ergun[0] + f.ergun[1] * slip + f.wen_yu[0] * cd_re(f.wen_yu[1] * slip)
    }
}

#[cfg(test)]
mod tests {
    use super::super::ErgunWenYu;
    use super::*;

    /// Far from eps = 0.8 the blend is the seed's switch, to the arctan's tail: the other
    /// branch's share is below 1/(pi 262.5 |eps - 0.8|) (0.3 % at eps = 0.4, 0.64 % at 0.99;
    /// atan x > pi/2 - 1/x), so the blend is within that share times the branches' ratio of the
    /// switch; at 0.8 it is the branches' mean, and it is continuous across 0.8 where the switch
    /// jumps.
    #[test]
    fn blends_the_two_branches() {
        let (mu, d, rho) = (1.8e-5, 3e-3, 1.17);
        let (hg, sw) = (HuilinGidaspow, ErgunWenYu);
        for slip in [0.01, 0.5, 3.0, 10.0] {
            let ergun = |eps: f64| 150.0 * (1.0 - eps) * mu / (eps * d * d) + 1.75 * rho * slip / d;
            let wen_yu = |eps: f64| sw.beta_per_solid(eps.max(0.8), rho, mu, slip, d);
            for eps in [0.4, 0.6, 0.95, 0.99] {
                let (a, b) = (
                    hg.beta_per_solid(eps, rho, mu, slip, d),
                    sw.beta_per_solid(eps, rho, mu, slip, d),
                );
                let tail = 1.0 / (std::f64::consts::PI * 262.5 * (eps - 0.8f64).abs());
                let (e, w) = (ergun(eps), wen_yu(eps));
                let bound = tail * (e.max(w) / e.min(w));
                assert!(
                    (a / b - 1.0).abs() <= bound,
                    "eps {eps} slip {slip}: {a} against {b}, bound {bound}"
                );
                assert!(bound < 0.05, "eps {eps} slip {slip}: bound {bound}");
            }
            let (ergun, wen_yu) = (ergun(0.8), wen_yu(0.8));
            let mid = hg.beta_per_solid(0.8, rho, mu, slip, d);
            assert!((mid / (0.5 * (ergun + wen_yu)) - 1.0).abs() < 1e-12);
            let (below, above) = (
                hg.beta_per_solid(0.8 - 1e-9, rho, mu, slip, d),
                hg.beta_per_solid(0.8 + 1e-9, rho, mu, slip, d),
            );
            assert!((below / above - 1.0).abs() < 1e-5, "{below} {above}");
        }
    }
}
