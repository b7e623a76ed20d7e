//! A fine 1-D solver of the packed-bed model of MODEL.md section 5 (seed Eqs. 23-24):
//!
//! `eps rho Cp dT/dt = -eps rho u Cp dT/dz - h a (T - T_p)`,
//! `(1-eps) rho_p Cp_p dT_p/dt = h a (T - T_p)`,
//!
//! in dimensionless temperature (bed and fluid start at 0, the inlet fluid is at 1 for t > 0),
//! on `nz` cells of a bed of length `L`, cell-centred. Two schemes, both with the fluid-particle
//! exchange integrated exactly over a step (the pair relaxes to its heat-capacity-weighted mean
//! at rate `h a (1/C_f + 1/C_s)`, so no step size is unstable):
//! - [`Scheme::Upwind`]: explicit first-order upwind advection at Courant number `c <= 1`, then
//!   the exchange (Lie splitting): first order in dz.
//! - [`Scheme::Characteristics`]: dt = dz/u so the fluid moves exactly one cell per step
//!   (method of characteristics), with the exchange split half-before / half-after (Strang):
//!   second order. The fluid front stays a sharp step.

use super::schumann::PackedBed;
use super::{positive, AnalysisError};

/// Time-stepping scheme of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// First-order upwind at this Courant number `u dt / dz` (0 < c <= 1).
    Upwind { courant: f64 },
    /// Exact advection (dt = dz/u) with Strang-split exact exchange.
    Characteristics,
}

/// Profiles at one output time; `z[i]` are cell centres [m].
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub t: f64,
    pub z: Vec<f64>,
    /// Fluid theta = (T - T0)/(T_in - T0).
    pub fluid: Vec<f64>,
    /// Particle theta_p.
    pub solid: Vec<f64>,
}

/// Integrate from t = 0 to each of `times` (ascending, >= 0) and return the profiles there.
pub fn solve(
    bed: &PackedBed,
    length: f64,
    nz: usize,
    scheme: Scheme,
    times: &[f64],
) -> Result<Vec<Profile>, AnalysisError> {
    bed.validate()?;
    positive("length", length)?;
    if nz == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "nz",
            value: 0.0,
            why: "needs at least one cell",
        });
    }
    let courant = match scheme {
        Scheme::Upwind { courant } if !(courant > 0.0 && courant <= 1.0) => {
            return Err(AnalysisError::InvalidParameter {
                name: "courant",
                value: courant,
                why: "upwind needs 0 < c <= 1",
            })
        }
        Scheme::Upwind { courant } => courant,
        Scheme::Characteristics => 1.0,
    };
    let dz = length / nz as f64;
    let u = bed.u_interstitial();
    let c_f = bed.eps * bed.rho * bed.cp;
    let c_s = (1.0 - bed.eps) * bed.rho_p * bed.cp_p;
    let rate = bed.h * bed.a() * (1.0 / c_f + 1.0 / c_s);
    let w_f = c_f / (c_f + c_s);
    // Exact relaxation of the pair (T, T_p) over dt: the mean is conserved, the difference decays.
    let exchange = |fl: &mut [f64], so: &mut [f64], dt: f64| {
        let decay = (-rate * dt).exp();
        for (t, tp) in fl.iter_mut().zip(so.iter_mut()) {
            let mean = w_f * *t + (1.0 - w_f) * *tp;
            let diff = (*t - *tp) * decay;
            *t = mean + (1.0 - w_f) * diff;
            *tp = mean - w_f * diff;
        }
    };
    let advect = |fl: &mut [f64], c: f64| {
        for i in (0..fl.len()).rev() {
            let up = if i == 0 { 1.0 } else { fl[i - 1] };
            fl[i] -= c * (fl[i] - up);
        }
    };

    let mut fluid = vec![0.0; nz];
    let mut solid = vec![0.0; nz];
    let z: Vec<f64> = (0..nz).map(|i| (i as f64 + 0.5) * dz).collect();
    let dt_max = courant * dz / u;
    let mut t_now = 0.0;
    let mut out = Vec::with_capacity(times.len());
    for &t_out in times {
        if !(t_out.is_finite() && t_out >= t_now) {
            return Err(AnalysisError::InvalidParameter {
                name: "times",
                value: t_out,
                why: "output times must be finite, >= 0 and ascending",
            });
        }
        match scheme {
            Scheme::Upwind { .. } => {
                let steps = ((t_out - t_now) / dt_max - 1e-9).ceil().max(0.0) as usize;
                if steps > 0 {
                    let dt = (t_out - t_now) / steps as f64;
                    for _ in 0..steps {
                        advect(&mut fluid, u * dt / dz);
                        exchange(&mut fluid, &mut solid, dt);
                    }
                }
            }
            Scheme::Characteristics => {
                // Whole characteristic steps, then one partial step (upwind at c < 1).
                let full = ((t_out - t_now) / dt_max + 1e-9).floor() as usize;
                for _ in 0..full {
                    exchange(&mut fluid, &mut solid, 0.5 * dt_max);
                    advect(&mut fluid, 1.0);
                    exchange(&mut fluid, &mut solid, 0.5 * dt_max);
                }
                let rest = t_out - t_now - full as f64 * dt_max;
                if rest > 1e-12 * dt_max {
                    exchange(&mut fluid, &mut solid, 0.5 * rest);
                    advect(&mut fluid, u * rest / dz);
                    exchange(&mut fluid, &mut solid, 0.5 * rest);
                }
            }
        }
        t_now = t_out;
        out.push(Profile {
            t: t_out,
            z: z.clone(),
            fluid: fluid.clone(),
            solid: solid.clone(),
        });
    }
    Ok(out)
}
