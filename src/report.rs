//! What a run reports: the bubble columns of the time series, the summary (Scene A against the
//! Schumann solution and a fine 1-D solve; Scene B bubble size, rise, decay fit, h_b and
//! Davidson-Harrison) and the PNG plots.

use crate::analysis::bubble::{bubble_mean_temperature, detect_bubble, BubbleOptions, Select};
use crate::analysis::fit::{bubble_h, fit_decay, DecayMethod, DecaySeries};
use crate::analysis::schumann::{gunn_h, PackedBed, VelocityReading};
use crate::analysis::{davidson, packed_bed_1d};
use crate::grid::Grid;
use crate::plot::{self, DepthSlice, Series};
use crate::record::Record;
use crate::scene::{Bed, Scene};
use serde_json::{json, Value};
use std::path::Path;

/// Bubble columns appended to every time-series row.
pub const BUBBLE_COLUMNS: [&str; 5] = [
    "bubble.found",
    "bubble.diameter",
    "bubble.x",
    "bubble.z",
    "bubble.T_mean",
];

/// Bubble detection (porosity > 0.75) on one frame: found, d_b \[m\], centre x, z \[m\], mean gas T \[K\].
///
/// The bubble is the connected region nearest to `nozzle` (x, z) \[m\]; a region that reaches the
/// top of the domain is the freeboard (the bubble has erupted) and counts as no bubble.
pub fn bubble_values(grid: &Grid, porosity: &[f64], t_gas: &[f64], nozzle: [f64; 2]) -> [f64; 5] {
    let none = [0.0, f64::NAN, f64::NAN, f64::NAN, f64::NAN];
    if porosity.len() != grid.cells() || t_gas.len() != grid.cells() {
        return none;
    }
    let opts = BubbleOptions {
        select: Select::NearestTo {
            x: nozzle[0],
            z: nozzle[1],
        },
        ..BubbleOptions::default()
    };
    match detect_bubble(grid, porosity, &opts) {
        Ok(Some(b)) if b.columns.iter().all(|&(_, k)| k + 1 < grid.n[2]) => {
            let tm = bubble_mean_temperature(grid, &b, t_gas, None).unwrap_or(f64::NAN);
            [1.0, b.diameter, b.centre[0], b.centre[1], tm]
        }
        _ => none,
    }
}

fn column<'a>(rec: &'a Record, name: &str) -> Option<impl Iterator<Item = (f64, f64)> + 'a> {
    let c = rec.columns.iter().position(|c| c == name)?;
    Some(rec.rows.iter().map(move |r| (r.t, r.values[c])))
}

/// Mean of the finite values of layer `k` (all i, j) of a field (NaN if none).
pub fn layer_mean(grid: &Grid, f: &[f64], k: usize) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for j in 0..grid.n[1] {
        for i in 0..grid.n[0] {
            let v = f[grid.index(i, j, k)];
            if v.is_finite() {
                s += v;
                n += 1.0;
            }
        }
    }
    s / n
}

/// Scene A's bed for the analytic (Schumann) model at porosity `eps` and superficial velocity
/// `u_sup` \[m/s\]: gas at the particles' initial temperature, Gunn's h.
pub fn packed_bed(scene: &Scene, eps: f64, u_sup: f64) -> PackedBed {
    let rho = scene.gas_density(scene.particles.temperature);
    let d = scene.particles.diameter;
    let g = &scene.gas;
    PackedBed {
        eps,
        u: u_sup,
        reading: VelocityReading::Superficial,
        d,
        rho,
        cp: g.cp,
        rho_p: scene.particles.density,
        cp_p: scene.particles.cp,
        h: gunn_h(eps, rho, u_sup / eps, d, g.viscosity, g.conductivity, g.cp),
    }
}

/// Scene A's packed bed as the analytic model sees it, with the mapped porosity and Gunn's h.
struct PackedBedSetup {
    bed: PackedBed,
    /// Initial and inlet temperature \[K\].
    t0: f64,
    t_in: f64,
    /// Bed start and end \[m\], and the number of cell layers it covers.
    z0: f64,
    z_bed: f64,
    k_bed: usize,
}

fn packed_bed_setup(scene: &Scene, rec: &Record) -> Option<PackedBedSetup> {
    let Bed::CubicLattice {
        count,
        spacing,
        origin,
    } = &scene.particles.bed
    else {
        return None;
    };
    let (t_in, u_sup) = scene.inflow()?;
    let grid = scene.domain.grid();
    let t0 = scene.particles.temperature;
    let z_bed = origin[2] + count[2] as f64 * spacing;
    let k_bed = ((z_bed / grid.dx()[2]).floor() as usize).min(grid.n[2]);
    let frame = rec.frames.first().or(rec.last.as_ref())?;
    // Bed porosity from the mapped field, interior layers (away from the bed's ends).
    let eps = (1..k_bed.saturating_sub(1))
        .map(|k| layer_mean(&grid, &frame.porosity, k))
        .sum::<f64>()
        / (k_bed.saturating_sub(2)).max(1) as f64;
    let bed = packed_bed(scene, eps, u_sup);
    Some(PackedBedSetup {
        bed,
        t0,
        t_in,
        z0: origin[2],
        z_bed,
        k_bed,
    })
}

/// Scene A: the packed bed's particle temperature profile against Schumann and a fine 1-D solve.
pub fn packed_bed_report(scene: &Scene, rec: &Record) -> Option<Value> {
    let PackedBedSetup {
        bed,
        t0,
        t_in,
        z0,
        z_bed,
        k_bed,
    } = packed_bed_setup(scene, rec)?;
    let grid = scene.domain.grid();
    let dz = grid.dx()[2];
    let times: Vec<f64> = rec.frames.iter().map(|f| f.t).collect();
    let fine = packed_bed_1d::solve(
        &bed,
        z_bed - z0,
        4000,
        packed_bed_1d::Scheme::Characteristics,
        &times,
    )
    .ok()?;
    let mut per_time = Vec::new();
    for (f, prof) in rec.frames.iter().zip(&fine) {
        let (mut max_a, mut sq_a, mut max_f, mut sq_f, mut n) = (0.0f64, 0.0, 0.0f64, 0.0, 0.0);
        for k in 0..k_bed {
            let z = (k as f64 + 0.5) * dz - z0;
            let sim = (layer_mean(&grid, &f.t_solid, k) - t0) / (t_in - t0);
            let ana = bed.solid_theta(z, f.t);
            let idx = ((z / (z_bed - z0)) * prof.z.len() as f64) as usize;
            let one_d = prof.solid[idx.min(prof.z.len() - 1)];
            max_a = max_a.max((sim - ana).abs());
            sq_a += (sim - ana).powi(2);
            max_f = max_f.max((one_d - ana).abs());
            sq_f += (one_d - ana).powi(2);
            n += 1.0;
        }
        per_time.push(json!({
            "t": f.t,
            "max_abs_error_theta_p": max_a,
            "rms_error_theta_p": (sq_a / n).sqrt(),
            "fine_1d_max_abs_error": max_f,
            "fine_1d_rms_error": (sq_f / n).sqrt(),
        }));
    }
    Some(json!({
        "velocity_reading": bed.reading_note(),
        "bed_porosity_mapped": bed.eps,
        "h_gunn_W_m2K": bed.h,
        "thermal_front_speed_m_s": bed.thermal_front_speed(),
        "bed_length_m": z_bed - z0,
        "errors_vs_schumann": per_time,
    }))
}

/// Scene B: bubble diameter, rise velocity, u0/U_b, the decay fit after t0, h_b and
/// Davidson-Harrison side by side.
pub fn bubble_report(scene: &Scene, rec: &Record) -> Option<Value> {
    let noz = scene.gas.nozzles.first()?;
    let (t_bg, u_bg) = scene.inflow()?;
    let t_sw = noz.switch_time;
    // The seed fits after t0 = 0.2 s for a 0.18 s injection: 0.02 s after the switch.
    let t0 = t_sw + 0.02;
    let rows: Vec<(f64, f64, f64, f64)> = {
        let found: Vec<_> = column(rec, "bubble.found")?.collect();
        let d: Vec<_> = column(rec, "bubble.diameter")?.collect();
        let z: Vec<_> = column(rec, "bubble.z")?.collect();
        let tm: Vec<_> = column(rec, "bubble.T_mean")?.collect();
        (0..found.len())
            .filter(|&n| found[n].1 > 0.5)
            .map(|n| (found[n].0, d[n].1, z[n].1, tm[n].1))
            .collect()
    };
    let after: Vec<_> = rows.iter().filter(|r| r.0 >= t0).copied().collect();
    let mut out = json!({
        "bubble_threshold_porosity": 0.75,
        "samples_with_bubble": rows.len(),
        "t0_s": t0,
        "u_bg_m_s": u_bg,
    });
    if after.len() >= 3 {
        let t: Vec<f64> = after.iter().map(|r| r.0).collect();
        let z: Vec<f64> = after.iter().map(|r| r.2).collect();
        if let Ok(fit) = crate::analysis::bubble::rise_velocity(&t, &z) {
            out["rise_velocity_m_s"] = json!(fit.slope);
            out["rise_velocity_se_m_s"] = json!(fit.slope_se);
            if let Ok(rs) = crate::analysis::bubble::rise_summary(&fit, u_bg, 0.5) {
                out["u0_over_ub"] = json!(rs.ratio);
                out["u0_over_ub_se"] = json!(rs.ratio_se);
                // The seed's Table 3 value for this particle size, where it has one.
                let d_mm = scene.particles.diameter * 1e3;
                if let Some(seed) = crate::seed::SEED_TABLE3
                    .iter()
                    .find(|s| (s.0 as f64 - d_mm).abs() < 1e-6)
                {
                    out["seed_u0_over_ub"] = json!(seed.3);
                    out["seed_u0_over_ub_note"] = json!(format!(
                        "seed Table 3, d = {} mm, its 0.21 m wide bed",
                        seed.0
                    ));
                }
            }
        }
    }
    // Decay of the bubble's mean gas temperature, from the last sample before t0 onwards.
    let first = rows.iter().rposition(|r| r.0 <= t0).unwrap_or(0);
    let decay: Vec<_> = rows[first..].to_vec();
    // A bubble that is (nearly) at the background temperature by t0 has no decay to fit: the
    // log of its theta is noise, and its rate and h_b would be meaningless (even negative, when
    // the particles warm the gas passing through). The same rule as `hotbed validate`'s.
    let contrast = decay.first().map_or(f64::NAN, |r| r.3 - t_bg);
    if decay.len() >= 3 && decay[0].0 <= t0 && contrast.abs() < crate::seed::MIN_CONTRAST_K {
        out["bubble_T_at_t0_K"] = json!(decay[0].3);
        out["decay_fit"] = json!(format!(
            "none: at t0 = {t0} s the bubble gas is {contrast:.2} K from the background's {t_bg} K, \
             under the {} K a decay fit needs (it cooled before t0, or the jet is not hot)",
            crate::seed::MIN_CONTRAST_K
        ));
    } else if decay.len() >= 3 && decay[0].0 <= t0 {
        let series = DecaySeries {
            t: decay.iter().map(|r| r.0).collect(),
            t_bubble: decay.iter().map(|r| r.3).collect(),
            t_background: t_bg,
        };
        if let Ok(fit) = fit_decay(&[series], t0, DecayMethod::LogLinear) {
            let ds: Vec<f64> = decay.iter().map(|r| r.1).collect();
            let d_b = ds.iter().sum::<f64>() / ds.len() as f64;
            let d_se = (ds.iter().map(|d| (d - d_b).powi(2)).sum::<f64>() / ds.len() as f64).sqrt();
            let t_mean = decay.iter().map(|r| r.3).sum::<f64>() / decay.len() as f64;
            let rho = scene.gas_density(t_mean);
            out["decay_rate_1_s"] = json!(fit.k);
            out["decay_rate_se_1_s"] = json!(fit.k_se);
            out["decay_points"] = json!(fit.n);
            out["bubble_diameter_m"] = json!(d_b);
            if let Ok((h, h_se)) = bubble_h(&fit, rho, scene.gas.cp, d_b, d_se) {
                out["h_b_W_m2K"] = json!(h);
                out["h_b_se_W_m2K"] = json!(h_se);
            }
            if let Ok(dh) = davidson::davidson_harrison(
                u_bg,
                rho,
                scene.gas.cp,
                scene.gas.conductivity,
                d_b,
                davidson::G,
            ) {
                out["h_davidson_harrison_W_m2K"] = json!(dh.total());
                out["h_dh_convective_W_m2K"] = json!(dh.convective);
                out["h_dh_conductive_W_m2K"] = json!(dh.conductive);
            }
        }
    }
    if let Ok(umf) = davidson::u_mf_wen_yu(
        scene.particles.diameter,
        scene.particles.density,
        scene.gas_density(t_bg),
        scene.gas.viscosity,
        davidson::G,
    ) {
        out["u_mf_wen_yu_m_s"] = json!(umf);
    }
    Some(out)
}

/// The run's summary.
pub fn summary(scene: &Scene, rec: &Record) -> Value {
    let iters = &rec.coupling_iterations;
    let mean_iter = iters.iter().sum::<usize>() as f64 / iters.len().max(1) as f64;
    let mut s = json!({
        "scene": scene.name,
        "description": scene.description,
        "scheme": scene.coupling.scheme,
        "macro_step_s": scene.macro_step(),
        "t_end_s": rec.steps as f64 * scene.macro_step(),
        "macro_steps": rec.steps,
        "wall_seconds": rec.wall_seconds,
        "mean_coupling_iterations": mean_iter,
    });
    if let Some(last) = rec.rows.last() {
        for (c, v) in rec.columns.iter().zip(&last.values) {
            if !c.starts_with("bubble.") {
                s["final"][c] = json!(v);
            }
        }
    }
    if let Some(a) = packed_bed_report(scene, rec) {
        s["packed_bed"] = a;
    }
    if let Some(b) = bubble_report(scene, rec) {
        s["bubble"] = b;
    }
    s
}

pub use crate::atomic::{temp_beside, write_atomic};

/// PNG plots: porosity and gas/particle temperature snapshots (seed Figs. 4-7), and the scene's
/// own plots (bubble diameter and temperature against time; Scene A profiles).
pub fn plots(scene: &Scene, rec: &Record, out: &Path) -> Result<(), String> {
    let grid = scene.domain.grid();
    // Every plot is tried; the ones that fail are named together.
    let mut failed: Vec<String> = Vec::new();
    let mut e = |r: Result<(u32, u32), plot::PlotError>| {
        if let Err(x) = r {
            failed.push(x.to_string());
        }
    };
    let frames: Vec<_> = rec
        .frames
        .iter()
        .filter(|f| f.porosity.len() == grid.cells())
        .collect();
    if !frames.is_empty() {
        let por: Vec<(f64, &[f64])> = frames
            .iter()
            .map(|f| (f.t, f.porosity.as_slice()))
            .collect();
        e(plot::multi_snapshot_png(
            &out.join("porosity_snapshots.png"),
            &grid,
            &por,
            DepthSlice::Average,
            Some((0.3, 1.0)),
            "gas porosity",
        ));
        let tg: Vec<(f64, &[f64])> = frames.iter().map(|f| (f.t, f.t_gas.as_slice())).collect();
        if tg.iter().all(|(_, f)| f.len() == grid.cells()) {
            // One scale per snapshot, as the seed's Figs. 4-7: the bubble cools fast.
            e(plot::snapshot_panels_png(
                &out.join("gas_temperature_snapshots.png"),
                &grid,
                &tg,
                None,
                DepthSlice::Average,
                None,
                "gas temperature [K] (a scale per snapshot)",
            ));
        }
        let ts: Vec<(f64, &[f64])> = frames.iter().map(|f| (f.t, f.t_solid.as_slice())).collect();
        if ts.iter().all(|(_, f)| f.len() == grid.cells()) {
            e(plot::snapshot_panels_png(
                &out.join("particle_temperature_snapshots.png"),
                &grid,
                &ts,
                None,
                DepthSlice::Average,
                None,
                "mean particle temperature per cell [K] (a scale per snapshot; grey: no particles)",
            ));
        }
        let vel: Vec<(&[f64], &[f64])> = frames
            .iter()
            .map(|f| (f.u_x.as_slice(), f.u_z.as_slice()))
            .collect();
        if vel
            .iter()
            .all(|(a, b)| a.len() == grid.cells() && b.len() == grid.cells())
        {
            e(plot::snapshot_panels_png(
                &out.join("gas_velocity_snapshots.png"),
                &grid,
                &por,
                Some(&vel),
                DepthSlice::Average,
                Some((0.3, 1.0)),
                "gas porosity with interstitial gas velocity (arrows, longest one cell)",
            ));
        }
    }
    if let (Some(d), Some(tm)) = (column(rec, "bubble.diameter"), column(rec, "bubble.T_mean")) {
        let d: Vec<(f64, f64)> = d
            .filter(|p| p.1.is_finite())
            .map(|(t, v)| (t, v * 100.0))
            .collect();
        let tm: Vec<(f64, f64)> = tm.filter(|p| p.1.is_finite()).collect();
        if !d.is_empty() {
            e(plot::line_plot_png(
                &out.join("bubble_diameter.png"),
                &[Series::points("effective diameter", d)],
                "t [s]",
                "d_b [cm]",
                "bubble effective diameter (porosity > 0.75)",
            ));
            e(plot::line_plot_png(
                &out.join("bubble_temperature.png"),
                &[Series::points("bubble mean gas T", tm)],
                "t [s]",
                "T [K]",
                "bubble mean gas temperature",
            ));
        }
    }
    if let Some(pb) = packed_bed_setup(scene, rec) {
        let dz = grid.dx()[2];
        let mut series = Vec::new();
        for f in &rec.frames {
            let pts: Vec<(f64, f64)> = (0..pb.k_bed)
                .map(|k| {
                    let theta = (layer_mean(&grid, &f.t_solid, k) - pb.t0) / (pb.t_in - pb.t0);
                    ((k as f64 + 0.5) * dz, theta)
                })
                .collect();
            series.push(Series::points(&format!("hotbed t = {:.1} s", f.t), pts));
        }
        for f in &rec.frames {
            let pts = (0..200)
                .map(|n| {
                    let z = (n as f64 + 0.5) / 200.0 * (pb.z_bed - pb.z0);
                    (z + pb.z0, pb.bed.solid_theta(z, f.t))
                })
                .collect();
            series.push(Series::line(&format!("Schumann t = {:.1} s", f.t), pts));
        }
        if !series.is_empty() {
            e(plot::line_plot_png(
                &out.join("particle_temperature_profiles.png"),
                &series,
                "z [m]",
                "theta_p = (T_p - T_0)/(T_in - T_0)",
                "packed bed: particle temperature along the bed",
            ));
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(failed.join("; "))
    }
}

/// Where bubbles start: the centre of the first nozzle's exit (x, z) \[m\], else the bottom centre.
pub fn nozzle_exit(scene: &Scene) -> [f64; 2] {
    match scene.gas.nozzles.first() {
        Some(n) if n.face == "z_min" => [0.5 * (n.span_a[0] + n.span_a[1]), 0.0],
        _ => [0.5 * scene.domain.lx, 0.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{Record, Row};

    /// A bubble series for the default scene (jet off at 0.04 s, so t0 = 0.06 s): the bubble gas
    /// `t_b(t)` \[K\], 4 cm across, rising at 0.25 m/s.
    fn record(t_b: impl Fn(f64) -> f64) -> Record {
        let columns = [
            "bubble.found",
            "bubble.diameter",
            "bubble.z",
            "bubble.T_mean",
        ];
        Record {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: (8..=80)
                .map(|i| {
                    let t = i as f64 * 0.0025;
                    Row {
                        t,
                        values: vec![1.0, 0.04, 0.25 * t, t_b(t)],
                    }
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn a_decaying_bubble_gets_its_rate_and_one_at_the_background_none() {
        let scene = crate::presets::load("default").unwrap();
        // 400 K above the background at t0, decaying at 20 1/s: the fit gives it back (no noise).
        let hot = bubble_report(
            &scene,
            &record(|t| 300.0 + 400.0 * (-20.0 * (t - 0.06)).exp()),
        )
        .unwrap();
        let k = hot["decay_rate_1_s"].as_f64().unwrap();
        assert!((k - 20.0).abs() < 1e-6 * 20.0, "{k}");
        assert!(hot["h_b_W_m2K"].as_f64().unwrap() > 0.0);
        assert!(hot.get("decay_fit").is_none());
        // The default scene's own case: cooled to 1.4 K above 300 K by t0, then warmed by the
        // particles. No rate, no h_b, and a note saying why with the figures.
        let cold = bubble_report(&scene, &record(|t| 301.4 + 5.0 * (t - 0.06))).unwrap();
        assert!(cold.get("decay_rate_1_s").is_none() && cold.get("h_b_W_m2K").is_none());
        let note = cold["decay_fit"].as_str().unwrap();
        assert!(
            note.contains("1.40 K") && note.contains("under the 5 K"),
            "{note}"
        );
        assert!((cold["bubble_T_at_t0_K"].as_f64().unwrap() - 301.4).abs() < 1e-9);
        // U_b and u0/U_b do not depend on the temperature.
        assert!((cold["rise_velocity_m_s"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    }
}
