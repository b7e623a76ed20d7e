//! The sensitivity checks: each stated change of the model (another fill height, a friction,
//! deposition, ...) beside the preset run it changes, by each run's own rates
//! (`sensitivity.csv`) and, where it ran at two or more temperatures, by Table 4's lumped fit
//! (`lumped_sensitivity.csv`).

use super::measures::{decay_series, lumped_rates, own_rates, plateau_diameter};
use super::runs::{bed_seed, cut_to, is_realisation, RunData};
use crate::analysis::fit::DecaySeries;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The sensitivity checks: every variant run (another fill height, or a stated change such as
/// the friction) beside the preset run of the same size, temperature and flux, each with its
/// own rates (one temperature, so not the lumped Table 4 fit). A check that ends earlier than
/// the preset run is compared with the preset run cut to the same end time. Another bed
/// (`_seed<N>`) is no change of the model: it is in the realisation tables instead. Writes
/// `sensitivity.csv`.
pub fn section(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let variants: Vec<&RunData> = all
        .iter()
        .filter(|r| r.variant.as_deref().is_some_and(|v| !is_realisation(v)))
        .collect();
    if variants.is_empty() {
        return Ok(());
    }
    let mut csv = String::from("run,variant,d_mm,t_inj_K,flux,fill_height_m,finished,t_last_s,decay_rate_1_s,decay_rate_se_pct,initial_decay_rate_1_s,initial_decay_rate_se_pct,plateau_diameter_m\n");
    let _ = writeln!(md, "\n## Sensitivity checks (each run's own rates, one temperature; the preset run cut to the check's end)\n\n| d (mm) | T_inj (K) | flux | variant | fill height (m) | finished | to t (s) | whole decay (1/s) | initial drop (1/s) | plateau d_b (m) |\n|---|---|---|---|---|---|---|---|---|---|");
    let mut rows: Vec<RunData> = Vec::new();
    for v in &variants {
        let t_last = v.rows.last().map_or(0.0, |x| x[0]);
        if let Some(base) = all.iter().find(|r| {
            r.variant.is_none() && (r.d_mm, r.t_inj) == (v.d_mm, v.t_inj) && r.flux == v.flux
        }) {
            rows.push(cut_to(base, t_last));
        }
        rows.push((*v).clone());
    }
    for r in &rows {
        let [k, kse, i, ise] = own_rates(r);
        let db = plateau_diameter(r).map_or(f64::NAN, |x| x.0);
        let t_last = r.rows.last().map_or(0.0, |x| x[0]);
        let variant = r.variant.as_deref().unwrap_or("preset");
        let _ = writeln!(
            csv,
            "{},{variant},{},{},{},{},{},{t_last},{k},{},{i},{},{db}",
            r.name,
            r.d_mm,
            r.t_inj,
            r.flux,
            r.fill_height,
            r.finished,
            100.0 * kse,
            100.0 * ise
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {variant} | {} | {} | {t_last:.3} | {k:.2} ± {:.1} % | {i:.2} ± {:.1} % | {db:.4} |",
            r.d_mm,
            r.t_inj,
            r.flux,
            r.fill_height,
            if r.finished { "yes" } else { "no (partial)" },
            100.0 * kse,
            100.0 * ise
        );
    }
    let f = out.join("sensitivity.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}

/// Table 4's lumped fit for each stated change that ran at two or more temperatures with a
/// contrast (`_deposition` at 500, 700 and 900 K, say), beside the preset runs' lumped fit over
/// the same temperatures, every run cut to the group's shortest; the change in percent of the
/// preset's. A single temperature stays in the sensitivity table alone. Writes
/// `lumped_sensitivity.csv`.
pub fn lumped_section(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    // (d, flux, fill height, change) -> its runs; other beds and fill heights are not changes.
    let mut groups: BTreeMap<(u32, String, String, String), Vec<&RunData>> = BTreeMap::new();
    for r in all {
        if let Some(v) = r.variant.as_deref() {
            if bed_seed(Some(v)).is_none() {
                let key = (
                    r.d_mm,
                    format!("{}", r.flux),
                    format!("{}", r.fill_height),
                    v.to_string(),
                );
                groups.entry(key).or_default().push(r);
            }
        }
    }
    let mut csv = String::from("d_mm,flux,fill_height_m,run,temperatures,t_last_s,decay_rate_1_s,decay_rate_se_pct,initial_decay_rate_1_s,initial_decay_rate_se_pct\n");
    let mut any = false;
    for ((d, flux, h, change), runs) in &groups {
        let preset_at = |t: u32| {
            all.iter().find(|r| {
                r.variant.is_none()
                    && (r.d_mm, r.t_inj) == (*d, t)
                    && format!("{}", r.flux) == *flux
                    && format!("{}", r.fill_height) == *h
            })
        };
        // Temperatures where both the change and the preset carry a contrast.
        let pairs: Vec<(&RunData, &RunData)> = runs
            .iter()
            .filter(|r| decay_series(r).is_some())
            .filter_map(|r| {
                Some((
                    *r,
                    preset_at(r.t_inj).filter(|b| decay_series(b).is_some())?,
                ))
            })
            .collect();
        if pairs.len() < 2 {
            continue;
        }
        let mut temps: Vec<u32> = pairs.iter().map(|p| p.0.t_inj).collect();
        temps.sort_unstable();
        let t_end = pairs
            .iter()
            .flat_map(|(v, b)| [v, b])
            .map(|r| r.rows.last().map_or(0.0, |x| x[0]))
            .fold(f64::INFINITY, f64::min);
        if !any {
            let _ = writeln!(md, "\n## Table 4 per stated change (each change's lumped fit over the temperatures it ran, beside the preset runs' over the same, every run cut to the group's shortest)\n\n| d (mm) | flux | fill (m) | run | temperatures (K) | to t (s) | whole decay (1/s) | initial drop (1/s) |\n|---|---|---|---|---|---|---|---|");
            any = true;
        }
        let tlist: Vec<String> = temps.iter().map(u32::to_string).collect();
        let lumped = |changed: bool| {
            let series: Vec<DecaySeries> = pairs
                .iter()
                .filter_map(|p| decay_series(&cut_to(if changed { p.0 } else { p.1 }, t_end)))
                .collect();
            lumped_rates(&series)
        };
        let base = lumped(false);
        let with = lumped(true);
        for (run, [k, kse, i, ise], delta) in [
            ("preset".to_string(), base, None),
            (change.clone(), with, Some(base)),
        ] {
            let _ = writeln!(
                csv,
                "{d},{flux},{h},{run},{},{t_end},{k},{kse},{i},{ise}",
                tlist.join(" ")
            );
            let pct = |x: f64, i: usize| {
                delta.map_or(String::new(), |b| {
                    format!(" ({:+.1} %)", 100.0 * (x / b[i] - 1.0))
                })
            };
            let _ = writeln!(
                md,
                "| {d} | {flux} | {h} | {run} | {} | {t_end:.3} | {k:.2} ± {kse:.1} %{} | {i:.2} ± {ise:.1} %{} |",
                tlist.join(", "),
                pct(k, 0),
                pct(i, 2)
            );
        }
    }
    if !any {
        return Ok(());
    }
    let f = out.join("lumped_sensitivity.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}
