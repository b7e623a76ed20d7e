//! Table 3 of the seed: u0 / U_b per particle size (u0 = u_bg / eps_mf), U_b over the seed's
//! plateau of the finished preset runs and over the wider window beside it (`table3.csv`).

use super::measures::{rise_velocity_in, u_bg};
use super::method::{PLATEAU, PLATEAU_SENSITIVITY};
use super::runs::RunData;
use crate::seed::{EPS_MF, SEED_TABLE3};
use std::fmt::Write as _;
use std::path::Path;

/// Table 3 over the preset runs `runs`. Writes `table3.csv`.
pub fn section(runs: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let io = |f: &Path, e: std::io::Error| format!("{}: {e}", f.display());
    let mut t3 = String::from(
        "d_mm,runs,u0_m_s,u_b_m_s,u_b_sd_m_s,u0_over_ub,seed_u0,seed_ub,seed_u0_over_ub,u_b_0.2_0.6_m_s\n",
    );
    let _ = writeln!(md, "\n## Table 3: u0 / U_b (u0 = u_bg / {EPS_MF}; U_b over {:.2}-{:.2} s, the seed's plateau; beside it over {:.1}-{:.1} s)\n\n| d (mm) | runs | u0 (m/s) | U_b (m/s) | u0/U_b | U_b 0.2-0.6 s | seed u0 | seed U_b | seed u0/U_b |\n|---|---|---|---|---|---|---|---|---|", PLATEAU.0, PLATEAU.1, PLATEAU_SENSITIVITY.0, PLATEAU_SENSITIVITY.1);
    for (d, s_u0, s_ub, s_ratio) in SEED_TABLE3 {
        let of = |w: (f64, f64)| -> Vec<f64> {
            runs.iter()
                .filter(|r| r.d_mm == d && r.finished)
                .map(|r| rise_velocity_in(r, w))
                .filter(|u| u.is_finite())
                .collect()
        };
        let ubs = of(PLATEAU);
        if ubs.is_empty() {
            continue;
        }
        let ub = ubs.iter().sum::<f64>() / ubs.len() as f64;
        let sd = (ubs.iter().map(|x| (x - ub).powi(2)).sum::<f64>() / ubs.len() as f64).sqrt();
        let wide = of(PLATEAU_SENSITIVITY);
        let ub_wide = wide.iter().sum::<f64>() / wide.len().max(1) as f64;
        let scene = &runs
            .iter()
            .find(|r| r.d_mm == d)
            .map(|r| r.scene.clone())
            .unwrap_or_else(|| crate::presets::scene_b(d, 300, 17.55).expect("preset"));
        let u0 = u_bg(scene) / EPS_MF;
        let _ = writeln!(
            t3,
            "{d},{},{u0},{ub},{sd},{},{s_u0},{s_ub},{s_ratio},{ub_wide}",
            ubs.len(),
            u0 / ub
        );
        let _ = writeln!(
            md,
            "| {d} | {} | {u0:.2} | {ub:.3} ± {sd:.3} | {:.2} | {ub_wide:.3} | {s_u0} | {s_ub} | {s_ratio} |",
            ubs.len(),
            u0 / ub
        );
    }
    let f = out.join("table3.csv");
    std::fs::write(&f, t3).map_err(|e| io(&f, e))
}
