//! The solver's settings: [`DemParams`] (contact law, drag law, integrator, time step, box,
//! skin, heat capacity, settling damping) from a scene, the overlap limit, and the contact time
//! of a scene's lightest pair with the DEM steps per fluid step it asks for.

use crate::contact::ContactModel;
use crate::drag::DragModel;
use crate::linear_spring::LinearSpringDashpot;
use crate::vec3::V3;
use hotbed_model::scene::{Integrator, Scene};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest overlap allowed, as a fraction of the smaller diameter.
pub const MAX_OVERLAP_RATIO: f64 = 0.05;

/// Physical and numerical settings of a solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemParams {
    pub contact: ContactModel,
    pub drag: DragModel,
    pub integrator: Integrator,
    /// DEM time step \[s\].
    pub dt: f64,
    /// Gravity \[m/s2\].
    pub gravity: V3,
    /// Box \[0, size\] \[m\]; its six faces are walls.
    pub size: V3,
    /// Verlet skin \[m\].
    pub skin: f64,
    /// Particle heat capacity Cp_p \[J/(kg K)\].
    pub cp: f64,
    /// Extra linear velocity damping \[1/s\] (bed settling only; 0 in a simulation).
    pub damping: f64,
}

impl DemParams {
    /// Settings from a scene.
    pub fn from_scene(scene: &Scene) -> DemParams {
        let sp = &scene.particles;
        let d_min = sp
            .size_distribution
            .iter()
            .map(|p| p[0])
            .fold(sp.diameter, f64::min);
        DemParams {
            contact: ContactModel::new(
                sp.tangential,
                LinearSpringDashpot::new(sp.k_n, sp.k_t(), sp.e_n, sp.beta_0, sp.friction)
                    .with_wall_friction(sp.wall_friction_for(sp.friction)),
            ),
            drag: DragModel::from_scene(sp.drag),
            integrator: sp.integrator,
            dt: scene.time.dt_dem(),
            gravity: scene.gas.gravity,
            size: [scene.domain.lx, scene.domain.ly, scene.domain.lz],
            skin: sp.skin * d_min,
            cp: sp.cp,
            damping: 0.0,
        }
    }
}

/// Contact time t_c \[s\] of the lightest pair the scene's bed will hold (the smallest diameter
/// of its size distribution, else `diameter`), as [`super::DemSolver::contact_time`] finds it once the
/// bed is built: for choosing DEM steps before any particle exists.
pub fn scene_contact_time(scene: &Scene) -> f64 {
    let sp = &scene.particles;
    let d_min = if sp.size_distribution.iter().map(|p| p[1]).sum::<f64>() > 0.0 {
        sp.size_distribution
            .iter()
            .filter(|p| p[1] > 0.0)
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min)
    } else {
        sp.diameter
    };
    let m = sp.density * PI / 6.0 * d_min.powi(3);
    DemParams::from_scene(scene).contact.contact_time(0.5 * m)
}

/// The fewest DEM steps per fluid step with a DEM step <= t_c/10 (the seed's criterion), if
/// there is such a whole number.
pub fn tenth_tc_substeps(scene: &Scene) -> Option<usize> {
    let n = (scene.time.dt_fluid / (0.1 * scene_contact_time(scene))).ceil();
    (n.is_finite() && n >= 1.0).then_some(n as usize)
}
