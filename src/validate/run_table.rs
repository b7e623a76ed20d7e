//! The runs table of `hotbed validate`: every run read back, finished or not, with its last
//! time, plateau d_b, U_b and own decay rate (`runs.csv`).

use super::measures::{own_rates, plateau_diameter};
use super::runs::RunData;
use std::fmt::Write as _;
use std::path::Path;

/// One row per run of the campaign, presets and variants alike. Writes `runs.csv`.
pub fn section(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let io = |f: &Path, e: std::io::Error| format!("{}: {e}", f.display());
    let mut csv = String::from("run,fill_height_m,finished,t_last_s,plateau_diameter_m,plateau_diameter_sd_m,rise_velocity_m_s,decay_rate_single_1_s\n");
    let _ = writeln!(md, "## Runs\n\n| run | finished | last t (s) | plateau d_b (m) | U_b (m/s) | own decay rate (1/s) |\n|---|---|---|---|---|---|");
    for r in all {
        let t_last = r.rows.last().map(|x| x[0]).unwrap_or(0.0);
        let (db, dbs) = plateau_diameter(r).unwrap_or((f64::NAN, f64::NAN));
        let k1 = own_rates(r)[0];
        let ub = r.rise_velocity.unwrap_or(f64::NAN);
        let _ = writeln!(
            csv,
            "{},{},{},{t_last},{db},{dbs},{ub},{k1}",
            r.name, r.fill_height, r.finished
        );
        let _ = writeln!(
            md,
            "| {} | {} | {t_last:.3} | {db:.4} ± {dbs:.4} | {ub:.3} | {k1:.2} |",
            r.name,
            if r.finished { "yes" } else { "no (partial)" }
        );
    }
    let f = out.join("runs.csv");
    std::fs::write(&f, csv).map_err(|e| io(&f, e))
}
