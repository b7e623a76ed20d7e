//! The pre-fluidised start of seed Section 5: "hot gas is injected through an incipiently
//! fluidized bed". After the bed has settled without gas it is fluidised at the background flow
//! with the nozzles closed (they blow the background gas: their `velocity_after` at
//! `temperature_after`), coupled exactly as the run will be, until the bed height and the
//! pressure drop are steady; the particles (positions, velocities, spins) are then the bed the
//! run starts from, and the injection clock starts at t = 0.
//!
//! Steady: from `min_time` on, every sample (one per `sample` s) of the last `window` s lies
//! within `tolerance` (relative) of the window's mean, for both the bed height and the pressure
//! drop. The bed height is the height below which 99 % of the solid volume of the porosity field
//! lies. The prepared bed is cached like the settled one (keyed on everything it depends on)
//! and shipped in the DEM FMU's resources with its report, `preparation.json`.

use crate::dem::particles::Particles;
use crate::grid::Grid;
use crate::master::coupling::{Connections, System};
use crate::master::inprocess::InProcess;
use crate::master::unit::{real_blocks, CoSimUnit};
use crate::scene::{Preparation, Scene};
use crate::schemes::scheme_from_name;
use serde::{Deserialize, Serialize};

/// Cache key of a scene's `Fill` bed: everything the settled bed depends on (the particle
/// table, the box and gravity), and nothing else, so changing `t_end`, the coupling or the
/// output never settles it again.
pub fn bed_key(scene: &Scene) -> String {
    let mut key = format!(
        "bed 2|{}|{}|{:?}",
        toml::to_string(&scene.particles).unwrap_or_default(),
        toml::to_string(&scene.domain).unwrap_or_default(),
        scene.gas.gravity
    );
    if crate::dem::bed::settled_in_gas(scene) {
        key.push_str("|fluidised next");
    }
    let mut h = fmi2_shell::hash::Fnv128::default();
    h.write(key.as_bytes());
    format!("{:032x}", h.finish())
}

/// File name of the preparation report in the DEM FMU's resources.
pub const REPORT_RESOURCE: &str = "preparation.json";

/// What the preparation found, for summary.json.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PrepReport {
    /// Fluidisation time until steady \[s\] and the wall time it took \[s\].
    pub time_s: f64,
    pub wall_seconds: f64,
    pub criterion: String,
    /// Bed height (99 % of the solids below) \[m\] and mean porosity below it.
    pub bed_height_m: f64,
    pub bed_porosity: f64,
    /// Pressure drop across the bed from the gas unit \[Pa\] (window mean).
    pub pressure_drop_pa: f64,
    /// Bed weight per unit area less buoyancy \[Pa\]: what a fluidised bed carries.
    pub weight_pa: f64,
    /// Ergun's pressure drop at the background superficial velocity, bed height and porosity
    /// above \[Pa\] (a fixed bed's; a fluidised bed's drop is capped at the weight).
    pub ergun_pa: f64,
    /// Background superficial velocity \[m/s\] and Wen & Yu's minimum fluidisation velocity.
    pub u_bg: f64,
    pub u_mf_wen_yu: f64,
    /// (t, pressure drop, bed height) samples.
    pub samples: Vec<[f64; 3]>,
}

/// The scene of the preparation: the nozzles blow the background gas; no output; the DEM
/// step is the contact-time limit t_c/10 of the seed (or the run's step, if smaller): the
/// preparation only has to reach a steady bed, and the run's own finer step (t_c/38 for the
/// 3 mm preset) would cost 3-4x the time for it. A preparation at one temperature, the gas's
/// reference `gas.temperature`, has the scene's mu and k_f whatever `gas.properties` (every
/// law is anchored there): it runs with `constant` ones, so that it and its cached bed are
/// those of the scene with constant properties.
pub fn preparation_scene(scene: &Scene, p: &Preparation) -> Scene {
    let mut s = scene.clone();
    s.time.dem_substeps = contact_limited_substeps(scene);
    if let Some(dt) = p.dt_fluid.filter(|&dt| dt != scene.time.dt_fluid) {
        // The run's DEM step at the most, t_c/10 where that is coarser.
        let run_dem = scene.time.dt_dem();
        s.time.dt_fluid = dt;
        s.coupling.macro_step = None;
        let finest = (dt / run_dem).ceil().max(1.0) as usize;
        s.time.dem_substeps = finest;
        s.time.dem_substeps = contact_limited_substeps(&s);
    }
    for n in s.gas.nozzles.iter_mut() {
        n.velocity = n.velocity_after;
        n.temperature = n.temperature_after;
    }
    s.time.t_end = p.max_time;
    s.output = crate::scene::Output {
        vtk_interval: 0.0,
        ..Default::default()
    };
    s.preparation = None;
    s.name = format!("{}_preparation", scene.name);
    if at_reference_temperature(&s) {
        s.gas.properties = crate::scene::PropertyLaw::Constant;
    }
    s
}

/// Whether every temperature of `s` (gas, particles, inflows, nozzles, fixed walls) is the
/// gas's reference temperature `gas.temperature`.
fn at_reference_temperature(s: &Scene) -> bool {
    use crate::scene::{Boundary, Thermal};
    let t = s.gas.temperature;
    let faces = s.gas.boundaries.faces().into_iter().all(|b| match b {
        Boundary::Inflow { temperature, .. } => *temperature == t,
        Boundary::NoSlip { thermal } | Boundary::FreeSlip { thermal } => match thermal {
            Thermal::Fixed { temperature } => *temperature == t,
            Thermal::Adiabatic => true,
        },
        Boundary::PressureOutlet { .. } | Boundary::Periodic => true,
    });
    let nozzles = s
        .gas
        .nozzles
        .iter()
        .all(|n| n.temperature == t && n.temperature_after == t);
    faces && nozzles && s.particles.temperature == t
}

/// The fewest DEM steps per fluid step with a DEM step <= t_c/10 for the smallest particle
/// pair (never more than the scene's own `dem_substeps`).
pub fn contact_limited_substeps(scene: &Scene) -> usize {
    let own = scene.time.dem_substeps;
    crate::dem::tenth_tc_substeps(scene).map_or(own, |n| n.min(own))
}

/// Height below which 99 % of the solid volume lies \[m\] and the mean porosity below it.
pub fn bed_height(grid: &Grid, porosity: &[f64]) -> (f64, f64) {
    let [nx, ny, nz] = grid.n;
    let dz = grid.dx()[2];
    let layer: Vec<f64> = (0..nz)
        .map(|k| {
            let mut s = 0.0;
            for j in 0..ny {
                for i in 0..nx {
                    s += 1.0 - porosity[grid.index(i, j, k)];
                }
            }
            s / (nx * ny) as f64
        })
        .collect();
    let total: f64 = layer.iter().sum();
    if total <= 0.0 {
        return (0.0, 1.0);
    }
    let mut acc = 0.0;
    for (k, s) in layer.iter().enumerate() {
        if acc + s >= 0.99 * total {
            let h = (k as f64 + (0.99 * total - acc) / s) * dz;
            return (h, 1.0 - total * dz / h);
        }
        acc += s;
    }
    (nz as f64 * dz, 1.0 - total / nz as f64)
}

/// Unit name of the samples in a preparation checkpoint (beside `gas` and `dem`).
const SAMPLES: &str = "samples";

/// Fluidise `settled` for `scene` (see the module notes).
pub fn prepare(
    scene: &Scene,
    p: &Preparation,
    settled: &Particles,
) -> Result<(Particles, PrepReport), String> {
    prepare_resumable(scene, p, settled, None)
}

/// [`prepare`], checkpointed into the folder `ck.path` (the layout of [`crate::checkpoint`],
/// with the samples so far as a third unit): a checkpoint there of this preparation is resumed,
/// bit for bit. A signal (or `ck.stop_after` macro steps) stops it with an error after writing
/// the checkpoint; the folder is removed when the bed is steady.
pub fn prepare_resumable(
    scene: &Scene,
    p: &Preparation,
    settled: &Particles,
    ck: Option<&crate::dem::bed::StageCheckpoints>,
) -> Result<(Particles, PrepReport), String> {
    let wall = std::time::Instant::now();
    let ps = preparation_scene(scene, p);
    let stage = crate::interrupt::TempDir::new("hotbed-prepare-")
        .map_err(|e| format!("preparation: cannot make a temporary folder: {e}"))?;
    let dir = stage.path();
    std::fs::write(dir.join("scene.toml"), ps.to_toml())
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    crate::dem::bed::save_bed(&dir.join(crate::dem::BED_RESOURCE), settled)
        .map_err(|e| e.to_string())?;
    let e = |e: crate::master::FmuError| format!("preparation: {e}");
    let gas = InProcess::<crate::gas::GasUnit>::new("gas", dir).map_err(e)?;
    let dem = InProcess::<crate::dem::DemUnit>::new("dem", dir).map_err(e)?;
    let units: Vec<Box<dyn CoSimUnit>> = vec![Box::new(gas), Box::new(dem)];
    let mut sys = System {
        links: Connections::by_name(&units).map_err(|e| e.to_string())?,
        units,
    };
    for u in sys.units.iter_mut() {
        u.setup(0.0, Some(ps.time.t_end)).map_err(e)?;
        u.enter_init().map_err(e)?;
        u.exit_init().map_err(e)?;
    }
    let mut scheme = scheme_from_name(&ps.coupling.scheme, &sys.units, &ps.coupling)
        .map_err(|e| e.to_string())?;
    let find = |u: usize, name: &str| -> Result<Vec<u32>, String> {
        let b = real_blocks(sys.units[u].description())
            .get(name)
            .cloned()
            .ok_or_else(|| format!("preparation: unit has no `{name}`"))?;
        Ok((b.first_vr..b.first_vr + b.len as u32).collect())
    };
    let dp_vr = find(0, "pressure_drop")?;
    let eps_vrs = find(1, crate::interface::DemToGas::Porosity.name())?;
    let grid = ps.domain.grid();
    let h = ps.macro_step();
    let every = ((p.sample / h).round() as usize).max(1);
    let n_max = (p.max_time / h).round() as usize;
    let in_window = ((p.window / (every as f64 * h)).round() as usize).max(2);
    let mut samples: Vec<[f64; 3]> = Vec::new();
    let mut eps = vec![0.0; eps_vrs.len()];
    let mut last_print = std::time::Instant::now();
    let mut steady = None;
    let names = ["gas", "dem", SAMPLES];
    // Resume: the newest checkpoint that passes every check (a damaged one is named and the
    // one before it tried); none: from the settled bed.
    let mut n0 = 0;
    let mut wall0 = 0.0;
    if let Some(c) = ck {
        let (found, refused) = crate::checkpoint::newest_valid(&c.path, &ps, h, &names);
        for r in &refused {
            eprintln!("hotbed: preparation checkpoint refused: {r}");
        }
        if found.is_none() && !refused.is_empty() {
            // None usable (another build's units, damage): start over in an empty folder, or
            // the refused ones, numbered higher, would outrank every new checkpoint.
            let _ = std::fs::remove_dir_all(&c.path);
        }
        if let Some(l) = found {
            crate::checkpoint::restore(&mut sys, &l)?;
            samples = bincode::deserialize(&l.units[2].1)
                .map_err(|e| format!("{}: {e}", l.dir.join("samples.state").display()))?;
            n0 = l.master.step as usize;
            wall0 = l.master.wall_seconds;
            eprintln!(
                "hotbed: preparation of `{}` resumed from {} (t = {} s)",
                scene.name,
                l.dir.display(),
                l.master.time
            );
        }
    }
    let mut last_ck = std::time::Instant::now();
    for n in n0..n_max {
        scheme
            .advance(&mut sys, n as f64 * h, h)
            .map_err(|e| format!("preparation at t = {} s: {e}", n as f64 * h))?;
        if (n + 1) % every == 0 {
            let t = (n + 1) as f64 * h;
            let mut dp = [0.0];
            sys.units[0].get_real(&dp_vr, &mut dp).map_err(e)?;
            sys.units[1].get_real(&eps_vrs, &mut eps).map_err(e)?;
            let (height, _) = bed_height(&grid, &eps);
            samples.push([t, dp[0], height]);
            if last_print.elapsed().as_secs_f64() > 30.0 {
                last_print = std::time::Instant::now();
                eprintln!(
                    "hotbed: preparing {}: t = {t:.3} s, pressure drop {:.0} Pa, bed height {:.4} m",
                    scene.name, dp[0], height
                );
            }
            if t + 1e-12 >= p.min_time && samples.len() >= in_window {
                let w = &samples[samples.len() - in_window..];
                let ok = (1..3).all(|c| {
                    let mean = w.iter().map(|s| s[c]).sum::<f64>() / w.len() as f64;
                    mean > 0.0 && w.iter().all(|s| (s[c] - mean).abs() <= p.tolerance * mean)
                });
                if ok {
                    steady = Some(t);
                    break;
                }
            }
        }
        if let Some(c) = ck {
            let (write, stop) = c.poll((n + 1 - n0) as u64, last_ck);
            if write {
                let mut units = crate::checkpoint::unit_states(&mut sys).map_err(e)?;
                units.push((
                    SAMPLES.to_string(),
                    bincode::serialize(&samples).map_err(|e| e.to_string())?,
                ));
                let master = crate::checkpoint::MasterState {
                    step: (n + 1) as u64,
                    time: (n + 1) as f64 * h,
                    links: crate::checkpoint::link_states(&sys.links),
                    wall_seconds: wall0 + wall.elapsed().as_secs_f64(),
                    invocations: 1,
                    ..Default::default()
                };
                crate::checkpoint::write(&c.path, &ps, h, &units, &master)
                    .map_err(|e| format!("preparation checkpoint: {e}"))?;
                last_ck = std::time::Instant::now();
            }
            if let Some(by) = stop {
                return Err(format!(
                    "preparation of `{}` stopped by {by} at t = {} s: its checkpoint is in {}; the same command goes on from there",
                    scene.name,
                    (n + 1) as f64 * h,
                    c.path.display()
                ));
            }
        } else if crate::interrupt::requested().is_some() {
            return Err("preparation stopped by a signal".into());
        }
    }
    let Some(t_steady) = steady else {
        let last = samples.last().copied().unwrap_or_default();
        return Err(format!(
            "preparation.max_time = {} s: the bed of `{}` is not steady to {} within {} s windows (last: pressure drop {:.1} Pa, bed height {:.4} m)",
            p.max_time, scene.name, p.tolerance, p.window, last[1], last[2]
        ));
    };
    // The particles as they are now (the DEM's state, positions, velocities and spins).
    let bytes = sys.units[1].serialize().map_err(e)?;
    let core: crate::dem::unit::DemCore =
        bincode::deserialize(&bytes).map_err(|e| format!("preparation: {e}"))?;
    let particles = crate::dem::bed::in_id_order(core.solver.particles);
    let w = &samples[samples.len() - in_window..];
    let dp = w.iter().map(|s| s[1]).sum::<f64>() / w.len() as f64;
    sys.units[1].get_real(&eps_vrs, &mut eps).map_err(e)?;
    let (height, porosity) = bed_height(&grid, &eps);
    let report = report(&ps, &particles, t_steady, height, porosity, dp, p, samples);
    if let Some(c) = ck {
        let _ = std::fs::remove_dir_all(&c.path);
    }
    Ok((
        particles,
        PrepReport {
            wall_seconds: wall0 + wall.elapsed().as_secs_f64(),
            ..report
        },
    ))
}

#[allow(clippy::too_many_arguments)]
fn report(
    s: &Scene,
    particles: &Particles,
    t: f64,
    height: f64,
    porosity: f64,
    dp: f64,
    p: &Preparation,
    samples: Vec<[f64; 3]>,
) -> PrepReport {
    let area = s.domain.lx * s.domain.ly;
    let g = s.gas.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let t_gas = s.gas.temperature;
    let rho = s.gas_density(t_gas);
    let mass: f64 = particles.mass.iter().sum();
    let rho_p = s.particles.density;
    let weight = mass * g * (1.0 - rho / rho_p) / area;
    let u_bg = s.inflow().map_or(0.0, |x| x.1);
    let d = s.particles.diameter;
    let mu = s.gas.viscosity;
    let e = porosity.clamp(1e-3, 0.999);
    let ergun = height
        * (150.0 * (1.0 - e).powi(2) * mu * u_bg / (e.powi(3) * d * d)
            + 1.75 * (1.0 - e) * rho * u_bg * u_bg / (e.powi(3) * d));
    let ar = rho * (rho_p - rho) * g * d.powi(3) / (mu * mu);
    let re_mf = (33.7f64.powi(2) + 0.0408 * ar).sqrt() - 33.7;
    PrepReport {
        time_s: t,
        wall_seconds: 0.0,
        criterion: format!(
            "from t >= {} s, every {} s sample of the last {} s within {} (relative) of the window mean, bed height and pressure drop both; DEM step {:e} s (t_c/10 limit)",
            p.min_time, p.sample, p.window, p.tolerance, s.time.dt_dem()
        ),
        bed_height_m: height,
        bed_porosity: porosity,
        pressure_drop_pa: dp,
        weight_pa: weight,
        ergun_pa: ergun,
        u_bg,
        u_mf_wen_yu: re_mf * mu / (rho * d),
        samples,
    }
}

/// Cache key of the prepared bed: the settled bed's key and the whole preparation scene
/// (gas, coupling, time steps, preparation table), less its end time, name and output.
pub fn prepared_key(scene: &Scene, p: &Preparation) -> String {
    let mut ps = preparation_scene(scene, p);
    ps.name = String::new();
    ps.description = String::new();
    let mut h = fmi2_shell::hash::Fnv128::default();
    h.write(bed_key(scene).as_bytes());
    h.write(ps.to_toml().as_bytes());
    h.write(toml::to_string(p).unwrap_or_default().as_bytes());
    format!("{:032x}", h.finish())
}
