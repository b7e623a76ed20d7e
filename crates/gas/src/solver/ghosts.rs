//! Boundary rules and ghost cells: every boundary face's rule at a time, and the ghost values
//! of cell-centred and face fields (periodic copies, else what the face's rule prescribes).

use super::GasSolver;
use crate::boundary::{FaceRule, Normal};
use crate::layout::Layout;

impl GasSolver {
    /// Evaluate every boundary-face rule at `time`.
    pub(crate) fn update_rules(&mut self, time: f64) {
        for f in 0..6 {
            for m in 0..self.rules[f].len() {
                let k = self.face_kind[f][m] as usize;
                self.rules[f][m] = self.kinds[k].rule(time, f / 2, &self.fluid);
            }
        }
    }

    /// Fill the face ghosts of a cell-centred field: periodic copies, else `pick(rule, phi_1)`.
    pub(crate) fn fill_scalar(
        lay: &Layout,
        periodic: [bool; 3],
        rules: &[Vec<FaceRule>; 6],
        field: &mut [f64],
        pick: impl Fn(&FaceRule, f64) -> f64,
    ) {
        for f in 0..6 {
            let a = f / 2;
            let [b, c] = Layout::tangential(a);
            let (g, inner, opp) = if f % 2 == 0 {
                (0, 1, lay.n[a])
            } else {
                (lay.n[a] + 1, lay.n[a], 1)
            };
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    let mut x = Layout::point(a, g, tb, tc);
                    let ig = lay.idx(x[0], x[1], x[2]);
                    if periodic[a] {
                        x[a] = opp;
                        field[ig] = field[lay.idx(x[0], x[1], x[2])];
                    } else {
                        x[a] = inner;
                        let v1 = field[lay.idx(x[0], x[1], x[2])];
                        let r = &rules[f][(tb - 1) + lay.n[b] * (tc - 1)];
                        field[ig] = pick(r, v1);
                    }
                }
            }
        }
    }

    /// Boundary values of the face velocities: the normal component on the box faces (walls,
    /// influx; an outlet face keeps its computed value) and the tangential ghosts.
    pub(crate) fn fill_velocity(
        lay: &Layout,
        periodic: [bool; 3],
        rules: &[Vec<FaceRule>; 6],
        u: &mut [Vec<f64>; 3],
    ) {
        for comp in 0..3 {
            let [b, c] = Layout::tangential(comp);
            // normal component on the faces of axis `comp`
            for tc in 1..=lay.n[c] {
                for tb in 1..=lay.n[b] {
                    let mut x = [0; 3];
                    x[b] = tb;
                    x[c] = tc;
                    let m = (tb - 1) + lay.n[b] * (tc - 1);
                    let n = lay.n[comp];
                    if periodic[comp] {
                        x[comp] = n;
                        let vn = u[comp][lay.idx(x[0], x[1], x[2])];
                        x[comp] = 1;
                        let v1 = u[comp][lay.idx(x[0], x[1], x[2])];
                        x[comp] = 0;
                        u[comp][lay.idx(x[0], x[1], x[2])] = vn;
                        x[comp] = n + 1;
                        u[comp][lay.idx(x[0], x[1], x[2])] = v1;
                        continue;
                    }
                    for (side, pos) in [(0, 0), (1, n)] {
                        x[comp] = pos;
                        let i = lay.idx(x[0], x[1], x[2]);
                        match rules[2 * comp + side][m].normal {
                            Normal::Wall => u[comp][i] = 0.0,
                            Normal::Velocity { u: un, .. } => u[comp][i] = un,
                            Normal::Pressure(_) => {}
                        }
                    }
                }
            }
            // tangential ghosts along the other two axes
            for a in [b, c] {
                let other = 3 - a - comp;
                let (lo_c, hi_c) = if periodic[comp] {
                    (0, lay.n[comp] + 1)
                } else {
                    (0, lay.n[comp])
                };
                for to in 1..=lay.n[other] {
                    for tcomp in lo_c..=hi_c {
                        for side in 0..2 {
                            let mut x = [0; 3];
                            x[other] = to;
                            x[comp] = tcomp;
                            let (g, inner, opp) = if side == 0 {
                                (0, 1, lay.n[a])
                            } else {
                                (lay.n[a] + 1, lay.n[a], 1)
                            };
                            x[a] = g;
                            let ig = lay.idx(x[0], x[1], x[2]);
                            if periodic[a] {
                                x[a] = opp;
                                u[comp][ig] = u[comp][lay.idx(x[0], x[1], x[2])];
                            } else {
                                x[a] = inner;
                                let v1 = u[comp][lay.idx(x[0], x[1], x[2])];
                                let r = &rules[2 * a + side][lay.face_cell(a, x)];
                                u[comp][ig] = r.velocity[comp].apply(v1);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Ghost values of every state field for the current rules.
    pub(crate) fn fill_all_ghosts(&mut self) {
        let (lay, per) = (self.lay, self.periodic);
        let s = &mut self.state;
        Self::fill_scalar(&lay, per, &self.rules, &mut s.t, |r, t| {
            r.temperature.apply(t)
        });
        Self::fill_scalar(&lay, per, &self.rules, &mut s.eps, |r, e| {
            r.porosity.unwrap_or(e)
        });
        Self::fill_scalar(&lay, per, &self.rules, &mut self.w.eps, |r, e| {
            r.porosity.unwrap_or(e)
        });
        Self::fill_scalar(&lay, per, &self.rules, &mut s.p, |r, p| match r.normal {
            Normal::Pressure(po) => po,
            _ => p,
        });
        // density: influx ghosts carry the inflow density, others zero gradient
        Self::fill_scalar(&lay, per, &self.rules, &mut s.rho, |r, rho| {
            match r.normal {
                Normal::Velocity { rho: ri, .. } => ri,
                _ => rho,
            }
        });
        // ghost mass = ghost eps * ghost rho
        for c in lay.ghosts() {
            s.mass[c] = s.eps[c] * s.rho[c];
            s.mass_prev[c] = s.mass[c];
        }
        Self::fill_velocity(&lay, per, &self.rules, &mut s.u);
    }
}
