//! `hotbed bench stability SCENE`: a map of stable and failed runs over the macro step h, the
//! jet velocity and the DEM step as a fraction of the contact time, for every coupling scheme.
//! Each failure is classed by how it was detected and when; a run that finishes is checked for
//! finite, physically bounded fields, so none runs on with NaN unnoticed. CSV + PNG.

use crate::run::{run_scene, RunError, RunOptions};
use crate::scene::Scene;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    Stable,
    /// The DEM refused a contact overlap above its limit (5 % of d).
    Overlap,
    /// The gas pressure-velocity loop or its ICCG solve did not converge.
    PressureSolve,
    /// A NaN or infinity reached a unit's input or state check.
    NonFinite,
    /// A particle left the box.
    ParticleLost,
    /// The scene was refused before running (e.g. a DEM step above t_c/5).
    RefusedAtSetup,
    /// It finished, but a field left its physical range (temperature outside the inflow
    /// temperatures, porosity outside (0, 1]).
    OutOfBounds,
    Other,
}

impl Outcome {
    pub const ALL: [Outcome; 8] = [
        Outcome::Stable,
        Outcome::Overlap,
        Outcome::PressureSolve,
        Outcome::NonFinite,
        Outcome::ParticleLost,
        Outcome::RefusedAtSetup,
        Outcome::OutOfBounds,
        Outcome::Other,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Stable => "stable",
            Outcome::Overlap => "overlap limit",
            Outcome::PressureSolve => "pressure-solve divergence",
            Outcome::NonFinite => "NaN/inf detected",
            Outcome::ParticleLost => "particle left the box",
            Outcome::RefusedAtSetup => "refused at setup",
            Outcome::OutOfBounds => "finished out of bounds",
            Outcome::Other => "other error",
        }
    }
}

/// Class a run's result: (outcome, time of detection \[s\] if it stopped, message).
pub fn classify(
    scene: &Scene,
    r: &Result<crate::run::Record, RunError>,
) -> (Outcome, Option<f64>, String) {
    match r {
        Ok(rec) => {
            let Some(last) = &rec.last else {
                return (Outcome::Other, None, "nothing recorded".into());
            };
            let mut temps = vec![scene.gas.temperature, scene.particles.temperature];
            for n in &scene.gas.nozzles {
                temps.push(n.temperature);
                temps.push(n.temperature_after);
            }
            for b in scene.gas.boundaries.faces() {
                if let crate::scene::Boundary::Inflow { temperature, .. } = b {
                    temps.push(*temperature);
                }
            }
            let (lo, hi) = temps
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
                    (a.min(t), b.max(t))
                });
            if let Some(t) = last
                .t_gas
                .iter()
                .find(|t| !(t.is_finite() && **t >= lo - 1.0 && **t <= hi + 1.0))
            {
                return (
                    Outcome::OutOfBounds,
                    None,
                    format!("T_gas = {t} K outside [{lo}, {hi}] K at the end"),
                );
            }
            if let Some(e) = last
                .porosity
                .iter()
                .find(|e| !(e.is_finite() && **e > 0.0 && **e <= 1.0))
            {
                return (
                    Outcome::OutOfBounds,
                    None,
                    format!("porosity = {e} outside (0, 1] at the end"),
                );
            }
            (Outcome::Stable, None, String::new())
        }
        Err(e) => {
            let msg = e.to_string();
            let time = match e {
                RunError::Stopped { time, .. } => Some(*time),
                _ => None,
            };
            let m = msg.to_lowercase();
            let class = if time.is_none() {
                Outcome::RefusedAtSetup
            } else if m.contains("overlap") {
                Outcome::Overlap
            } else if m.contains("pressure solve") || m.contains("did not converge") {
                Outcome::PressureSolve
            } else if m.contains("nan") || m.contains("finite") || m.contains("inf") {
                Outcome::NonFinite
            } else if m.contains("left the box") || m.contains("lost") {
                Outcome::ParticleLost
            } else {
                Outcome::Other
            };
            (class, time, msg)
        }
    }
}

/// Run the map and write `stability.csv` and `stability.png` into `out`.
pub fn map(scene_name: &str, t_end: f64, out: &Path) -> Result<PathBuf, String> {
    let base = crate::presets::load(scene_name).map_err(|e| e.to_string())?;
    let Some(noz) = base.gas.nozzles.first() else {
        return Err(format!(
            "scene `{}` has no nozzle: the map varies the jet velocity",
            base.name
        ));
    };
    let u0 = noz.velocity[2];
    let dt = base.time.dt_fluid;
    let schemes = [
        "jacobi",
        "gauss_seidel_dem_first",
        "gauss_seidel_gas_first",
        "iterative",
    ];
    let h_mult = [1usize, 4, 16, 64];
    let jets = [1.0, 4.0, 16.0, 64.0].map(|f| f * u0);
    let substeps = [base.time.dem_substeps, 2, 1];
    // Contact time of the lightest pair, as the DEM computes it.
    let t_c = {
        let p = crate::dem::DemParams::from_scene(&base);
        let d_min = base
            .particles
            .size_distribution
            .iter()
            .map(|x| x[0])
            .fold(base.particles.diameter, f64::min);
        let m = base.particles.density * std::f64::consts::PI / 6.0 * d_min.powi(3);
        p.contact.contact_time(0.5 * m)
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut csv = String::from("scheme,macro_step_s,jet_velocity_m_s,dem_substeps,dt_dem_over_t_c,outcome,detected_at_s,wall_s,message\n");
    let mut panels = Vec::new();
    println!(
        "stability map on `{}` to t = {t_end} s: schemes x h = {:?} x dt_fluid x jet = {:?} m/s x DEM step = t_c / {:?}",
        base.name,
        h_mult,
        jets,
        substeps.map(|n| (t_c / (dt / n as f64)).round())
    );
    for &n_sub in &substeps {
        let frac = dt / n_sub as f64 / t_c;
        let mut row = Vec::new();
        for scheme in schemes {
            let mut cells = vec![vec![0usize; h_mult.len()]; jets.len()];
            for (iy, &u) in jets.iter().enumerate() {
                for (ix, &m) in h_mult.iter().enumerate() {
                    let mut s = base.clone();
                    s.time.t_end = t_end;
                    s.time.dem_substeps = n_sub;
                    for nz in s.gas.nozzles.iter_mut() {
                        nz.velocity[2] = u;
                    }
                    s.coupling.macro_step = Some(dt * m as f64);
                    let o = RunOptions {
                        scheme: Some(scheme.into()),
                        in_process: true,
                        quiet: true,
                        no_output: true,
                        no_checkpoints: true,
                        out_dir: Some(
                            std::env::temp_dir()
                                .join(format!("hotbed-stability-{}", std::process::id())),
                        ),
                        ..Default::default()
                    };
                    let t0 = std::time::Instant::now();
                    let r = s
                        .validate("(stability map)")
                        .map_err(|e| RunError::Io(e.to_string()))
                        .and_then(|_| run_scene(&s, &o));
                    let wall = t0.elapsed().as_secs_f64();
                    let (class, at, msg) = classify(&s, &r);
                    cells[iy][ix] = Outcome::ALL.iter().position(|c| *c == class).unwrap_or(7);
                    let short: String = msg.replace(['\n', ','], " ").chars().take(200).collect();
                    let _ = writeln!(
                        csv,
                        "{scheme},{},{u},{n_sub},{frac:.4},{},{},{wall:.2},{short}",
                        dt * m as f64,
                        class.name(),
                        at.map(|t| t.to_string()).unwrap_or_default()
                    );
                    println!(
                        "{scheme:<24} h = {:>8.2e} s  jet {u:>7.1} m/s  dt_DEM = {frac:.3} t_c: {}{}",
                        dt * m as f64,
                        class.name(),
                        at.map(|t| format!(" at t = {t:.5} s")).unwrap_or_default()
                    );
                }
            }
            row.push(crate::plot::CategoryPanel {
                title: format!("{scheme}, dt_DEM = {frac:.3} t_c"),
                cells,
            });
        }
        panels.push(row);
    }
    let f = out.join("stability.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))?;
    let png = out.join("stability.png");
    let x_ticks = h_mult.map(|m| format!("{m} dt"));
    let y_ticks = jets.map(|u| format!("{u:.0}"));
    let categories = Outcome::ALL.map(|c| c.name().to_string());
    crate::plot::category_map_png(
        &png,
        &crate::plot::CategoryMap {
            panels: &panels,
            x_ticks: &x_ticks,
            y_ticks: &y_ticks,
            x_label: &format!("macro step h (dt_fluid = {dt} s)"),
            y_label: "jet velocity [m/s]",
            categories: &categories,
            title: &format!("stability of `{}` over {t_end} s", base.name),
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(png)
}
