//! `hotbed bench precision SCENE`: work-precision diagrams. Every setting of a sweep is run
//! once; its wall time (the stepping loop, in process) goes on x, its error on y, log-log, one
//! curve per family of settings, with the Pareto front (no other run both cheaper and at least as
//! accurate) marked. Written as `<scene>.csv`, `<scene>.png` and `<scene>.txt` (the cheapest
//! setting within 1 % and within 0.1 % for every error measure).
//!
//! * **Scene A** (a scene whose bed is a fixed cubic lattice: the packed bed of seed Section 4)
//!   is reduced ([`SceneAReduction`]: a column of 5 x 5 spheres, one cell across, 50 layers, to
//!   t = 1.2 s; the channel keeps the preset's length per bed length) and compared with the
//!   Schumann solution ([`crate::analysis::schumann`]) for theta = (T - T_0)/(T_in - T_0) of the
//!   particles and of the fluid, rms and max over the cell layers inside the bed, the largest
//!   over the snapshot times t_end/3, 2 t_end/3 and t_end. The analytic bed has the lattice's
//!   porosity and Gunn's h at the superficial inflow velocity, as `summary.json` uses. Families:
//!   cell size (TVD and first-order upwind convection), fluid step, macro step, kernel width, and
//!   cell size and fluid step refined together.
//! * **Scene B** (any other scene: a bubbling bed, run at a short `t_end`) is compared with a
//!   reference run of the same scene (iterative IQN-ILS, h = dt_fluid, tolerance 1e-8): Jacobi
//!   and both Gauss-Seidel orders with and without extrapolation, and the iterative scheme with
//!   constant, Aitken and IQN-ILS relaxation (tolerance 1e-5), each at h = 1, 2, 4, 8 dt_fluid.
//!   Errors: relative L2 over the cells of the solids fraction 1 - eps and of T_gas - T_0, the
//!   relative error of the bubble's diameter and of its mean temperature excess over the
//!   background gas (`report::bubble_values`; a bubble the reference has and the run misses counts
//!   as 100 %), the largest over t_end/2, 3 t_end/4 and t_end.
//!
//! The parts: a sweep's data, its Pareto front and running one setting (`sweep`), the two
//! scenes' sweeps (`scene_a`, `scene_b`) and the files written (`output`).

mod output;
mod scene_a;
mod scene_b;
mod sweep;

pub use output::{csv, png, summary, write, BOUNDS};
pub use scene_a::{
    is_packed_bed, reduce_scene_a, scene_a_errors, scene_a_sweep, schumann_bed, SceneAReduction,
};
pub use scene_b::{rel_l2, scene_b_errors, scene_b_sweep, B_MACRO_STEPS};
pub use sweep::{cheapest_within, pareto_front, Metric, Sample, Sweep};

use std::path::Path;
/// `hotbed bench precision SCENE`: the Scene A sweep for a packed bed, else the Scene B sweep
/// (to `t_end`, default the scene's), written into `out`.
pub fn bench(
    scene: &str,
    out: &Path,
    t_end: Option<f64>,
    reduction: SceneAReduction,
) -> Result<(), String> {
    let s = crate::presets::load(scene).map_err(|e| e.to_string())?;
    let sweep = if is_packed_bed(&s) {
        let r = SceneAReduction {
            t_end: t_end.unwrap_or(reduction.t_end),
            ..reduction
        };
        scene_a_sweep(&s, &r, 5, true)?
    } else {
        scene_b_sweep(&s, t_end.unwrap_or(s.time.t_end), &[], &B_MACRO_STEPS, true)?
    };
    let text = summary(&sweep);
    print!("{text}");
    for p in write(&sweep, out)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}
