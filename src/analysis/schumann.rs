//! Schumann (1929) / Anzelius (1926) analytic solution for a packed bed, initially at
//! `theta = 0`, heated by fluid entering at `theta = 1` from `t = 0` (MODEL.md section 7).
//! Axial conduction is neglected, as in the paper's 1-D model (Pe = 83 740).
//!
//! With superficial `U = eps u`, `a = 6 (1-eps)/d`,
//! `xi = h a z / (rho Cp U)`, `eta = h a (t - z/u) / ((1-eps) rho_p Cp_p)` and
//! `J(x, y) = 1 - e^-y int_0^x e^-s I0(2 sqrt(y s)) ds`:
//! fluid `theta = J(xi, eta)`, solid `theta_p = 1 - J(eta, xi)`, both 0 before the fluid front
//! `t < z/u`.
//!
//! # Reading of the velocity
//! The model equations use the interstitial `u`; the paper's Table 1 gives a "liquid inlet
//! velocity" of 0.1 m/s. [`VelocityReading`] says which of the two the number is. The inlet
//! velocity of an empty channel ahead of the bed is the superficial one (`u = U/eps`): that is
//! the reading the scene-A checks use ([`VelocityReading::Superficial`]); the two readings differ
//! by a factor `1/eps ~ 2` in the front speed.

use super::bessel::i0e;
use super::{positive, AnalysisError};
use std::sync::OnceLock;

/// Whether [`PackedBed::u`] is the superficial (empty-tube) or the interstitial velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VelocityReading {
    /// `u` is the superficial velocity `U`; interstitial is `U / eps`.
    Superficial,
    /// `u` is the interstitial velocity; superficial is `eps u`.
    Interstitial,
}

/// A packed bed of spheres with a fluid flowing through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackedBed {
    /// Bed porosity eps [-].
    pub eps: f64,
    /// Fluid velocity [m/s], read as [`PackedBed::reading`] says.
    pub u: f64,
    /// How `u` is to be read.
    pub reading: VelocityReading,
    /// Particle diameter [m].
    pub d: f64,
    /// Fluid density [kg/m3] and heat capacity [J/(kg K)].
    pub rho: f64,
    pub cp: f64,
    /// Particle density [kg/m3] and heat capacity [J/(kg K)].
    pub rho_p: f64,
    pub cp_p: f64,
    /// Fluid-particle heat-transfer coefficient [W/(m2 K)].
    pub h: f64,
}

impl PackedBed {
    /// Check every parameter (finite, positive, `0 < eps < 1`).
    pub fn validate(&self) -> Result<(), AnalysisError> {
        positive("eps", self.eps)?;
        if self.eps >= 1.0 {
            return Err(AnalysisError::InvalidParameter {
                name: "eps",
                value: self.eps,
                why: "porosity must be < 1",
            });
        }
        positive("u", self.u)?;
        positive("d", self.d)?;
        positive("rho", self.rho)?;
        positive("cp", self.cp)?;
        positive("rho_p", self.rho_p)?;
        positive("cp_p", self.cp_p)?;
        positive("h", self.h)?;
        Ok(())
    }
    /// Interstitial velocity u [m/s].
    pub fn u_interstitial(&self) -> f64 {
        match self.reading {
            VelocityReading::Superficial => self.u / self.eps,
            VelocityReading::Interstitial => self.u,
        }
    }
    /// Superficial velocity U = eps u [m/s].
    pub fn u_superficial(&self) -> f64 {
        self.eps * self.u_interstitial()
    }
    /// Specific interfacial area a = 6 (1-eps)/d [1/m].
    pub fn a(&self) -> f64 {
        6.0 * (1.0 - self.eps) / self.d
    }
    /// Dimensionless bed depth xi = h a z / (rho Cp U).
    pub fn xi(&self, z: f64) -> f64 {
        self.h * self.a() * z / (self.rho * self.cp * self.u_superficial())
    }
    /// Dimensionless retarded time eta = h a (t - z/u) / ((1-eps) rho_p Cp_p).
    pub fn eta(&self, z: f64, t: f64) -> f64 {
        self.h * self.a() * (t - z / self.u_interstitial())
            / ((1.0 - self.eps) * self.rho_p * self.cp_p)
    }
    /// Speed of the thermal front [m/s]: U rho Cp / (eps rho Cp + (1-eps) rho_p Cp_p).
    pub fn thermal_front_speed(&self) -> f64 {
        self.u_superficial() * self.rho * self.cp
            / (self.eps * self.rho * self.cp + (1.0 - self.eps) * self.rho_p * self.cp_p)
    }
    /// Dimensionless fluid temperature theta = (T - T0)/(T_in - T0) at depth z [m], time t [s].
    pub fn fluid_theta(&self, z: f64, t: f64) -> f64 {
        if z <= 0.0 {
            return if t >= 0.0 { 1.0 } else { 0.0 };
        }
        if t < z / self.u_interstitial() {
            return 0.0;
        }
        anzelius_j(self.xi(z), self.eta(z, t).max(0.0))
    }
    /// Dimensionless particle temperature theta_p at depth z [m], time t [s].
    pub fn solid_theta(&self, z: f64, t: f64) -> f64 {
        if t < z.max(0.0) / self.u_interstitial() {
            return 0.0;
        }
        1.0 - anzelius_j(self.eta(z, t).max(0.0), self.xi(z.max(0.0)))
    }
    /// One line saying how the velocity was read, for logs and reports.
    pub fn reading_note(&self) -> String {
        format!(
            "velocity {} m/s read as {}: interstitial u = {:.4} m/s, superficial U = {:.4} m/s",
            self.u,
            match self.reading {
                VelocityReading::Superficial => "superficial",
                VelocityReading::Interstitial => "interstitial",
            },
            self.u_interstitial(),
            self.u_superficial()
        )
    }
    /// Gunn's h for this bed with fluid viscosity `mu` [Pa s] and conductivity `k_f` [W/(m K)]
    /// (particles at rest, so |u - v| = u interstitial).
    pub fn gunn_h(&self, mu: f64, k_f: f64) -> f64 {
        gunn_h(
            self.eps,
            self.rho,
            self.u_interstitial(),
            self.d,
            mu,
            k_f,
            self.cp,
        )
    }
}

/// Gunn (1978) Nusselt number (MODEL.md section 3), `re = eps rho |u - v| d / mu`, `pr = mu Cp / k`.
pub fn gunn_nu(eps: f64, re: f64, pr: f64) -> f64 {
    let pr3 = pr.cbrt();
    (7.0 - 10.0 * eps + 5.0 * eps * eps) * (1.0 + 0.7 * re.powf(0.2) * pr3)
        + (1.33 - 2.4 * eps + 1.2 * eps * eps) * re.powf(0.7) * pr3
}

/// Gunn heat-transfer coefficient h = Nu k_f / d [W/(m2 K)] for slip velocity `slip` [m/s]
/// (interstitial gas velocity minus particle velocity).
pub fn gunn_h(eps: f64, rho: f64, slip: f64, d: f64, mu: f64, k_f: f64, cp: f64) -> f64 {
    let re = eps * rho * slip.abs() * d / mu;
    gunn_nu(eps, re, mu * cp / k_f) * k_f / d
}

/// Beyond |r - sqrt(y)| > CUT the integrand carries exp(-CUT^2) = 4e-44: negligible.
const CUT: f64 = 10.0;
/// Panel width in r = sqrt(s); the Gaussian factor has unit width in r, so 12-point
/// Gauss-Legendre on 0.5-wide panels is exact to round-off.
const PANEL: f64 = 0.5;
const GL_N: usize = 12;

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n, computed once).
fn gauss_legendre() -> &'static [(f64, f64); GL_N] {
    static NODES: OnceLock<[(f64, f64); GL_N]> = OnceLock::new();
    NODES.get_or_init(|| {
        let n = GL_N;
        let mut out = [(0.0, 0.0); GL_N];
        for (i, slot) in out.iter_mut().enumerate() {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            *slot = (x, 2.0 / ((1.0 - x * x) * dp * dp));
        }
        out
    })
}

/// Composite Gauss-Legendre on [a, b] with panels of at most [`PANEL`].
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let panels = ((b - a) / PANEL).ceil().max(1.0) as usize;
    let w = (b - a) / panels as f64;
    let nodes = gauss_legendre();
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = a + (p as f64 + 0.5) * w;
        let half = 0.5 * w;
        sum += nodes
            .iter()
            .map(|&(x, wt)| wt * f(mid + half * x))
            .sum::<f64>()
            * half;
    }
    sum
}

/// Anzelius' function `J(x, y) = 1 - e^-y int_0^x e^-s I0(2 sqrt(y s)) ds` for x, y >= 0.
///
/// Substituting s = r^2 the integrand is `2 r i0e(2 r sqrt(y)) exp(-(r - sqrt(y))^2)`: finite
/// for any x, y, peaked at r = sqrt(y) with unit width. Since the integral over `[0, inf)` is
/// exactly 1, `J` is also the upper tail `int_sqrt(x)^inf`; the smaller of the two pieces is
/// computed, so both `J ~ 1` and `J ~ 0` keep full relative accuracy. Negative arguments are
/// treated as 0; NaN gives NaN.
pub fn anzelius_j(x: f64, y: f64) -> f64 {
    if x.is_nan() || y.is_nan() {
        return f64::NAN;
    }
    let (x, y) = (x.max(0.0), y.max(0.0));
    if x == 0.0 {
        return 1.0;
    }
    let (rx, ry) = (x.sqrt(), y.sqrt());
    let f = |r: f64| {
        let d = r - ry;
        2.0 * r * i0e(2.0 * r * ry) * (-d * d).exp()
    };
    if x <= y {
        let lower = integrate(f, (ry - CUT).max(0.0), rx);
        (1.0 - lower).clamp(0.0, 1.0)
    } else {
        integrate(f, rx, rx + CUT).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        // 12 nodes integrate degree <= 23 exactly.
        let v = integrate(|r| r.powi(11) - 3.0 * r.powi(4), 0.0, 1.3);
        let exact = 1.3f64.powi(12) / 12.0 - 3.0 * 1.3f64.powi(5) / 5.0;
        assert!((v - exact).abs() < 1e-13 * exact.abs().max(1.0));
    }
}
