//! Intermediate velocity u* (seed Eqs. 16-17), one ICCG solve per component:
//!
//! `(M/dt - Q_d) u* = M u^n / dt - div(F u)^n + Q_o u^n + alpha + M g`,  `M = (eps rho)^n` on the face,
//!
//! `Q_d u_a = d_a(2 eps mu d_a u_a) + sum_{b != a} d_b(eps mu d_b u_a)` (the diagonal part of the
//! viscous operator, implicit), `Q_o` the remainder (cross terms and `-2/3 d_a(eps mu div u)`,
//! explicit), conservative min-mod TVD momentum convection with the last step's mass fluxes.
//! Faces on the box are not unknowns: walls and influx faces are fixed, an outlet face gets the
//! explicit local update `u* = u^n + dt (g + alpha / M)` (zero normal gradient of the transport).
//!
//! The viscosity follows `gas.properties` at the old temperature: `mu(T_c)` at a cell centre
//! (the normal stresses and `eps mu div u`), and on an edge (the shear stresses) the viscosity
//! at the mean temperature of the edge's four cells (next to a wall of fixed temperature the
//! ghosts' mirror makes that the wall's; a ghost cell's own value is never used).

use super::{GasSolver, MAX_CG};
use crate::boundary::Normal;
use crate::iccg::SolveStats;
use crate::layout::Layout;
use crate::tvd::face;
use crate::GasError;

impl GasSolver {
    #[inline(never)]
    pub(super) fn momentum_step(&mut self, dt: f64) -> Result<[Option<SolveStats>; 3], GasError> {
        let lay = self.lay;
        let conv = self.convection;
        let props = self.props;
        let s = &self.state;
        let w = &mut self.w;
        // div u at cell centres (for the explicit -2/3 part), ghosts zero-gradient / periodic
        for k in 1..=lay.n[2] {
            for j in 1..=lay.n[1] {
                for i in 1..=lay.n[0] {
                    let c = lay.idx(i, j, k);
                    let mut d = 0.0;
                    for a in 0..3 {
                        d += (s.u[a][c] - s.u[a][c - lay.s[a]]) / lay.h[a];
                    }
                    w.cell[c] = d * s.eps[c] * props.viscosity(s.t[c]);
                }
            }
        }
        GasSolver::fill_scalar(&lay, self.periodic, &self.rules, &mut w.cell, |_, v| v);
        let mut out = [None; 3];
        // multiplications instead of divisions in the face loops
        let inv_dt = 1.0 / dt;
        let inv_h = lay.h.map(|h| 1.0 / h);
        let inv_h2 = lay.h.map(|h| 1.0 / (h * h));
        for a in 0..3 {
            let sa = lay.s[a];
            let na = lay.n[a];
            let per_a = self.periodic[a];
            let [b, c] = Layout::tangential(a);
            // outlet faces: explicit local update; fixed faces copy u^n (already set by the rules)
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    for xa in [0, na] {
                        let x = Layout::point(a, xa, tb, tc);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let side = usize::from(xa == na);
                        w.ustar[a][i] = s.u[a][i];
                        if per_a {
                            continue;
                        }
                        if let Normal::Pressure(_) =
                            self.rules[2 * a + side][lay.face_cell(a, x)].normal
                        {
                            let inner = if side == 0 { i + sa } else { i };
                            let mf =
                                0.5 * (s.mass[inner] + s.mass[if side == 0 { i } else { i + sa }]);
                            w.ustar[a][i] =
                                s.u[a][i] + dt * (self.gravity[a] + w.alpha[a][inner] / mf);
                        }
                    }
                }
            }
            let m = &mut w.faces[a];
            if m.is_empty() {
                continue;
            }
            m.clear();
            let hi_a = if per_a { na } else { na - 1 };
            let d = m.dims;
            let u = &s.u[a];
            for xc_ in 1..=lay.n[c] {
                for xb_ in 1..=lay.n[b] {
                    for xa in 1..=hi_a {
                        let x = Layout::point(a, xa, xb_, xc_);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let r = (x[0] - 1) + d[0] * ((x[1] - 1) + d[1] * (x[2] - 1));
                        let (cl, cr) = (i, i + sa);
                        let mf = 0.5 * (s.mass[cl] + s.mass[cr]);
                        let mut diag = mf * inv_dt;
                        let mut rhs = mf * u[i] * inv_dt
                            + 0.5 * (w.alpha[a][cl] + w.alpha[a][cr])
                            + mf * self.gravity[a];
                        // --- convection along a (through the cell centres L and R)
                        let top = if per_a { na + 1 } else { na };
                        let f_r = 0.5 * (s.flux[a][i] + s.flux[a][i + sa]);
                        let v_r = face(
                            conv,
                            f_r,
                            Some(u[i - sa]),
                            u[i],
                            u[i + sa],
                            // Across a periodic seam the far node is the image on the other
                            // side (the ghost layer is one deep), so both control volumes of
                            // the seam's face carry the same value: conservative.
                            if xa + 2 <= top {
                                Some(u[i + 2 * sa])
                            } else {
                                (per_a && na >= 2).then(|| u[i + 2 * sa - na * sa])
                            },
                        );
                        let f_l = 0.5 * (s.flux[a][i - sa] + s.flux[a][i]);
                        let v_l = face(
                            conv,
                            f_l,
                            if xa >= 2 {
                                Some(u[i - 2 * sa])
                            } else {
                                (per_a && na >= 2).then(|| u[i - 2 * sa + na * sa])
                            },
                            u[i - sa],
                            u[i],
                            Some(u[i + sa]),
                        );
                        rhs -= (f_r * v_r - f_l * v_l) * inv_h[a];
                        // --- viscous along a: coupling through cell R, boundary neighbours known
                        let kr = 2.0 * props.viscosity(s.t[cr]) * s.eps[cr] * inv_h2[a];
                        if xa < hi_a || per_a {
                            m.couple(r, xa - 1, a, kr);
                        } else {
                            diag += kr;
                            rhs += kr * w.ustar[a][i + sa];
                        }
                        if xa == 1 && !per_a {
                            let kl = 2.0 * props.viscosity(s.t[cl]) * s.eps[cl] * inv_h2[a];
                            diag += kl;
                            rhs += kl * w.ustar[a][i - sa];
                        }
                        // -2/3 d_a(eps mu div u)
                        rhs -= 2.0 / 3.0 * (w.cell[cr] - w.cell[cl]) * inv_h[a];
                        // --- tangential directions
                        for t in [b, c] {
                            let st = lay.s[t];
                            let xt = x[t];
                            let nt = lay.n[t];
                            let tg = &s.t;
                            let mu_hi = props
                                .viscosity(0.25 * (tg[cl] + tg[cr] + tg[cl + st] + tg[cr + st]));
                            let mu_lo = props
                                .viscosity(0.25 * (tg[cl] + tg[cr] + tg[cl - st] + tg[cr - st]));
                            let emu_hi = 0.25
                                * mu_hi
                                * (s.eps[cl] + s.eps[cr] + s.eps[cl + st] + s.eps[cr + st]);
                            let emu_lo = 0.25
                                * mu_lo
                                * (s.eps[cl] + s.eps[cr] + s.eps[cl - st] + s.eps[cr - st]);
                            // convection through the +t and -t edges
                            let fe_hi = 0.5 * (s.flux[t][cl] + s.flux[t][cr]);
                            let ve_hi = face(
                                conv,
                                fe_hi,
                                Some(u[i - st]),
                                u[i],
                                u[i + st],
                                if xt + 2 <= nt + 1 {
                                    Some(u[i + 2 * st])
                                } else {
                                    (self.periodic[t] && nt >= 2).then(|| u[i + 2 * st - nt * st])
                                },
                            );
                            let fe_lo = 0.5 * (s.flux[t][cl - st] + s.flux[t][cr - st]);
                            let ve_lo = face(
                                conv,
                                fe_lo,
                                if xt >= 2 {
                                    Some(u[i - 2 * st])
                                } else {
                                    (self.periodic[t] && nt >= 2).then(|| u[i - 2 * st + nt * st])
                                },
                                u[i - st],
                                u[i],
                                Some(u[i + st]),
                            );
                            rhs -= (fe_hi * ve_hi - fe_lo * ve_lo) * inv_h[t];
                            // explicit cross term d_t(eps mu d_a u_t)
                            let ut = &s.u[t];
                            rhs += (emu_hi * (ut[cr] - ut[cl])
                                - emu_lo * (ut[cr - st] - ut[cl - st]))
                                * (inv_h[a] * inv_h[t]);
                            // implicit d_t(eps mu d_t u_a)
                            let khi = emu_hi * inv_h2[t];
                            if xt < nt || self.periodic[t] {
                                m.couple(r, xt - 1, t, khi);
                            } else {
                                let g = self.rules[2 * t + 1][lay.face_cell(t, x)].velocity[a];
                                diag += khi * (1.0 - g.a);
                                rhs += khi * g.c;
                            }
                            if xt == 1 && !self.periodic[t] {
                                let klo = emu_lo * inv_h2[t];
                                let g = self.rules[2 * t][lay.face_cell(t, x)].velocity[a];
                                diag += klo * (1.0 - g.a);
                                rhs += klo * g.c;
                            }
                        }
                        m.diag[r] += diag;
                        m.rhs[r] = rhs;
                        w.xf[a][r] = u[i];
                    }
                }
            }
            let st = m
                .solve(&mut w.xf[a], 1e-2 * self.tol, MAX_CG)
                .map_err(|e| GasError::Scene(format!("momentum matrix: {e}")))?;
            if !st.converged {
                return Err(GasError::NotConverged {
                    system: ["momentum x", "momentum y", "momentum z"][a],
                    iterations: st.iterations,
                    residual: st.residual,
                });
            }
            for xc_ in 1..=lay.n[c] {
                for xb_ in 1..=lay.n[b] {
                    for xa in 1..=hi_a {
                        let x = Layout::point(a, xa, xb_, xc_);
                        let i = lay.idx(x[0], x[1], x[2]);
                        let r = (x[0] - 1) + d[0] * ((x[1] - 1) + d[1] * (x[2] - 1));
                        w.ustar[a][i] = w.xf[a][r];
                    }
                }
            }
            out[a] = Some(st);
        }
        // ghosts of u* (tangential) are not needed: the pressure step uses faces only
        Ok(out)
    }
}
