//! The particles' heat: the temperature step of a communication step (exponential-exact with
//! the heat rates of the coupling fields, [`crate::heat`] has the correlations), and the
//! enthalpy and mean temperature.

use super::DemSolver;
use crate::coupling::GasFields;
use crate::neighbour::BLOCK;
use hotbed_stages::Stage;
use rayon::prelude::*;

impl DemSolver {
    /// The particles' temperature step of a communication step `h` with gas: the
    /// exponential-exact step with the heat rates of the last [`DemSolver::coupling_fields`]
    /// (computed now if there were none) and the gas temperature interpolated with the same
    /// weights (which also interpolates the gas the mechanical sub-steps use).
    pub(super) fn heat_particles(&mut self, gas: &GasFields, h: f64) {
        self.ensure_heat_rates(gas, h);
        let t_f = self.interpolate_gas(gas);
        let cp = self.params.cp;
        let p = &mut self.particles;
        let rate = &self.heat_rate;
        let mass = &p.mass;
        hotbed_stages::time(Stage::ParticleHeat, || {
            p.temperature
                .par_iter_mut()
                .enumerate()
                .with_min_len(BLOCK)
                .for_each(|(i, t)| *t += rate[i] * h / (mass[i] * cp) * (t_f[i] - *t))
        });
    }

    /// The heat rates of the coupling fields for a step `h`, mapped now if the last ones are
    /// no longer valid.
    pub(crate) fn ensure_heat_rates(&mut self, gas: &GasFields, h: f64) {
        if !self.heat_rate_valid {
            let _ = self.coupling_fields(gas, h);
        }
    }

    /// Particle enthalpy sum m Cp_p T \[J\].
    pub fn enthalpy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| p.mass[i] * self.params.cp * p.temperature[i])
            .sum()
    }

    /// Mean particle temperature \[K\].
    pub fn mean_temperature(&self) -> f64 {
        let p = &self.particles;
        p.temperature.iter().sum::<f64>() / p.len().max(1) as f64
    }
}
