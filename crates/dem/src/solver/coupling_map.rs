//! The exchange with the gas through the kernel: the gas interpolated to the particles
//! ([`GasAtParticles`]: velocity, pressure force, porosity, density, frozen drag factors) and
//! the coupling fields for the gas (porosity, beta, alpha, heat coefficient and source), with
//! the particle heat rates they fix.

use super::DemSolver;
use crate::coupling::{DemFields, GasFields, EPS_MIN_CLOSURE};
use crate::drag::FrozenDrag;
use crate::heat::{effective_rate, gunn_nusselt_pr3};
use crate::neighbour::BLOCK;
use crate::vec3::*;
use hotbed_stages::Stage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Gas quantities interpolated to the particles for one macro step (particle order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GasAtParticles {
    /// Gas velocity \[m/s\].
    pub u: Vec<V3>,
    /// Pressure-gradient force -V grad p \[N\].
    pub pressure_force: Vec<V3>,
    /// The drag law's slip-independent factors (eps, rho, mu and d are fixed over the step).
    pub drag: Vec<FrozenDrag>,
    /// Gas density \[kg/m3\].
    pub rho: Vec<f64>,
    /// Porosity at the particle, clamped for the closures.
    pub eps: Vec<f64>,
}

impl GasAtParticles {
    /// Particles `r` (empty stays empty).
    pub(super) fn slice(&self, r: std::ops::Range<usize>) -> GasAtParticles {
        if self.u.is_empty() {
            return GasAtParticles::default();
        }
        GasAtParticles {
            u: self.u[r.clone()].to_vec(),
            pressure_force: self.pressure_force[r.clone()].to_vec(),
            drag: self.drag[r.clone()].to_vec(),
            rho: self.rho[r.clone()].to_vec(),
            eps: self.eps[r].to_vec(),
        }
    }

    /// Append `other`'s particles.
    pub(super) fn append(&mut self, other: GasAtParticles) {
        self.u.extend(other.u);
        self.pressure_force.extend(other.pressure_force);
        self.drag.extend(other.drag);
        self.rho.extend(other.rho);
        self.eps.extend(other.eps);
    }

    pub(super) fn permute(&mut self, perm: &[u32]) {
        if self.u.is_empty() {
            return;
        }
        self.u = perm.iter().map(|&k| self.u[k as usize]).collect();
        self.pressure_force = perm
            .iter()
            .map(|&k| self.pressure_force[k as usize])
            .collect();
        self.drag = perm.iter().map(|&k| self.drag[k as usize]).collect();
        self.rho = perm.iter().map(|&k| self.rho[k as usize]).collect();
        self.eps = perm.iter().map(|&k| self.eps[k as usize]).collect();
    }
}

impl DemSolver {
    /// Interpolate the gas and the porosity to the particles (weights at the current positions)
    /// and store what the drag needs; returns the interpolated gas temperature per particle.
    pub(super) fn interpolate_gas(&mut self, gas: &GasFields) -> Vec<f64> {
        self.refresh_stencils();
        hotbed_stages::time(Stage::InterpolateGas, || self.interpolate_now(gas))
    }

    /// The gas at the particles' current positions (velocity, pressure force, porosity,
    /// density and drag factors) as the next DEM step's forces use it: [`DemSolver::advance`]
    /// interpolates the same, with the same bits, as do [`DemSolver::coupling_fields`]'s
    /// drag and heat rates.
    pub fn gas_at_particles(&mut self, gas: &GasFields) -> &GasAtParticles {
        let _ = self.interpolate_gas(gas);
        &self.gas
    }

    fn interpolate_now(&mut self, gas: &GasFields) -> Vec<f64> {
        debug_assert!(self.stencils_current());
        let grad = self.kernel.gradient(&gas.p);
        let porosity = &self.stencils.porosity;
        // One record per cell (u, grad p, rho, porosity, T): a stencil cell is one contiguous
        // read instead of nine scattered ones.
        let cells: Vec<[f64; 9]> = (0..self.kernel.grid.cells())
            .map(|c| {
                [
                    gas.u[0][c],
                    gas.u[1][c],
                    gas.u[2][c],
                    grad[0][c],
                    grad[1][c],
                    grad[2][c],
                    gas.rho[c],
                    porosity[c],
                    gas.t[c],
                ]
            })
            .collect();
        let n = self.particles.len();
        // Filled in place (the arrays are reused from the last call).
        let mut at = std::mem::take(&mut self.gas);
        at.u.resize(n, [0.0; 3]);
        at.pressure_force.resize(n, [0.0; 3]);
        let no_drag = self.params.drag.freeze(1.0, 1.0, 1.0, 1.0);
        at.drag.resize(n, no_drag);
        at.rho.resize(n, 0.0);
        at.eps.resize(n, 0.0);
        let mut t_f = vec![0.0; n];
        let this = &*self;
        let (p, drag, props) = (&self.particles, self.params.drag, gas.gas_properties());
        at.u.par_chunks_mut(BLOCK)
            .zip(at.pressure_force.par_chunks_mut(BLOCK))
            .zip(at.drag.par_chunks_mut(BLOCK))
            .zip(at.rho.par_chunks_mut(BLOCK))
            .zip(at.eps.par_chunks_mut(BLOCK))
            .zip(t_f.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (((((u, pf), dr), rho), eps), tf))| {
                let blk = &this.stencils.blocks[b];
                for k in 0..u.len() {
                    let i = b * BLOCK + k;
                    let r = blk.gather(k, &cells);
                    let vol = p.volume(i);
                    let e = r[7].clamp(EPS_MIN_CLOSURE, 1.0);
                    u[k] = [r[0], r[1], r[2]];
                    pf[k] = [-vol * r[3], -vol * r[4], -vol * r[5]];
                    rho[k] = r[6];
                    eps[k] = e;
                    // mu at the gas temperature interpolated to the particle.
                    dr[k] = drag.freeze(e, r[6], props.viscosity(r[8]), p.diameter[i]);
                    tf[k] = r[8];
                }
            });
        self.gas = at;
        t_f
    }

    /// The coupling fields for the gas from the current state and gas fields, for a macro step
    /// `dt_macro`; also fixes the particle heat rates used by the next [`DemSolver::advance`].
    pub fn coupling_fields(&mut self, gas: &GasFields, dt_macro: f64) -> DemFields {
        // A decomposed run's ranks mapped them with the step (the same bits).
        if let Some(f) = self.take_precomputed(gas, dt_macro) {
            return f;
        }
        self.refresh_stencils();
        hotbed_stages::time(Stage::CouplingFields, || self.map_coupling(gas, dt_macro))
    }

    /// Per particle (B_a = beta V/(1-eps) \[kg/s\], H_a = h_eff A \[W/K\]) from the gas
    /// interpolated with the current stencils (which must be current).
    fn coupling_rates(&self, gas: &GasFields, dt_macro: f64) -> Vec<(f64, f64)> {
        let rg = RateGas::new(gas, &self.stencils.porosity);
        let mut bh = vec![(0.0, 0.0); self.particles.len()];
        let blocks = &self.stencils.blocks;
        bh.par_chunks_mut(BLOCK).enumerate().for_each(|(b, out)| {
            let blk = &blocks[b];
            for (k, o) in out.iter_mut().enumerate() {
                *o = self.particle_rates(&rg, dt_macro, b * BLOCK + k, blk.gather(k, &rg.cells));
            }
        });
        bh
    }

    /// (B_a, H_a) of particle `i` with the gas `r` = (u, rho, porosity, T) interpolated to it.
    #[inline]
    pub(super) fn particle_rates(
        &self,
        rg: &RateGas,
        dt_macro: f64,
        i: usize,
        r: [f64; 6],
    ) -> (f64, f64) {
        let p = &self.particles;
        let (gas, props) = (rg.gas, &rg.props);
        let (drag, cp, cp_p) = (self.params.drag, gas.cp, self.params.cp);
        let d = p.diameter[i];
        let eps = r[4].clamp(EPS_MIN_CLOSURE, 1.0);
        // mu, k_f and Pr at the gas temperature interpolated to the particle.
        let (mu, k_f, pr3) = if props.is_constant() {
            (gas.mu, gas.k_f, rg.pr3_ref)
        } else {
            let (mu, k_f) = (props.viscosity(r[5]), props.conductivity(r[5]));
            (mu, k_f, (mu * cp / k_f).cbrt())
        };
        let frozen = drag.freeze(eps, r[3], mu, d);
        let slip = norm(sub([r[0], r[1], r[2]], p.v[i]));
        let beta = p.volume(i) * drag.frozen_beta_per_solid(&frozen, slip);
        let re = eps * r[3] * slip * d / mu;
        let h = gunn_nusselt_pr3(eps, re, pr3) * k_f / d;
        let m_cp = p.mass[i] * cp_p;
        (beta, effective_rate(h * PI * d * d, m_cp, dt_macro))
    }

    /// [`DemSolver::coupling_fields`] with the stencils current. The gas velocity, density and
    /// porosity at each particle are interpolated here, as [`DemSolver::interpolate_gas`] does
    /// (the same sums in the same order, so the same bits), and used at once: the pressure
    /// gradient and temperature, and the stored [`GasAtParticles`], are not needed for the
    /// fields (the next step interpolates its own gas).
    fn map_coupling(&mut self, gas: &GasFields, dt_macro: f64) -> DemFields {
        debug_assert!(self.stencils_current());
        let vc = self.kernel.grid.cell_volume();
        let p = &self.particles;
        let bh = self.coupling_rates(gas, dt_macro);
        let [beta, a0, a1, a2, hc, hs] = self.map_to_cells(|i| {
            let (b, h) = (bh[i].0 / vc, bh[i].1 / vc);
            let v = p.v[i];
            [b, b * v[0], b * v[1], b * v[2], h, h * p.temperature[i]]
        });
        let out = DemFields {
            porosity: self.stencils.porosity.clone(),
            beta,
            alpha: [a0, a1, a2],
            heat_source: hs,
            heat_coeff: hc,
        };
        self.heat_rate.clear();
        self.heat_rate.extend(bh.iter().map(|r| r.1));
        self.heat_rate_valid = true;
        out
    }
}

/// What the heat and drag rates of every particle share: one record per cell (u, rho,
/// porosity, T; see interpolate_now), the gas property law and Pr^(1/3) at the reference
/// temperature, made once per map.
pub(super) struct RateGas<'a> {
    gas: &'a GasFields,
    pub(super) cells: Vec<[f64; 6]>,
    props: hotbed_model::properties::GasProperties,
    pr3_ref: f64,
}

impl<'a> RateGas<'a> {
    pub(super) fn new(gas: &'a GasFields, porosity: &[f64]) -> RateGas<'a> {
        let cells = (0..porosity.len())
            .map(|c| {
                [
                    gas.u[0][c],
                    gas.u[1][c],
                    gas.u[2][c],
                    gas.rho[c],
                    porosity[c],
                    gas.t[c],
                ]
            })
            .collect();
        RateGas {
            gas,
            cells,
            props: gas.gas_properties(),
            pr3_ref: (gas.mu * gas.cp / gas.k_f).cbrt(),
        }
    }
}
