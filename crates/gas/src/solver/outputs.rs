//! What a gas solver tells: its grid, time, state and statistics, the interior fields in grid
//! order (cell-centred velocity, pressure, temperature, density, porosity), and the totals of
//! the balances (mass, enthalpy, interphase heat).

use super::state::{GasState, StepStats};
use super::GasSolver;
use crate::layout::Layout;
use crate::GasError;
use hotbed_model::grid::Grid;
use hotbed_model::interface::GasToDem;

impl GasSolver {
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
    /// with, see the [`super`] module doc).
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
