//! Energy equation, seed Eq. 21, semi-implicit:
//!
//! `(mass cp / dt + heat_coeff) T' - div(eps k_eff grad T') = mass_prev cp T / dt - cp div(F T_f) + heat_source`
//!
//! with the min-mod TVD face temperature `T_f` of the old field, the mass fluxes `F` of the last
//! step (consistent with `mass - mass_prev = -dt div F`), central implicit conduction with the
//! Syamlal-Gidaspow `eps k_eff = (1 - sqrt(1 - eps)) k_f` (seed Eq. 7) and the interphase heat
//! `heat_source - heat_coeff T'` (W/m3). Boundary ghosts `T_b = a T_1 + c` enter the conduction.

use super::iccg::SolveStats;
use super::layout::Layout;
use super::solver::{GasSolver, MAX_CG};
use super::tvd::face_value;
use super::GasError;

/// eps k_eff / k_f for porosity `eps` (Syamlal and Gidaspow 1985).
#[inline]
pub fn eps_k_eff(eps: f64) -> f64 {
    1.0 - (1.0 - eps).max(0.0).sqrt()
}

impl GasSolver {
    #[inline(never)]
    pub(super) fn energy_step(&mut self, dt: f64) -> Result<SolveStats, GasError> {
        let lay = self.lay;
        let cp = self.cp;
        let kf = self.kf;
        let s = &self.state;
        let w = &mut self.w;
        // convective enthalpy fluxes F cp T_f on every face (face 0 == face n when periodic)
        for a in 0..3 {
            let sa = lay.s[a];
            let n = lay.n[a];
            let [b, c] = Layout::tangential(a);
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    for xa in 0..=n {
                        let x = Layout::point(a, xa, tb, tc);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let f = s.flux[a][i];
                        let lo2 = (xa >= 1).then(|| s.t[i - sa]);
                        let hi2 = (xa + 2 <= n + 1).then(|| s.t[i + 2 * sa]);
                        let tf = face_value(f, lo2, s.t[i], s.t[i + sa], hi2);
                        w.face[a][i] = f * cp * tf;
                    }
                    if self.periodic[a] {
                        let mut x = Layout::point(a, n, tb, tc);
                        let hn = w.face[a][lay.idx(x[0], x[1], x[2])];
                        x[a] = 0;
                        w.face[a][lay.idx(x[0], x[1], x[2])] = hn;
                    }
                }
            }
        }
        // eps k_eff / k_f once per cell (ghosts included), in the cell scratch array
        for (e, &x) in w.cell.iter_mut().zip(&w.eps) {
            *e = eps_k_eff(x);
        }
        let ekf = &w.cell;
        let cp_dt = cp / dt;
        let inv_h = lay.h.map(|h| 1.0 / h);
        let kf_h2 = lay.h.map(|h| kf / (h * h));
        let m = &mut w.cells;
        m.clear();
        let [nx, ny, nz] = lay.n;
        for k in 1..=nz {
            for j in 1..=ny {
                for i in 1..=nx {
                    let c = lay.idx(i, j, k);
                    let r = (i - 1) + nx * ((j - 1) + ny * (k - 1));
                    let x = [i, j, k];
                    let ek = ekf[c];
                    let mut diag = s.mass[c] * cp_dt + w.hc[c];
                    let mut rhs = s.mass_prev[c] * cp_dt * s.t[c] + w.hs[c];
                    for a in 0..3 {
                        let sa = lay.s[a];
                        rhs -= (w.face[a][c] - w.face[a][c - sa]) * inv_h[a];
                        // +a face
                        let khi = 0.5 * (ek + ekf[c + sa]) * kf_h2[a];
                        if x[a] < lay.n[a] || self.periodic[a] {
                            m.couple(r, x[a] - 1, a, khi);
                        } else {
                            let g = self.rules[2 * a + 1][lay.face_cell(a, x)].temperature;
                            diag += khi * (1.0 - g.a);
                            rhs += khi * g.c;
                        }
                        if x[a] == 1 && !self.periodic[a] {
                            let klo = 0.5 * (ek + ekf[c - sa]) * kf_h2[a];
                            let g = self.rules[2 * a][lay.face_cell(a, x)].temperature;
                            diag += klo * (1.0 - g.a);
                            rhs += klo * g.c;
                        }
                    }
                    m.diag[r] += diag;
                    m.rhs[r] = rhs;
                    w.xc[r] = s.t[c];
                }
            }
        }
        let st =
            m.solve(&mut w.xc, 1e-2 * self.tol, MAX_CG)
                .map_err(|_| GasError::NotConverged {
                    system: "energy",
                    iterations: 0,
                    residual: f64::NAN,
                })?;
        if !st.converged {
            return Err(GasError::NotConverged {
                system: "energy",
                iterations: st.iterations,
                residual: st.residual,
            });
        }
        let s = &mut self.state;
        for (cell, c) in lay.interior() {
            s.t[c] = w.xc[cell];
        }
        let per = self.periodic;
        GasSolver::fill_scalar(&lay, per, &self.rules, &mut s.t, |r, t| {
            r.temperature.apply(t)
        });
        Ok(st)
    }
}
