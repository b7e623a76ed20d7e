//! Reference correlations for Scene B: Davidson-Harrison bubble heat transfer (seed Eq. 27) and
//! Wen-Yu minimum fluidization (MODEL.md section 7).

use super::{positive, AnalysisError};

/// Standard gravity [m/s2].
pub const G: f64 = 9.81;

/// Convective factor of Davidson-Harrison for a cylindrical bubble: the throughflow is
/// 2 u_bg d_b per unit depth (seed, above Eq. 27) and leaves through the bubble surface
/// pi d_b per unit depth, so h_conv = (2/pi) u_bg rho Cp.
pub const DH_CYLINDER_FACTOR: f64 = 2.0 / std::f64::consts::PI;

/// The two parts of the Davidson-Harrison coefficient [W/(m2 K)].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DavidsonHarrison {
    /// (2/pi) u_bg rho Cp.
    pub convective: f64,
    /// 0.6 (k rho Cp)^0.5 g^0.25 / d_b^0.25.
    pub conductive: f64,
}

impl DavidsonHarrison {
    pub fn total(&self) -> f64 {
        self.convective + self.conductive
    }
}

/// Davidson-Harrison h_DH for a cylindrical bubble of diameter `d_b` [m] with background gas
/// velocity `u_bg` [m/s], gas density `rho` [kg/m3], heat capacity `cp` [J/(kg K)] and
/// conductivity `k` [W/(m K)], gravity `g` [m/s2] (seed Eq. 27).
pub fn davidson_harrison(
    u_bg: f64,
    rho: f64,
    cp: f64,
    k: f64,
    d_b: f64,
    g: f64,
) -> Result<DavidsonHarrison, AnalysisError> {
    positive("u_bg", u_bg)?;
    positive("rho", rho)?;
    positive("cp", cp)?;
    positive("k", k)?;
    positive("d_b", d_b)?;
    positive("g", g)?;
    Ok(DavidsonHarrison {
        convective: DH_CYLINDER_FACTOR * u_bg * rho * cp,
        conductive: 0.6 * (k * rho * cp).sqrt() * g.powf(0.25) / d_b.powf(0.25),
    })
}

/// Archimedes number Ar = rho (rho_p - rho) g d^3 / mu^2.
pub fn archimedes(d: f64, rho_p: f64, rho: f64, mu: f64, g: f64) -> Result<f64, AnalysisError> {
    positive("d", d)?;
    positive("rho", rho)?;
    positive("mu", mu)?;
    positive("g", g)?;
    if !(rho_p.is_finite() && rho_p > rho) {
        return Err(AnalysisError::InvalidParameter {
            name: "rho_p",
            value: rho_p,
            why: "particles must be denser than the gas",
        });
    }
    Ok(rho * (rho_p - rho) * g * d.powi(3) / (mu * mu))
}

/// Wen-Yu (1966) minimum fluidization velocity [m/s] (superficial):
/// Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7, u_mf = Re_mf mu / (rho d).
pub fn u_mf_wen_yu(d: f64, rho_p: f64, rho: f64, mu: f64, g: f64) -> Result<f64, AnalysisError> {
    let ar = archimedes(d, rho_p, rho, mu, g)?;
    // sqrt(a^2 + b) - a written as b / (sqrt(a^2 + b) + a): no cancellation at small Ar.
    let b = 0.0408 * ar;
    let re_mf = b / ((33.7f64 * 33.7 + b).sqrt() + 33.7);
    Ok(re_mf * mu / (rho * d))
}

/// Interstitial emulsion velocity u0 = u_bg / eps_mf used for u0/U_b (seed Table 3 takes
/// eps_mf = 0.5: with u_bg slightly above u_mf the emulsion gas moves at about u_mf/eps_mf).
pub fn emulsion_interstitial_velocity(u_bg: f64, eps_mf: f64) -> Result<f64, AnalysisError> {
    positive("u_bg", u_bg)?;
    positive("eps_mf", eps_mf)?;
    Ok(u_bg / eps_mf)
}
