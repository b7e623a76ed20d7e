//! Stage timers: wall time and call count of each stage of a coupled step, for
//! `hotbed bench coupled` and the `stages` block of a run's summary.
//!
//! The counters are process-wide atomics rather than fields of the solvers, so that the units'
//! saved states (and their equality) stay free of workspace, and one reading covers the gas,
//! the DEM and the master of an in-process run. A unit loaded from its FMU has its own copy of
//! this module inside the shared library: through FMUs only the master's stages are seen here.
//! A timed call costs two clock reads (~50 ns); the finest stage is one DEM force pass.

use std::sync::atomic::{AtomicU64, Ordering};

/// The stages, in the order they are printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// DEM neighbour-list builds with the spatial re-sort.
    NeighbourRebuild,
    /// DEM contact, drag and pressure forces, with the integrator's kick/drift fused into the
    /// same pass over each chunk.
    ForcePass,
    /// DEM integration passes not fused into a force pass (velocity Verlet's opening kick).
    Integration,
    /// Kernel stencils and porosity at the particles' positions (once per macro step).
    KernelStencils,
    /// Gas velocity, pressure gradient, density, porosity and temperature at the particles
    /// (once per macro step, before its DEM steps).
    InterpolateGas,
    /// Particle drag and heat rates mapped to the grid (beta, alpha, heat fields), with the
    /// interpolation of the gas velocity, density and porosity they need.
    CouplingFields,
    /// Particle temperature update.
    ParticleHeat,
    /// The DEM unit's rollback copy of its state.
    StateBackup,
    /// Unit snapshot files (VTK).
    Snapshots,
    /// Gas fluid steps (momentum, pressure, energy).
    GasStep,
    /// Master: fmi2DoStep of the gas unit, everything in it.
    GasUnitStep,
    /// Master: fmi2DoStep of the DEM unit, everything in it.
    DemUnitStep,
    /// Master: fmi2DoStep of another unit.
    OtherUnitStep,
    /// Master: fmi2Get/Set of inputs and outputs (the exchange between units and probes).
    Transfer,
    /// Master: fmi2Get/Set/FreeFMUstate and serialisation (rollback and checkpoints).
    MasterState,
    /// Master: writing checkpoints.
    Checkpoint,
    /// Master: series rows, snapshot frames and the progress line.
    Output,
}

impl Stage {
    pub const ALL: [Stage; 17] = [
        Stage::NeighbourRebuild,
        Stage::ForcePass,
        Stage::Integration,
        Stage::KernelStencils,
        Stage::InterpolateGas,
        Stage::CouplingFields,
        Stage::ParticleHeat,
        Stage::StateBackup,
        Stage::Snapshots,
        Stage::GasStep,
        Stage::GasUnitStep,
        Stage::DemUnitStep,
        Stage::OtherUnitStep,
        Stage::Transfer,
        Stage::MasterState,
        Stage::Checkpoint,
        Stage::Output,
    ];

    /// A short name (CSV and summary key).
    pub fn name(self) -> &'static str {
        match self {
            Stage::NeighbourRebuild => "dem_neighbour_rebuild",
            Stage::ForcePass => "dem_force_pass",
            Stage::Integration => "dem_integration",
            Stage::KernelStencils => "dem_kernel_stencils",
            Stage::InterpolateGas => "dem_interpolate_gas",
            Stage::CouplingFields => "dem_coupling_fields",
            Stage::ParticleHeat => "dem_particle_heat",
            Stage::StateBackup => "dem_state_backup",
            Stage::Snapshots => "unit_snapshots",
            Stage::GasStep => "gas_step",
            Stage::GasUnitStep => "master_gas_do_step",
            Stage::DemUnitStep => "master_dem_do_step",
            Stage::OtherUnitStep => "master_other_do_step",
            Stage::Transfer => "master_transfer",
            Stage::MasterState => "master_fmu_state",
            Stage::Checkpoint => "master_checkpoint",
            Stage::Output => "master_output",
        }
    }

    /// Whether the stage is timed inside a unit (and so part of some `*UnitStep`).
    pub fn in_unit(self) -> bool {
        !matches!(
            self,
            Stage::GasUnitStep
                | Stage::DemUnitStep
                | Stage::OtherUnitStep
                | Stage::Transfer
                | Stage::MasterState
                | Stage::Checkpoint
                | Stage::Output
        )
    }
}

const N: usize = Stage::ALL.len();
static NANOS: [AtomicU64; N] = [const { AtomicU64::new(0) }; N];
static CALLS: [AtomicU64; N] = [const { AtomicU64::new(0) }; N];

/// Run `f`, adding its wall time to `stage`.
#[inline]
pub fn time<R>(stage: Stage, f: impl FnOnce() -> R) -> R {
    let t0 = std::time::Instant::now();
    let r = f();
    let ns = t0.elapsed().as_nanos() as u64;
    NANOS[stage as usize].fetch_add(ns, Ordering::Relaxed);
    CALLS[stage as usize].fetch_add(1, Ordering::Relaxed);
    r
}

/// Wall seconds and calls per stage, in [`Stage::ALL`] order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Times {
    pub seconds: [f64; N],
    pub calls: [u64; N],
}

impl Times {
    /// The counters now.
    pub fn now() -> Times {
        let mut t = Times::default();
        for k in 0..N {
            t.seconds[k] = NANOS[k].load(Ordering::Relaxed) as f64 * 1e-9;
            t.calls[k] = CALLS[k].load(Ordering::Relaxed);
        }
        t
    }

    /// What was added since `before`.
    pub fn since(before: &Times) -> Times {
        let mut t = Times::now();
        for k in 0..N {
            t.seconds[k] -= before.seconds[k];
            t.calls[k] -= before.calls[k];
        }
        t
    }

    pub fn get(&self, s: Stage) -> (f64, u64) {
        (self.seconds[s as usize], self.calls[s as usize])
    }

    /// The stages that were called, as (name, seconds, calls).
    pub fn entries(&self) -> Vec<(&'static str, f64, u64)> {
        Stage::ALL
            .iter()
            .filter(|s| self.calls[**s as usize] > 0)
            .map(|s| (s.name(), self.seconds[*s as usize], self.calls[*s as usize]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timed_call_is_counted_with_its_duration() {
        let before = Times::now();
        let v = time(Stage::Checkpoint, || {
            std::thread::sleep(std::time::Duration::from_millis(20));
            7
        });
        assert_eq!(v, 7);
        let d = Times::since(&before);
        let (s, n) = d.get(Stage::Checkpoint);
        // Other tests in this process may time checkpoints too: at least this call.
        assert!(n >= 1 && s >= 0.019, "{s} s in {n} calls");
    }
}
