//! Building a gas solver from a scene: the fluid, the boundary kinds of every face cell (the
//! nozzles' patches checked against the cells), the initial state (hydrostatic pressure, the
//! initial velocity) and the scratch arrays.

use super::state::{GasState, StepStats, Work};
use super::GasSolver;
use crate::boundary::{self, BoundaryKind, FaceRule, Fluid, Normal};
use crate::iccg::Stencil7;
use crate::layout::Layout;
use crate::GasError;
use hotbed_model::interface::DemFields;
use hotbed_model::scene::{FluidModel, Scene};
use std::sync::Arc;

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
}
