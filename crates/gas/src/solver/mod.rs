//! The gas solver: state, coupling inputs, boundary rules, ghost cells and the step driver.
//! The three stages of a step live in [`energy`], [`momentum`] and [`pressure`].
//!
//! Time levels: the energy equation is solved first with the mass fluxes of the previous step
//! (seed Eq. 21 uses `u^n`). To make it exactly conservative the temperature is paired with the
//! mass `(eps rho)` it was solved with: [`GasState::mass_prev`]. The gas enthalpy is
//! `sum cp mass_prev T V`, and the continuity update `mass - mass_prev = -dt div F` holds to
//! round-off, so a uniform temperature stays uniform and the enthalpy changes only by boundary
//! fluxes and the interphase heat.
//!
//! Files: `state` (the state, step statistics, scratch), `init` (building from a scene),
//! `ghosts` (boundary rules, ghost cells), the stages [`energy`], [`momentum`] and
//! [`pressure`], `outputs` (fields and totals); this one holds [`GasSolver`] and the step
//! driver.

pub mod energy;
mod ghosts;
mod init;
pub mod momentum;
mod outputs;
pub mod pressure;
mod state;

pub(crate) use state::Work;
pub use state::{GasState, StepStats};

use crate::boundary::{BoundaryKind, FaceRule, Fluid};
use crate::layout::Layout;
use crate::GasError;
use hotbed_model::grid::Grid;
pub use hotbed_model::interface::DemFields;
use std::sync::Arc;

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
    pub(super) props: crate::properties::GasProperties,
    /// Heat capacity Cp \[J/(kg K)\].
    pub(super) cp: f64,
    pub(super) gravity: [f64; 3],
    pub(super) tol: f64,
    pub(super) energy: bool,
    /// The initial gas temperature, the reference of `GasState::boundary_turnover` \[K\].
    pub(super) t_ref: f64,
    /// Convection face values (`gas.convection`).
    pub(super) convection: crate::tvd::Convection,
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
