//! The gas solver: state, coupling inputs, boundary rules, ghost cells and the step driver.
//! The three stages of a step live in [`super::energy`], [`super::momentum`] and
//! [`super::pressure`].
//!
//! Time levels: the energy equation is solved first with the mass fluxes of the previous step
//! (seed Eq. 21 uses `u^n`). To make it exactly conservative the temperature is paired with the
//! mass `(eps rho)` it was solved with: [`GasState::mass_prev`]. The gas enthalpy is
//! `sum cp mass_prev T V`, and the continuity update `mass - mass_prev = -dt div F` holds to
//! round-off, so a uniform temperature stays uniform and the enthalpy changes only by boundary
//! fluxes and the interphase heat.

use super::boundary::{self, BoundaryKind, FaceRule, Fluid, Normal};
use super::iccg::{SolveStats, Stencil7};
use super::layout::Layout;
use super::GasError;
use hotbed_model::grid::Grid;
pub use hotbed_model::interface::DemFields;
use hotbed_model::interface::GasToDem;
use hotbed_model::scene::{FluidModel, Scene};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The complete evolving state (padded arrays, see [`Layout`]). Restoring it and stepping again
/// gives bit-identical results: the ICCG warm starts are the fields themselves.
#[derive(Debug, Serialize, Deserialize)]
pub struct GasState {
    /// Time \[s\].
    pub time: f64,
    /// Fluid steps taken.
    pub steps: u64,
    /// Porosity eps^n \[-\] (the level of `mass`).
    pub eps: Vec<f64>,
    /// Gas mass per volume eps rho at level n \[kg/m3\].
    pub mass: Vec<f64>,
    /// eps rho at level n-1, the weight paired with `t` (see the module doc) \[kg/m3\].
    pub mass_prev: Vec<f64>,
    /// Density \[kg/m3\].
    pub rho: Vec<f64>,
    /// Pressure \[Pa\].
    pub p: Vec<f64>,
    /// Pressure of the step before (level n-1) \[Pa\]: the velocity-pressure loop starts
    /// from the extrapolation `2 p^n - p^{n-1}`.
    pub p_prev: Vec<f64>,
    /// Temperature \[K\].
    pub t: Vec<f64>,
    /// Face velocities u, v, w \[m/s\] (interstitial).
    pub u: [Vec<f64>; 3],
    /// Face mass fluxes eps rho u of the last step \[kg/(m2 s)\].
    pub flux: [Vec<f64>; 3],
    /// Net enthalpy into the gas through the box faces since t = 0 (convection and
    /// conduction, as the energy equation discretises them) \[J\].
    #[serde(default)]
    pub boundary_enthalpy: f64,
    /// The sum of the same face terms' magnitudes, convection counted above the initial gas
    /// temperature: the heat the faces carried in or out \[J\] (the scale of the balance).
    #[serde(default)]
    pub boundary_turnover: f64,
}

impl Clone for GasState {
    fn clone(&self) -> Self {
        GasState {
            time: self.time,
            steps: self.steps,
            eps: self.eps.clone(),
            mass: self.mass.clone(),
            mass_prev: self.mass_prev.clone(),
            rho: self.rho.clone(),
            p: self.p.clone(),
            p_prev: self.p_prev.clone(),
            t: self.t.clone(),
            u: self.u.clone(),
            flux: self.flux.clone(),
            boundary_enthalpy: self.boundary_enthalpy,
            boundary_turnover: self.boundary_turnover,
        }
    }
    /// Field-wise, reusing the allocations (the per-step backup must not allocate).
    fn clone_from(&mut self, s: &Self) {
        self.time = s.time;
        self.steps = s.steps;
        self.eps.clone_from(&s.eps);
        self.mass.clone_from(&s.mass);
        self.mass_prev.clone_from(&s.mass_prev);
        self.rho.clone_from(&s.rho);
        self.p.clone_from(&s.p);
        self.p_prev.clone_from(&s.p_prev);
        self.t.clone_from(&s.t);
        self.boundary_enthalpy = s.boundary_enthalpy;
        self.boundary_turnover = s.boundary_turnover;
        for a in 0..3 {
            self.u[a].clone_from(&s.u[a]);
            self.flux[a].clone_from(&s.flux[a]);
        }
    }
}

/// Statistics of one fluid step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    /// Energy solve (None when `gas.energy = false`).
    pub energy: Option<SolveStats>,
    /// Intermediate-velocity solves u*, v*, w* (None for an axis without interior faces).
    pub momentum: [Option<SolveStats>; 3],
    /// Pressure solves: total ICCG iterations over the loop, the last solve's residual.
    pub pressure: SolveStats,
    /// Velocity-pressure loop iterations.
    pub pressure_loops: usize,
    /// Final relative pressure change of the loop.
    pub pressure_change: f64,
}

/// Scratch arrays, allocated once.
#[derive(Clone, Debug)]
pub(super) struct Work {
    pub eps: Vec<f64>,
    pub beta: Vec<f64>,
    pub alpha: [Vec<f64>; 3],
    pub hs: Vec<f64>,
    pub hc: Vec<f64>,
    pub ustar: [Vec<f64>; 3],
    pub g: [Vec<f64>; 3],
    pub fs: [Vec<f64>; 3],
    pub rf: [Vec<f64>; 3],
    pub face: [Vec<f64>; 3],
    pub cell: Vec<f64>,
    pub rho_k: Vec<f64>,
    pub cells: Stencil7,
    pub xc: Vec<f64>,
    pub faces: [Stencil7; 3],
    pub xf: [Vec<f64>; 3],
    pub backup: Option<GasState>,
}

/// The gas-phase solver on one scene.
#[derive(Clone, Debug)]
pub struct GasSolver {
    pub(super) grid: Grid,
    pub(super) lay: Layout,
    pub(super) fluid: Fluid,
    /// Conductivity k_f \[W/(m K)\] (at `t_ref`).
    pub(super) kf: f64,
    /// Viscosity mu(T) and conductivity k_f(T) (`gas.properties`), through the scene's values
    /// at `t_ref`.
    pub(super) props: super::properties::GasProperties,
    /// Heat capacity Cp \[J/(kg K)\].
    pub(super) cp: f64,
    pub(super) gravity: [f64; 3],
    pub(super) tol: f64,
    pub(super) energy: bool,
    /// The initial gas temperature, the reference of `GasState::boundary_turnover` \[K\].
    pub(super) t_ref: f64,
    /// Convection face values (`gas.convection`).
    pub(super) convection: super::tvd::Convection,
    pub(super) dt_fluid: f64,
    pub(super) periodic: [bool; 3],
    /// A pressure outlet exists (else a constant-density pressure is pinned).
    pub(super) has_outlet: bool,
    kinds: Vec<Arc<dyn BoundaryKind>>,
    face_kind: [Vec<u16>; 6],
    pub(super) rules: [Vec<FaceRule>; 6],
    pub(super) state: GasState,
    input: DemFields,
    pub(super) w: Work,
    last: StepStats,
}

/// Largest CG iteration count before a solve counts as failed.
pub(super) const MAX_CG: usize = 5000;
/// Largest number of velocity-pressure iterations.
pub(super) const MAX_LOOPS: usize = 100;

impl GasSolver {
    /// Build the solver and its initial state from a scene: gas at rest (or at the scene's
    /// initial velocity), temperature `gas.temperature`, hydrostatic pressure around
    /// `gas.pressure`, porosity 1 until coupling inputs arrive.
    pub fn new(scene: &Scene) -> Result<GasSolver, GasError> {
        let g = &scene.gas;
        let grid = scene.domain.grid();
        let lay = Layout::new(&grid);
        let fluid = Fluid {
            model: g.model,
            density: g.density.unwrap_or(0.0),
            molar_mass: g.molar_mass,
            pressure: g.pressure,
        };
        if g.model == FluidModel::ConstantDensity
            && fluid.density.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return Err(GasError::Scene(
                "constant_density needs gas.density > 0".into(),
            ));
        }
        if !(g.tolerance > 0.0 && g.tolerance < 1.0) {
            return Err(GasError::Scene(format!(
                "gas.tolerance = {} must lie in (0, 1)",
                g.tolerance
            )));
        }
        let faces = g.boundaries.faces();
        let mut kinds: Vec<Arc<dyn BoundaryKind>> =
            faces.iter().map(|b| boundary::from_scene(b)).collect();
        let mut periodic = [false; 3];
        for a in 0..3 {
            let (lo, hi) = (kinds[2 * a].is_periodic(), kinds[2 * a + 1].is_periodic());
            if lo != hi {
                return Err(GasError::Scene(format!(
                    "gas.boundaries: periodic along {} needs both faces periodic",
                    ["x", "y", "z"][a]
                )));
            }
            periodic[a] = lo;
        }
        let mut face_kind: [Vec<u16>; 6] =
            std::array::from_fn(|f| vec![f as u16; lay.face_cells(f)]);
        let names = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];
        for (nz, noz) in g.nozzles.iter().enumerate() {
            let f = names
                .iter()
                .position(|n| *n == noz.face)
                .ok_or_else(|| GasError::Scene(format!("gas.nozzles[{nz}].face = {}", noz.face)))?;
            if periodic[f / 2] {
                return Err(GasError::Scene(format!(
                    "gas.nozzles[{nz}] sits on a periodic face"
                )));
            }
            kinds.push(Arc::new(boundary::nozzle::Nozzle { spec: noz.clone() }));
            let id = (kinds.len() - 1) as u16;
            let [b, c] = Layout::tangential(f / 2);
            let mut hit = 0;
            for tc in 0..lay.n[c] {
                for tb in 0..lay.n[b] {
                    let xb = (tb as f64 + 0.5) * lay.h[b];
                    let xc = (tc as f64 + 0.5) * lay.h[c];
                    if xb >= noz.span_a[0]
                        && xb <= noz.span_a[1]
                        && xc >= noz.span_b[0]
                        && xc <= noz.span_b[1]
                    {
                        face_kind[f][tb + lay.n[b] * tc] = id;
                        hit += 1;
                    }
                }
            }
            if hit == 0 {
                return Err(GasError::Scene(format!(
                    "gas.nozzles[{nz}]: the patch covers no cell centre of face {}",
                    noz.face
                )));
            }
            // The nozzle blows through whole cells (those whose centre lies in its span). A span
            // whose edges sit on cell centres takes the cells on both sides: a 1-cell span would
            // blow through 2 cells, twice its mass flow. Refuse a patch more than half a cell
            // wider or narrower than its span.
            for (key, span, axis) in [("span_a", noz.span_a, b), ("span_b", noz.span_b, c)] {
                let h = lay.h[axis];
                let cells = (0..lay.n[axis])
                    .filter(|&i| {
                        let x = (i as f64 + 0.5) * h;
                        x >= span[0] && x <= span[1]
                    })
                    .count();
                let (covered, width) = (cells as f64 * h, span[1] - span[0]);
                if (covered - width).abs() > 0.5 * h * (1.0 + 1e-9) {
                    return Err(GasError::Scene(format!(
                        "gas.nozzles[{nz}].{key} = [{}, {}] m: its width {width} m covers {cells} \
                         cell(s) of {h} m = {covered} m of face {} (the cells whose centre lies in \
                         the span); put its edges on cell faces so that it blows through the cells \
                         it spans",
                        span[0], span[1], noz.face
                    )));
                }
            }
        }
        let rules: [Vec<FaceRule>; 6] = std::array::from_fn(|f| {
            let r = kinds[f].rule(0.0, f / 2, &fluid);
            vec![r; lay.face_cells(f)]
        });
        let len = lay.len;
        let v = |x: f64| vec![x; len];
        let t0 = g.temperature;
        let rho0 = fluid.density(g.pressure, t0);
        let state = GasState {
            time: 0.0,
            steps: 0,
            eps: v(1.0),
            mass: v(rho0),
            mass_prev: v(rho0),
            rho: v(rho0),
            p: v(g.pressure),
            p_prev: v(g.pressure),
            t: v(t0),
            u: std::array::from_fn(|_| v(0.0)),
            flux: std::array::from_fn(|_| v(0.0)),
            boundary_enthalpy: 0.0,
            boundary_turnover: 0.0,
        };
        let face_dims = |a: usize| {
            let mut d = lay.n;
            if !periodic[a] {
                d[a] -= 1;
            }
            d
        };
        let w = Work {
            eps: v(1.0),
            beta: v(0.0),
            alpha: std::array::from_fn(|_| v(0.0)),
            hs: v(0.0),
            hc: v(0.0),
            ustar: std::array::from_fn(|_| v(0.0)),
            g: std::array::from_fn(|_| v(0.0)),
            fs: std::array::from_fn(|_| v(0.0)),
            rf: std::array::from_fn(|_| v(0.0)),
            face: std::array::from_fn(|_| v(0.0)),
            cell: v(0.0),
            rho_k: v(0.0),
            cells: Stencil7::new(lay.n, periodic),
            xc: vec![0.0; lay.cells()],
            faces: std::array::from_fn(|a| Stencil7::new(face_dims(a), periodic)),
            xf: std::array::from_fn(|a| vec![0.0; face_dims(a).iter().product()]),
            backup: None,
        };
        let has_outlet = g
            .boundaries
            .faces()
            .iter()
            .any(|b| matches!(b, hotbed_model::scene::Boundary::PressureOutlet { .. }));
        let mut s = GasSolver {
            grid,
            lay,
            fluid,
            kf: g.conductivity,
            props: g
                .properties
                .anchored(g.viscosity, g.conductivity, g.temperature),
            cp: g.cp,
            gravity: g.gravity,
            tol: g.tolerance,
            energy: g.energy,
            t_ref: g.temperature,
            convection: g.convection,
            dt_fluid: scene.time.dt_fluid,
            periodic,
            has_outlet,
            kinds,
            face_kind,
            rules,
            state,
            input: DemFields::empty(grid.cells()),
            w,
            last: StepStats::default(),
        };
        s.init_fields(g.initial_velocity);
        Ok(s)
    }

    /// Initial velocity on every face that is not a boundary face, hydrostatic pressure
    /// (referred to the first pressure outlet, else the box centre), density from the gas law.
    fn init_fields(&mut self, u0: [f64; 3]) {
        let lay = self.lay;
        self.update_rules(0.0);
        let mut x_ref = [
            0.5 * self.grid.size[0],
            0.5 * self.grid.size[1],
            0.5 * self.grid.size[2],
        ];
        let mut p_ref = self.fluid.pressure;
        'find: for f in 0..6 {
            for r in &self.rules[f] {
                if let Normal::Pressure(p) = r.normal {
                    let a = f / 2;
                    x_ref[a] = if f % 2 == 0 { 0.0 } else { self.grid.size[a] };
                    p_ref = p;
                    break 'find;
                }
            }
        }
        let rho0 = self.state.rho[0];
        for c in 0..lay.len {
            let x = lay.coords(c);
            let mut dp = 0.0;
            for a in 0..3 {
                let xa = (x[a] as f64 - 0.5) * lay.h[a];
                dp += rho0 * self.gravity[a] * (xa - x_ref[a]);
            }
            self.state.p[c] = p_ref + dp;
            self.state.p_prev[c] = p_ref + dp;
            let t = self.state.t[c];
            let rho = self.fluid.density(self.state.p[c], t);
            self.state.rho[c] = rho;
            self.state.mass[c] = rho;
            self.state.mass_prev[c] = rho;
            for a in 0..3 {
                let ok = if self.periodic[a] {
                    true
                } else {
                    x[a] >= 1 && x[a] < lay.n[a]
                };
                self.state.u[a][c] = if ok { u0[a] } else { 0.0 };
            }
        }
        self.fill_all_ghosts();
        // the mass fluxes of "step 0" are zero (consistent with mass == mass_prev)
    }

    /// Evaluate every boundary-face rule at `time`.
    pub(super) fn update_rules(&mut self, time: f64) {
        for f in 0..6 {
            for m in 0..self.rules[f].len() {
                let k = self.face_kind[f][m] as usize;
                self.rules[f][m] = self.kinds[k].rule(time, f / 2, &self.fluid);
            }
        }
    }

    /// Fill the face ghosts of a cell-centred field: periodic copies, else `pick(rule, phi_1)`.
    pub(super) fn fill_scalar(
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
    pub(super) fn fill_velocity(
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
    pub(super) fn fill_all_ghosts(&mut self) {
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

    /// Set the coupling inputs (validated; on error nothing changes).
    pub fn set_coupling(&mut self, input: &DemFields) -> Result<(), GasError> {
        input.validate(&self.grid)?;
        self.input.clone_from(input);
        Ok(())
    }

    /// The coupling inputs in use.
    pub fn coupling(&self) -> &DemFields {
        &self.input
    }

    /// Advance by one fluid step `dt` \[s\]. On error the state is as before the call.
    pub fn step(&mut self, dt: f64) -> Result<StepStats, GasError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(GasError::StepSize {
                h: dt,
                dt: self.dt_fluid,
            });
        }
        let mut backup = self.w.backup.take().unwrap_or_else(|| self.state.clone());
        backup.clone_from(&self.state);
        let r = self.step_inner(dt);
        if r.is_err() {
            self.state.clone_from(&backup);
        }
        self.w.backup = Some(backup);
        if let Ok(st) = &r {
            self.last = *st;
        }
        r
    }

    /// [`GasSolver::step`] without the per-step backup: on error the state is left partly
    /// updated, and the caller restores its own saved state (the FMU keeps one per
    /// communication step).
    pub(super) fn step_unguarded(&mut self, dt: f64) -> Result<StepStats, GasError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(GasError::StepSize {
                h: dt,
                dt: self.dt_fluid,
            });
        }
        let r = self.step_inner(dt);
        if let Ok(st) = &r {
            self.last = *st;
        }
        r
    }

    fn step_inner(&mut self, dt: f64) -> Result<StepStats, GasError> {
        let lay = self.lay;
        // coupling inputs onto the padded grid
        for (cell, c) in lay.interior() {
            self.w.eps[c] = self.input.porosity[cell];
            self.w.beta[c] = self.input.beta[cell];
            for a in 0..3 {
                self.w.alpha[a][c] = self.input.alpha[a][cell];
            }
            self.w.hs[c] = self.input.heat_source[cell];
            self.w.hc[c] = self.input.heat_coeff[cell];
        }
        if self.state.steps == 0 {
            // The first porosity field is the initial one, not a change of the gas volume.
            for (_, c) in lay.interior() {
                let e = self.w.eps[c];
                self.state.eps[c] = e;
                self.state.mass[c] = e * self.state.rho[c];
                self.state.mass_prev[c] = self.state.mass[c];
            }
        }
        self.update_rules(self.state.time + 0.5 * dt);
        self.fill_all_ghosts();
        Self::fill_scalar(&lay, self.periodic, &self.rules, &mut self.w.beta, |_, b| b);
        for a in 0..3 {
            Self::fill_scalar(
                &lay,
                self.periodic,
                &self.rules,
                &mut self.w.alpha[a],
                |_, v| v,
            );
        }
        let mut stats = StepStats::default();
        if self.energy {
            stats.energy = Some(self.energy_step(dt)?);
        }
        stats.momentum = self.momentum_step(dt)?;
        self.pressure_step(dt, &mut stats)?;
        // new level
        let s = &mut self.state;
        for c in 0..lay.len {
            s.eps[c] = self.w.eps[c];
        }
        s.time += dt;
        s.steps += 1;
        self.check_finite()?;
        Ok(stats)
    }

    fn check_finite(&self) -> Result<(), GasError> {
        let lay = self.lay;
        let s = &self.state;
        for (cell, c) in lay.interior() {
            let bad = [
                ("T", s.t[c]),
                ("p", s.p[c]),
                ("rho", s.rho[c]),
                ("u", s.u[0][c]),
                ("v", s.u[1][c]),
                ("w", s.u[2][c]),
            ]
            .into_iter()
            .find(|(n, v)| !v.is_finite() || (matches!(*n, "T" | "rho") && *v <= 0.0));
            if let Some((field, value)) = bad {
                let (i, j, k) = self.grid.ijk(cell);
                return Err(GasError::Unstable {
                    field,
                    i,
                    j,
                    k,
                    value,
                });
            }
        }
        Ok(())
    }

    /// Advance by `h` \[s\], a whole multiple of the scene's fluid step.
    pub fn advance(&mut self, h: f64) -> Result<StepStats, GasError> {
        let n = steps_in(h, self.dt_fluid)?;
        let mut st = StepStats::default();
        for _ in 0..n {
            st = self.step(self.dt_fluid)?;
        }
        Ok(st)
    }

    // ---- accessors -------------------------------------------------------------------------

    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    pub fn layout(&self) -> &Layout {
        &self.lay
    }
    pub fn time(&self) -> f64 {
        self.state.time
    }
    /// The fluid step of the scene \[s\].
    pub fn dt_fluid(&self) -> f64 {
        self.dt_fluid
    }
    pub fn state(&self) -> &GasState {
        &self.state
    }
    /// Replace the state (e.g. from a saved FMU state); the layout must match.
    pub fn set_state(&mut self, s: &GasState) -> Result<(), GasError> {
        if s.t.len() != self.lay.len {
            return Err(GasError::Scene(format!(
                "state of {} padded cells, grid has {}",
                s.t.len(),
                self.lay.len
            )));
        }
        self.state.clone_from(s);
        Ok(())
    }
    /// Statistics of the last successful step.
    pub fn last_stats(&self) -> StepStats {
        self.last
    }
    /// Gas heat capacity \[J/(kg K)\].
    pub fn cp(&self) -> f64 {
        self.cp
    }

    fn interior(&self, f: &[f64]) -> impl Iterator<Item = f64> + '_ {
        let lay = self.lay;
        let f: Vec<f64> = (0..lay.cells()).map(|c| f[lay.padded(c)]).collect();
        f.into_iter()
    }

    /// Pressure per interior cell \[Pa\] (grid order) into `out`.
    pub fn pressure_into(&self, out: &mut [f64]) {
        self.copy_interior(&self.state.p, out)
    }
    pub fn temperature_into(&self, out: &mut [f64]) {
        self.copy_interior(&self.state.t, out)
    }
    pub fn density_into(&self, out: &mut [f64]) {
        self.copy_interior(&self.state.rho, out)
    }
    pub fn porosity_into(&self, out: &mut [f64]) {
        self.copy_interior(&self.state.eps, out)
    }
    fn copy_interior(&self, f: &[f64], out: &mut [f64]) {
        for (cell, o) in out.iter_mut().enumerate().take(self.lay.cells()) {
            *o = f[self.lay.padded(cell)];
        }
    }
    /// Cell-centred interstitial velocity component `a` \[m/s\]: the mean of the cell's two
    /// faces normal to `a`.
    pub fn velocity_into(&self, a: usize, out: &mut [f64]) {
        let s = self.lay.s[a];
        let u = &self.state.u[a];
        for (cell, o) in out.iter_mut().enumerate().take(self.lay.cells()) {
            let c = self.lay.padded(cell);
            *o = 0.5 * (u[c] + u[c - s]);
        }
    }
    /// Elements `start..start + out.len()` (grid order) of output field `f`: the
    /// cell-centred velocity components, pressure, temperature or density.
    pub fn output_into(&self, f: GasToDem, start: usize, out: &mut [f64]) {
        let lay = self.lay;
        let cells = start..(start + out.len()).min(lay.cells());
        let s = &self.state;
        let centre = match f {
            GasToDem::UGasX | GasToDem::UGasY | GasToDem::UGasZ => {
                let a = f as usize - GasToDem::UGasX as usize;
                let (step, u) = (lay.s[a], &s.u[a]);
                for (o, cell) in out.iter_mut().zip(cells) {
                    let c = lay.padded(cell);
                    *o = 0.5 * (u[c] + u[c - step]);
                }
                return;
            }
            GasToDem::PGas => &s.p,
            GasToDem::TGas => &s.t,
            GasToDem::RhoGas => &s.rho,
        };
        for (o, cell) in out.iter_mut().zip(cells) {
            *o = centre[lay.padded(cell)];
        }
    }
    /// Pressure, temperature, density as owned vectors (grid order).
    pub fn pressure(&self) -> Vec<f64> {
        self.interior(&self.state.p).collect()
    }
    pub fn temperature(&self) -> Vec<f64> {
        self.interior(&self.state.t).collect()
    }
    pub fn density(&self) -> Vec<f64> {
        self.interior(&self.state.rho).collect()
    }
    /// Cell-centred velocity component `a`.
    pub fn velocity(&self, a: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.lay.cells()];
        self.velocity_into(a, &mut v);
        v
    }
    /// Face velocity `a` on the face at the `+a` side of interior cell `(i, j, k)`; `i` etc.
    /// may be -1 along `a` for the `a_min` box face.
    pub fn face_velocity(&self, a: usize, ijk: [isize; 3]) -> f64 {
        let x = ijk.map(|v| (v + 1) as usize);
        self.state.u[a][self.lay.idx(x[0], x[1], x[2])]
    }
    /// Total gas mass sum eps rho V \[kg\].
    pub fn total_mass(&self) -> f64 {
        let v = self.lay.volume();
        (0..self.lay.cells())
            .map(|c| self.state.mass[self.lay.padded(c)])
            .sum::<f64>()
            * v
    }
    /// Total gas enthalpy sum cp (eps rho) T V \[J\] (with the mass the temperature is paired
    /// with, see the module doc).
    pub fn total_enthalpy(&self) -> f64 {
        let v = self.lay.volume();
        let s = &self.state;
        (0..self.lay.cells())
            .map(|c| {
                let c = self.lay.padded(c);
                s.mass_prev[c] * s.t[c]
            })
            .sum::<f64>()
            * v
            * self.cp
    }
    /// Interphase heat given to the gas in the last step per unit time \[W\]:
    /// sum (heat_source - heat_coeff T) V with the new temperature.
    pub fn interphase_heat_rate(&self) -> f64 {
        let v = self.lay.volume();
        (0..self.lay.cells())
            .map(|cell| {
                let c = self.lay.padded(cell);
                self.input.heat_source[cell] - self.input.heat_coeff[cell] * self.state.t[c]
            })
            .sum::<f64>()
            * v
    }
}

/// Number of fluid steps in `h`, which must be a positive whole multiple of `dt`.
pub fn steps_in(h: f64, dt: f64) -> Result<usize, GasError> {
    let r = h / dt;
    let n = r.round();
    if h.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || !r.is_finite()
        || n < 1.0
        || (r - n).abs() > 1e-9 * n
    {
        return Err(GasError::StepSize { h, dt });
    }
    Ok(n as usize)
}
