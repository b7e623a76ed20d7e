//! `hotbed bench stability SCENE`: a map of stable and failed runs over the macro step h, the
//! jet velocity and the DEM step as a fraction of the contact time, for every coupling scheme.
//! Each failure is classed by how it was detected and when; a run that finishes is checked for
//! finite, physically bounded fields, so none runs on with NaN unnoticed, and for its energy
//! balance (gas + particle enthalpy against the enthalpy through the box faces, see
//! [`energy_drift`]). CSV + PNG.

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
    /// It finished, but the energy balance drifted above [`ENERGY_DRIFT_BOUND`] (see
    /// [`energy_drift`]); the time is that of the first recorded row above it.
    EnergyDrift,
    Other,
}

impl Outcome {
    pub const ALL: [Outcome; 9] = [
        Outcome::Stable,
        Outcome::Overlap,
        Outcome::PressureSolve,
        Outcome::NonFinite,
        Outcome::ParticleLost,
        Outcome::RefusedAtSetup,
        Outcome::OutOfBounds,
        Outcome::EnergyDrift,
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
            Outcome::EnergyDrift => "energy drift above bound",
            Outcome::Other => "other error",
        }
    }
}

/// One cell of the map: `base` to `t_end` with `dem_substeps` DEM steps per fluid step, every
/// nozzle at `jet` \[m/s\] upwards, macro step `h` and a series row every macro step (the energy
/// balance is checked at each), run in process by `scheme` into `out` without outputs or
/// checkpoints. Returns the scene as run, for [`classify`].
pub fn run_case(
    base: &Scene,
    t_end: f64,
    dem_substeps: usize,
    jet: f64,
    h: f64,
    scheme: &str,
    out: &Path,
) -> (Scene, Result<crate::run::Record, RunError>) {
    let mut s = base.clone();
    s.time.t_end = t_end;
    s.time.dem_substeps = dem_substeps;
    for nz in s.gas.nozzles.iter_mut() {
        nz.velocity[2] = jet;
    }
    s.coupling.macro_step = Some(h);
    s.output.series_interval = h;
    let o = RunOptions {
        scheme: Some(scheme.into()),
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        out_dir: Some(out.to_path_buf()),
        ..Default::default()
    };
    let r = s
        .validate("(stability map)")
        .map_err(|e| RunError::Io(e.to_string()))
        .and_then(|_| run_scene(&s, &o));
    (s, r)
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
            if scene.gas.energy {
                if let Some(d) = energy_drift(&rec.columns, &rec.rows, ENERGY_DRIFT_BOUND) {
                    return (
                        Outcome::EnergyDrift,
                        Some(d.t),
                        format!(
                            "energy balance off by {:.3e} J = {:.3e} of the heat moved ({:.3e} J) at t = {} s (step {}), bound {ENERGY_DRIFT_BOUND:e}",
                            d.error, d.relative, d.scale, d.t, d.row
                        ),
                    );
                }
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

/// Largest relative drift of the energy balance a run may show (see [`energy_drift`]).
///
/// Where the balance is exact, the discrete scheme closes it to round-off: the gas energy
/// equation is conservative (continuity holds to round-off, so the convective face fluxes and
/// the enthalpy agree; the solve stops at a relative residual of 1e-2 x `gas.tolerance`), and
/// gas and particles exchange with the same rates. Gauss-Seidel gas first, whose DEM steps
/// with the gas temperature the gas ends the step with, closes it to 6e-10 of the heat moved
/// on the tiny scene at every h. Jacobi and Gauss-Seidel DEM first exchange with the gas
/// temperature one macro step old: a first-order splitting error, h (heat_coeff) (the gas
/// temperature change over the step) per step, largest where the jet first reaches the bed;
/// on the tiny scene at the finest macro step (h = dt_fluid) it peaks at 2.3 % (DEM first) and
/// 2.1 % (Jacobi) of the heat moved, and the converged iterative scheme at 0.4 %. The bound is
/// about twice the finest macro step's first-order error: a run above it loses more heat than
/// the scheme's order accounts for at the finest step, because its macro step is too long for
/// the thermal transient (for a first-order error, halving h halves the drift) or because a
/// step created or lost heat.
pub const ENERGY_DRIFT_BOUND: f64 = 0.05;

/// A drift of the energy balance (from [`energy_drift`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Time of the row \[s\] and its index in the series.
    pub t: f64,
    pub row: usize,
    /// E = (H_gas - H_gas,1) + (H_p - H_p,1) - (Q_faces - Q_faces,1) \[J\].
    pub error: f64,
    /// The heat moved: face turnover + |H_p - H_p,1| (+ a round-off floor) \[J\].
    pub scale: f64,
    /// |E| / scale.
    pub relative: f64,
}

/// The energy balance of a recorded series against time: for each row after the first
/// exchange, the gas enthalpy (`gas.gas_enthalpy`) plus the particle enthalpy
/// (`dem.particle_enthalpy`) minus the net enthalpy through the box faces
/// (`gas.boundary_enthalpy_in`), all from the first row with t > 0 on (before the first step
/// the gas has no porosity yet and counts the particles' volume as gas), relative to the heat
/// moved (`gas.boundary_heat_turnover` plus the particles' enthalpy change, floored at 1e-9 of
/// the enthalpy held, the round-off of the sums). None if a column is missing.
pub fn energy_balance(columns: &[String], rows: &[crate::run::Row]) -> Option<Vec<Drift>> {
    let col = |name: &str| columns.iter().position(|c| c == name);
    let (hg, hp, q, turn) = (
        col("gas.gas_enthalpy")?,
        col("dem.particle_enthalpy")?,
        col("gas.boundary_enthalpy_in")?,
        col("gas.boundary_heat_turnover")?,
    );
    let first = rows.iter().position(|r| r.t > 0.0)?;
    let r0 = &rows[first].values;
    let held = r0[hg].abs() + r0[hp].abs();
    Some(
        rows.iter()
            .enumerate()
            .skip(first)
            .map(|(k, r)| {
                let v = &r.values;
                let d_hp = v[hp] - r0[hp];
                let error = (v[hg] - r0[hg]) + d_hp - (v[q] - r0[q]);
                let scale = (v[turn] - r0[turn]).abs() + d_hp.abs() + 1e-9 * held;
                let relative = error.abs() / scale;
                Drift {
                    t: r.t,
                    row: k,
                    error,
                    scale,
                    // NaN is a drift too.
                    relative: if relative.is_nan() {
                        f64::INFINITY
                    } else {
                        relative
                    },
                }
            })
            .collect(),
    )
}

/// The first row whose energy balance drifts above `bound` (relative, see
/// [`energy_balance`]), if any.
pub fn energy_drift(columns: &[String], rows: &[crate::run::Row], bound: f64) -> Option<Drift> {
    energy_balance(columns, rows)?
        .into_iter()
        .find(|d| d.relative > bound)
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
    let t_c = crate::dem::scene_contact_time(&base);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let dir = std::env::temp_dir().join(format!("hotbed-stability-{}", std::process::id()));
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
                    let t0 = std::time::Instant::now();
                    let (s, r) = run_case(&base, t_end, n_sub, u, dt * m as f64, scheme, &dir);
                    let wall = t0.elapsed().as_secs_f64();
                    let (class, at, msg) = classify(&s, &r);
                    cells[iy][ix] = Outcome::ALL
                        .iter()
                        .position(|c| *c == class)
                        .unwrap_or(Outcome::ALL.len() - 1);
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
