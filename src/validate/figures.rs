//! The bubble figures of `hotbed validate` over the preset runs: the series behind them
//! (`bubble_series.csv`), Fig. 8 (bubble diameter against time, per size and flux), Fig. 9
//! (bubble gas temperature, per flux) and whether Fig. 8's plateau diameters are ordered as the
//! seed's are.

use super::measures::plateau_diameter;
use super::runs::RunData;
use crate::plot::{line_plot_png, Series};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The runs by (size, flux), Fig. 8's panels.
fn by_size_flux(runs: &[RunData]) -> BTreeMap<(u32, String), Vec<&RunData>> {
    let mut by_size_flux: BTreeMap<(u32, String), Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        by_size_flux
            .entry((r.d_mm, format!("{}", r.flux)))
            .or_default()
            .push(r);
    }
    by_size_flux
}

/// Every run's bubble rows. Writes `bubble_series.csv`.
pub fn bubble_series(runs: &[RunData], out: &Path) -> Result<(), String> {
    let mut fig_csv = String::from("run,t_s,bubble_found,diameter_m,z_m,T_mean_K\n");
    for r in runs {
        for x in &r.rows {
            let _ = writeln!(
                fig_csv,
                "{},{},{},{},{},{}",
                r.name, x[0], x[1], x[2], x[3], x[4]
            );
        }
    }
    let f = out.join("bubble_series.csv");
    std::fs::write(&f, fig_csv).map_err(|e| format!("{}: {e}", f.display()))
}

/// Fig. 8: bubble diameter against time, one PNG per (size, flux), a line per temperature (a
/// plot that fails is reported and skipped).
pub fn fig8(runs: &[RunData], out: &Path) {
    for ((d, flux), rs) in &by_size_flux(runs) {
        let s: Vec<Series> = rs
            .iter()
            .map(|r| {
                Series::line(
                    &format!("{} K", r.t_inj),
                    r.rows
                        .iter()
                        .filter(|x| x[1] > 0.5)
                        .map(|x| (x[0], x[2]))
                        .collect(),
                )
            })
            .collect();
        let f = out.join(format!("fig8_diameter_d{d}_f{flux}.png"));
        if let Err(e) = line_plot_png(
            &f,
            &s,
            "t (s)",
            "bubble equivalent diameter (m)",
            &format!("Fig. 8: {d} mm, {flux} kg/(m2 s)"),
        ) {
            eprintln!("validate: {e}");
        }
    }
}

/// Fig. 9: bubble gas temperature against time, one PNG per flux, a line per size and
/// temperature (a plot that fails is reported and skipped).
pub fn fig9(runs: &[RunData], out: &Path) {
    let mut by_flux: BTreeMap<String, Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        by_flux.entry(format!("{}", r.flux)).or_default().push(r);
    }
    for (flux, rs) in &by_flux {
        let s: Vec<Series> = rs
            .iter()
            .map(|r| {
                Series::line(
                    &format!("{} mm {} K", r.d_mm, r.t_inj),
                    r.rows
                        .iter()
                        .filter(|x| x[1] > 0.5)
                        .map(|x| (x[0], x[4]))
                        .collect(),
                )
            })
            .collect();
        let f = out.join(format!("fig9_temperature_f{flux}.png"));
        if let Err(e) = line_plot_png(
            &f,
            &s,
            "t (s)",
            "bubble mean gas temperature (K)",
            &format!("Fig. 9: {flux} kg/(m2 s)"),
        ) {
            eprintln!("validate: {e}");
        }
    }
}

/// The ordering of Fig. 8: bigger bubbles for hotter jets (per size and flux) and for smaller
/// particles (per temperature and flux), on the plateau diameters of finished runs.
pub fn fig8_ordering(runs: &[RunData], md: &mut String) {
    let _ = writeln!(
        md,
        "\n## Fig. 8 ordering (plateau diameters, finished runs)\n"
    );
    let plateau: Vec<(&RunData, f64)> = runs
        .iter()
        .filter(|r| r.finished)
        .filter_map(|r| plateau_diameter(r).map(|p| (r, p.0)))
        .collect();
    // One line per group: `key` picks the varied quantity, `want_up` the expected direction.
    let ordering = |md: &mut String,
                    label: String,
                    claim: &str,
                    unit: &str,
                    want_up: bool,
                    pick: &dyn Fn(&RunData) -> Option<u32>| {
        let mut v: Vec<(u32, f64)> = plateau
            .iter()
            .filter_map(|(r, p)| pick(r).map(|k| (k, *p)))
            .collect();
        v.sort_by_key(|x| x.0);
        if v.len() >= 2 {
            let ok = v.windows(2).all(|w| {
                if want_up {
                    w[1].1 >= w[0].1
                } else {
                    w[1].1 <= w[0].1
                }
            });
            let _ = writeln!(
                md,
                "- {label}: {claim}: {} ({})",
                if ok { "yes" } else { "no" },
                v.iter()
                    .map(|x| format!("{} {unit} {:.4} m", x.0, x.1))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    };
    for (d, flux) in by_size_flux(runs).keys() {
        ordering(
            md,
            format!("{d} mm, {flux}"),
            "hotter jet, bigger bubble",
            "K",
            true,
            &|r| (r.d_mm == *d && format!("{}", r.flux) == *flux).then_some(r.t_inj),
        );
    }
    let mut temps: Vec<(u32, String)> = plateau
        .iter()
        .map(|(r, _)| (r.t_inj, format!("{}", r.flux)))
        .collect();
    temps.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    temps.dedup();
    for (t, flux) in temps {
        ordering(
            md,
            format!("{t} K, {flux}"),
            "smaller particles, bigger bubble",
            "mm",
            false,
            &|r| (r.t_inj == t && format!("{}", r.flux) == flux).then_some(r.d_mm),
        );
    }
}
