//! What the gas solver holds: the evolving state [`GasState`] (padded fields; the per-step
//! backup clones it without allocating), the statistics of a step [`StepStats`], and the
//! scratch arrays of the stages.

use crate::iccg::{SolveStats, Stencil7};
use serde::{Deserialize, Serialize};

/// The complete evolving state (padded arrays, see [`crate::layout::Layout`]). Restoring it and stepping again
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
    /// eps rho at level n-1, the weight paired with `t` (see the [`super`] module doc) \[kg/m3\].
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
pub(crate) struct Work {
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
