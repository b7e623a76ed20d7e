//! Energy equation, seed Eq. 21, semi-implicit:
//!
//! `(mass cp / dt + heat_coeff) T' - div(eps k_eff grad T') = mass_prev cp T / dt - cp div(F T_f) + heat_source`
//!
//! with the min-mod TVD face temperature `T_f` of the old field, the mass fluxes `F` of the last
//! step (consistent with `mass - mass_prev = -dt div F`), central implicit conduction with the
//! Syamlal-Gidaspow `eps k_eff = (1 - sqrt(1 - eps)) k_f` (seed Eq. 7) and the interphase heat
//! `heat_source - heat_coeff T'` (W/m3). Boundary ghosts `T_b = a T_1 + c` enter the conduction.
//!
//! The conductivity follows `gas.properties` at the old temperature: on a face, k_f at the mean
//! temperature of the face's two cells (on a box face with a fixed temperature the ghost's
//! mirror makes that the wall's), times the mean of the two cells' `eps k_eff / k_f`.

use super::{GasSolver, MAX_CG};
use crate::iccg::SolveStats;
use crate::layout::Layout;
use crate::properties::GasProperties;
use crate::tvd::face;
use crate::GasError;

/// eps k_eff / k_f for porosity `eps` (Syamlal and Gidaspow 1985).
#[inline]
pub fn eps_k_eff(eps: f64) -> f64 {
    1.0 - (1.0 - eps).max(0.0).sqrt()
}

/// `k_f / h^2` on the face between cells at temperatures `t0` and `t1`, for a spacing `h`:
/// `kf_h2` (the constant k_f's) for constant properties, else k_f at `(t0 + t1) / 2`.
#[inline]
fn face_kf_h2(props: &GasProperties, kf_h2: f64, h: f64, t0: f64, t1: f64) -> f64 {
    if props.is_constant() {
        kf_h2
    } else {
        props.conductivity(0.5 * (t0 + t1)) / (h * h)
    }
}

impl GasSolver {
    #[inline(never)]
    pub(super) fn energy_step(&mut self, dt: f64) -> Result<SolveStats, GasError> {
        let lay = self.lay;
        let conv = self.convection;
        let cp = self.cp;
        let kf = self.kf;
        let props = self.props;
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
                        let tf = face(conv, f, lo2, s.t[i], s.t[i + sa], hi2);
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
                        let kh = face_kf_h2(&props, kf_h2[a], lay.h[a], s.t[c], s.t[c + sa]);
                        let khi = 0.5 * (ek + ekf[c + sa]) * kh;
                        if x[a] < lay.n[a] || self.periodic[a] {
                            m.couple(r, x[a] - 1, a, khi);
                        } else {
                            let g = self.rules[2 * a + 1][lay.face_cell(a, x)].temperature;
                            diag += khi * (1.0 - g.a);
                            rhs += khi * g.c;
                        }
                        if x[a] == 1 && !self.periodic[a] {
                            let kh = face_kf_h2(&props, kf_h2[a], lay.h[a], s.t[c], s.t[c - sa]);
                            let klo = 0.5 * (ek + ekf[c - sa]) * kh;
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
        // The conduction through the box faces is accounted with the conductivities the
        // solve used: those of the old temperatures.
        let t_old = (!props.is_constant()).then(|| self.state.t.clone());
        let s = &mut self.state;
        for (cell, c) in lay.interior() {
            s.t[c] = w.xc[cell];
        }
        let per = self.periodic;
        GasSolver::fill_scalar(&lay, per, &self.rules, &mut s.t, |r, t| {
            r.temperature.apply(t)
        });
        self.account_boundary_enthalpy(dt, t_old.as_deref());
        Ok(st)
    }
}

impl GasSolver {
    /// Add this step's enthalpy through the box faces to the state's running totals, exactly
    /// as the update above discretises it: the convective fluxes `F cp T_f` (in `w.face`) and
    /// the conduction `eps k_eff (T_b - T_1)` through every non-periodic box face, with the new
    /// temperature. With it, `total_enthalpy` changes by `boundary_enthalpy` plus the
    /// interphase heat, to the energy solve's tolerance (the energy balance a run checks).
    /// `t_old`: the temperature before the step, for temperature-dependent conductivities.
    fn account_boundary_enthalpy(&mut self, dt: f64, t_old: Option<&[f64]>) {
        let lay = self.lay;
        let (cp, kf, t_ref, props) = (self.cp, self.kf, self.t_ref, self.props);
        let v = lay.volume();
        let w = &self.w;
        let s = &self.state;
        let (mut net, mut gross) = (0.0, 0.0);
        for a in (0..3).filter(|&a| !self.periodic[a]) {
            let sa = lay.s[a];
            let n = lay.n[a];
            let [b, c] = Layout::tangential(a);
            let area_dt = v / lay.h[a] * dt;
            let kf_h2 = kf / (lay.h[a] * lay.h[a]);
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    // (face index, first interior cell, +1 if the flux along +a enters, face)
                    let lo = Layout::point(a, 1, tb, tc);
                    let hi = Layout::point(a, n, tb, tc);
                    for (x, sign, f) in [(lo, 1.0, 2 * a), (hi, -1.0, 2 * a + 1)] {
                        let cell = lay.idx(x[0], x[1], x[2]);
                        let ghost = if sign > 0.0 { cell - sa } else { cell + sa };
                        let face = if sign > 0.0 { ghost } else { cell };
                        let flux = s.flux[a][face];
                        let conv = sign * w.face[a][face] * area_dt;
                        let g = self.rules[f][lay.face_cell(a, x)].temperature;
                        let kh = match t_old {
                            Some(t) => face_kf_h2(&props, kf_h2, lay.h[a], t[cell], t[ghost]),
                            None => kf_h2,
                        };
                        let k = 0.5 * (w.cell[cell] + w.cell[ghost]) * kh;
                        let cond = k * (g.c - (1.0 - g.a) * s.t[cell]) * v * dt;
                        net += conv + cond;
                        gross += (conv - sign * flux * cp * t_ref * area_dt).abs() + cond.abs();
                    }
                }
            }
        }
        self.state.boundary_enthalpy += net;
        self.state.boundary_turnover += gross;
    }
}
