//! The velocity-pressure loop (seed Eqs. 19-20).
//!
//! On a face: `u = (M u* - dt eps grad p) / (R + dt beta)`, `M = (eps rho)^n`, `R = eps rho^{k}`
//! at the new level (drag implicit). The mass flux `F = R u` inserted into continuity
//! `eps rho^{n+1} - (eps rho)^n + dt div F = 0` with the ideal gas `rho = M_w p / (R_g T^{n+1})`
//! gives the SPD pressure equation
//!
//! `eps M_w/(R_g T dt^2) p - div(G grad p) = (eps rho)^n / dt^2 - div(F*) / dt`,
//! `G = R eps / (R + dt beta)`, `F* = R M u* / (R + dt beta)`,
//!
//! solved by ICCG and iterated (R depends on p through the density) from the extrapolation
//! `2 p^n - p^{n-1}` until `max |p^{k+1} - p^k| <= tolerance * max |p|`, or until the a posteriori
//! error bound of the contraction, `q/(1-q) max |p^{k+1} - p^k|` with the observed factor
//! `q < 1/2`, is below it. Later loops reuse the first loop's IC(0) factors (the matrix changes
//! only through the density, by about the relative pressure change). For `constant_density` the density term is absent
//! (plain constraint) and one solve is exact. The new mass is then `(eps rho)^n - dt div F`,
//! exactly conservative; the density follows from it.

use super::{GasSolver, StepStats, MAX_CG, MAX_LOOPS};
use crate::boundary::Normal;
use crate::layout::Layout;
use crate::GasError;
use hotbed_model::scene::FluidModel;

/// Face classes for the pressure step.
#[derive(Clone, Copy, PartialEq)]
enum FaceClass {
    /// Velocity follows from momentum + pressure (interior, periodic, outlet).
    Free,
    /// Mass flux fixed by the boundary (wall: zero; influx).
    Fixed(f64, f64),
}

impl GasSolver {
    #[inline]
    fn face_class(&self, a: usize, x: [usize; 3], c: usize) -> FaceClass {
        let lay = &self.lay;
        if self.periodic[a] || (x[a] >= 1 && x[a] < lay.n[a]) {
            return FaceClass::Free;
        }
        let side = usize::from(x[a] == lay.n[a]);
        match self.rules[2 * a + side][lay.face_cell(a, x)].normal {
            Normal::Wall => FaceClass::Fixed(0.0, 0.0),
            Normal::Velocity { u, rho } => {
                let ghost = if side == 0 { c } else { c + lay.s[a] };
                FaceClass::Fixed(self.w.eps[ghost] * rho * u, u)
            }
            Normal::Pressure(_) => FaceClass::Free,
        }
    }

    /// Face coefficients G, F* and R for the current density iterate `w.rho_k`.
    #[inline(never)]
    fn face_coefficients(&mut self, dt: f64) {
        let lay = self.lay;
        for a in 0..3 {
            let sa = lay.s[a];
            let [b, c] = Layout::tangential(a);
            let top = lay.n[a];
            let lo = if self.periodic[a] { 1 } else { 0 };
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    for xa in lo..=top {
                        let x = Layout::point(a, xa, tb, tc);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let w = &self.w;
                        let (g, fs, rf) = match self.face_class(a, x, i) {
                            FaceClass::Fixed(f, _) => (0.0, f, 0.0),
                            FaceClass::Free => {
                                let s = &self.state;
                                let (l, r) = (i, i + sa);
                                let epsf = 0.5 * (w.eps[l] + w.eps[r]);
                                let rf = epsf * 0.5 * (w.rho_k[l] + w.rho_k[r]);
                                let mf = 0.5 * (s.mass[l] + s.mass[r]);
                                let den = rf + dt * 0.5 * (w.beta[l] + w.beta[r]);
                                (rf * epsf / den, rf * mf * w.ustar[a][i] / den, rf)
                            }
                        };
                        self.w.g[a][i] = g;
                        self.w.fs[a][i] = fs;
                        self.w.rf[a][i] = rf;
                    }
                    if self.periodic[a] {
                        // face 0 is face n
                        let mut x = Layout::point(a, lay.n[a], tb, tc);
                        let i_n = lay.idx(x[0], x[1], x[2]);
                        x[a] = 0;
                        let i0 = lay.idx(x[0], x[1], x[2]);
                        self.w.g[a][i0] = self.w.g[a][i_n];
                        self.w.fs[a][i0] = self.w.fs[a][i_n];
                        self.w.rf[a][i0] = self.w.rf[a][i_n];
                    }
                }
            }
        }
    }

    #[inline(never)]
    pub(super) fn pressure_step(&mut self, dt: f64, stats: &mut StepStats) -> Result<(), GasError> {
        let lay = self.lay;
        let gas = self.fluid.model == FluidModel::IdealGas;
        let mw = self.fluid.molar_mass;
        let pin = !gas && !self.has_outlet;
        let [nx, ny, nz] = lay.n;
        let rho0 = self.fluid.density;
        // density iterate: gas law from p^n and T^{n+1}; constant otherwise
        for c in 0..lay.len {
            self.w.rho_k[c] = if gas { self.state.rho[c] } else { rho0 };
        }
        // First iterate: p extrapolated from the last two levels (the loop's fixed point does
        // not depend on it, only the number of loops). The ICCG warm start and the first
        // density come from it.
        {
            let s = &mut self.state;
            for (_, c) in lay.interior() {
                let pn = s.p[c];
                let pe = 2.0 * pn - s.p_prev[c];
                if gas && pe > 0.0 {
                    s.p[c] = pe;
                }
                s.p_prev[c] = pn;
            }
        }
        if gas {
            for (_, c) in lay.interior() {
                self.w.rho_k[c] = self.fluid.density(self.state.p[c], self.state.t[c]);
            }
            let (per, rules) = (self.periodic, &self.rules);
            GasSolver::fill_scalar(&lay, per, rules, &mut self.w.rho_k, |r, v| match r.normal {
                Normal::Velocity { rho, .. } => rho,
                _ => v,
            });
        }
        let mut total_it = 0;
        let mut loops = 0;
        let mut change = f64::INFINITY;
        let mut converged = false;
        let mut prev_change = f64::INFINITY;
        let pin_value = self.state.p[lay.idx(1, 1, 1)];
        let inv_hdt = lay.h.map(|h| 1.0 / (h * dt));
        let inv_h2 = lay.h.map(|h| 1.0 / (h * h));
        while loops < MAX_LOOPS {
            loops += 1;
            self.face_coefficients(dt);
            let w = &mut self.w;
            let s = &self.state;
            let m = &mut w.cells;
            m.clear();
            let mut mean = 0.0;
            for k in 1..=nz {
                for j in 1..=ny {
                    for i in 1..=nx {
                        let c = lay.idx(i, j, k);
                        let r = (i - 1) + nx * ((j - 1) + ny * (k - 1));
                        let x = [i, j, k];
                        let (mut diag, mut rhs) = if gas {
                            (
                                w.eps[c] * mw / (crate::R_GAS * s.t[c] * dt * dt),
                                s.mass[c] / (dt * dt),
                            )
                        } else {
                            (0.0, (s.mass[c] - w.eps[c] * rho0) / (dt * dt))
                        };
                        for a in 0..3 {
                            let sa = lay.s[a];
                            rhs -= (w.fs[a][c] - w.fs[a][c - sa]) * inv_hdt[a];
                            let ghi = w.g[a][c] * inv_h2[a];
                            if x[a] < lay.n[a] || self.periodic[a] {
                                m.couple(r, x[a] - 1, a, ghi);
                            } else if ghi > 0.0 {
                                // outlet on the +a face: ghost pressure known
                                diag += ghi;
                                rhs += ghi * s.p[c + sa];
                            }
                            if x[a] == 1 && !self.periodic[a] {
                                let glo = w.g[a][c - sa] * inv_h2[a];
                                if glo > 0.0 {
                                    diag += glo;
                                    rhs += glo * s.p[c - sa];
                                }
                            }
                        }
                        m.diag[r] += diag;
                        m.rhs[r] = rhs;
                        mean += rhs;
                        w.xc[r] = s.p[c];
                    }
                }
            }
            if pin {
                // closed box of a liquid: compatible right-hand side, level fixed at cell 0
                mean /= lay.cells() as f64;
                for v in m.rhs.iter_mut() {
                    *v -= mean;
                }
                m.pin(0, pin_value);
            }
            let st = m
                .solve_with(&mut w.xc, 1e-2 * self.tol, MAX_CG, loops == 1)
                .map_err(|e| GasError::Scene(format!("pressure matrix: {e}")))?;
            total_it += st.iterations;
            stats.pressure = st;
            if !st.converged {
                stats.pressure.iterations = total_it;
                return Err(GasError::NotConverged {
                    system: "pressure",
                    iterations: st.iterations,
                    residual: st.residual,
                });
            }
            let mut dmax: f64 = 0.0;
            let mut pmax: f64 = 0.0;
            let s = &mut self.state;
            for (cell, c) in lay.interior() {
                let pn = w.xc[cell];
                dmax = dmax.max((pn - s.p[c]).abs());
                pmax = pmax.max(pn.abs());
                s.p[c] = pn;
            }
            change = dmax / pmax.max(f64::MIN_POSITIVE);
            let (per, rules) = (self.periodic, &self.rules);
            GasSolver::fill_scalar(&lay, per, rules, &mut s.p, |r, p| match r.normal {
                Normal::Pressure(po) => po,
                _ => p,
            });
            if !gas {
                break;
            }
            for (_, c) in lay.interior() {
                w.rho_k[c] = self.fluid.density(s.p[c], s.t[c]);
            }
            GasSolver::fill_scalar(&lay, per, rules, &mut w.rho_k, |r, v| match r.normal {
                Normal::Velocity { rho, .. } => rho,
                _ => v,
            });
            // The loop is a contraction p_{k+1} = F(p_k) with observed factor q: the error of
            // the iterate is at most q/(1-q) |p_k - p_{k-1}| (a posteriori bound). Stop when
            // the correction or that error bound is below the tolerance; q is trusted only
            // when clearly contracting.
            let q = change / prev_change;
            converged =
                change <= self.tol || (loops > 1 && q < 0.5 && change * q / (1.0 - q) <= self.tol);
            prev_change = change;
            if converged {
                break;
            }
        }
        stats.pressure.iterations = total_it;
        stats.pressure_loops = loops;
        stats.pressure_change = if gas { change } else { 0.0 };
        if gas && !converged {
            return Err(GasError::PressureLoop {
                iterations: loops,
                change,
                tolerance: self.tol,
            });
        }
        // final fluxes and velocities with the last coefficients
        for a in 0..3 {
            let sa = lay.s[a];
            let [b, c] = Layout::tangential(a);
            let lo = if self.periodic[a] { 1 } else { 0 };
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    for xa in lo..=lay.n[a] {
                        let x = Layout::point(a, xa, tb, tc);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let class = self.face_class(a, x, i);
                        let s = &mut self.state;
                        let w = &self.w;
                        match class {
                            FaceClass::Fixed(f, u) => {
                                s.flux[a][i] = f;
                                s.u[a][i] = u;
                            }
                            FaceClass::Free => {
                                let f =
                                    w.fs[a][i] - dt * w.g[a][i] * (s.p[i + sa] - s.p[i]) / lay.h[a];
                                s.flux[a][i] = f;
                                s.u[a][i] = f / w.rf[a][i];
                            }
                        }
                    }
                }
            }
        }
        // continuity: new mass, density; mass_prev <- old mass (the weight of the new T)
        let s = &mut self.state;
        for (_, c) in lay.interior() {
            let mut div = 0.0;
            for a in 0..3 {
                div += (s.flux[a][c] - s.flux[a][c - lay.s[a]]) / lay.h[a];
            }
            s.mass_prev[c] = s.mass[c];
            if gas {
                s.mass[c] -= dt * div;
                s.rho[c] = s.mass[c] / self.w.eps[c];
            } else {
                s.mass[c] = self.w.eps[c] * rho0;
                s.rho[c] = rho0;
            }
        }
        let per = self.periodic;
        for a in 0..3 {
            fill_periodic_faces(&lay, per, &mut s.flux[a], a);
        }
        GasSolver::fill_velocity(&lay, per, &self.rules, &mut s.u);
        Ok(())
    }
}

/// Periodic copies of a face array of component `comp`: face 0 = face n along `comp`,
/// face n+1 = face 1, and the ghost layers along the other periodic axes.
pub(super) fn fill_periodic_faces(lay: &Layout, periodic: [bool; 3], f: &mut [f64], comp: usize) {
    for a in 0..3 {
        if !periodic[a] {
            continue;
        }
        let sa = lay.s[a];
        let n = lay.n[a];
        for c in 0..lay.len {
            let x = lay.coords(c);
            if a == comp {
                if x[a] == 0 {
                    f[c] = f[c + n * sa];
                } else if x[a] == n + 1 {
                    f[c] = f[c - n * sa];
                }
            } else if x[a] == 0 {
                f[c] = f[c + n * sa];
            } else if x[a] == n + 1 {
                f[c] = f[c - n * sa];
            }
        }
    }
}
