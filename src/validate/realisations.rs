//! The run-to-run scatter of the bed: the preset and the same scene with the lattice's jitter
//! drawn again (`_seed<N>`), by each run's own rates, d_b and U_b (`realisations.csv`) and by
//! Table 4's lumped fit per bed (`lumped_realisations.csv`), with their mean and SD.

use super::measures::{
    decay_series, lumped_rates, mean_sd, own_rates, plateau_diameter, rise_velocity, seed_table4,
    sigmas_from_seed,
};
use super::runs::{bed_seed, cut_to, is_realisation, RunData};
use crate::analysis::fit::DecaySeries;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The run-to-run scatter of one bed realisation: for each preset with `seed<N>` variants
/// (the same scene, the lattice's jitter drawn again), the preset run cut to the variants'
/// end and the variants, each with its own rates, d_b and U_b, and their mean and standard
/// deviation. That scatter, not the fits' own ±, is the yardstick of the other sensitivity
/// checks. Writes `realisations.csv`.
pub fn section(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let mut groups: BTreeMap<(u32, u32, String, String), Vec<&RunData>> = BTreeMap::new();
    for r in all {
        if r.variant.as_deref().is_some_and(is_realisation) {
            let key = (
                r.d_mm,
                r.t_inj,
                format!("{}", r.flux),
                format!("{}", r.fill_height),
            );
            groups.entry(key).or_default().push(r);
        }
    }
    if groups.is_empty() {
        return Ok(());
    }
    let mut csv = String::from("run,realisation,d_mm,t_inj_K,flux,t_last_s,decay_rate_1_s,decay_rate_se_pct,initial_decay_rate_1_s,initial_decay_rate_se_pct,plateau_diameter_m,rise_velocity_m_s\n");
    let _ = writeln!(md, "\n## Bed realisations (the preset's bed and the same scene with the lattice's jitter drawn again; each run's own rates, the preset run cut to the others' end)\n\n| d (mm) | T_inj (K) | flux | bed | to t (s) | whole decay (1/s) | initial drop (1/s) | plateau d_b (m) | U_b (m/s) |\n|---|---|---|---|---|---|---|---|---|");
    for ((d, t_inj, flux, h), seeds) in &groups {
        let t_end = seeds
            .iter()
            .map(|r| r.rows.last().map_or(0.0, |x| x[0]))
            .fold(f64::INFINITY, f64::min);
        let mut members: Vec<RunData> = Vec::new();
        if let Some(base) = all.iter().find(|r| {
            bed_seed(r.variant.as_deref()) == Some(crate::presets::SCENE_B_SEED)
                && (r.d_mm, r.t_inj) == (*d, *t_inj)
                && format!("{}", r.flux) == *flux
                && format!("{}", r.fill_height) == *h
        }) {
            members.push(cut_to(base, t_end));
        }
        members.extend(seeds.iter().map(|r| cut_to(r, t_end)));
        let mut cols: [Vec<f64>; 4] = Default::default();
        for r in &members {
            let [k, kse, i, ise] = own_rates(r);
            let db = plateau_diameter(r).map_or(f64::NAN, |x| x.0);
            let ub = rise_velocity(r);
            for (c, v) in cols.iter_mut().zip([k, i, db, ub]) {
                c.push(v);
            }
            let bed = r.variant.as_deref().unwrap_or("seed1 (preset)");
            let _ = writeln!(
                csv,
                "{},{bed},{d},{t_inj},{flux},{t_end},{k},{},{i},{},{db},{ub}",
                r.name,
                100.0 * kse,
                100.0 * ise
            );
            let _ = writeln!(
                md,
                "| {d} | {t_inj} | {flux} | {bed} | {t_end:.3} | {k:.2} ± {:.1} % | {i:.2} ± {:.1} % | {db:.4} | {ub:.3} |",
                100.0 * kse,
                100.0 * ise
            );
        }
        let stats = cols.each_ref().map(|c| mean_sd(c));
        let cell = |(m, sd, _): (f64, f64, usize), p: usize| {
            format!("{m:.p$} ± {sd:.p$} ({:.1} %)", 100.0 * sd / m)
        };
        let _ = writeln!(
            md,
            "| {d} | {t_inj} | {flux} | **mean ± SD of {} beds** | {t_end:.3} | {} | {} | {} | {} |",
            members.len(),
            cell(stats[0], 2),
            cell(stats[1], 2),
            cell(stats[2], 4),
            cell(stats[3], 3)
        );
    }
    let f = out.join("realisations.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}

/// Table 4's lumped fits, one per bed realisation: for each (size, flux, fill height) with
/// `_seed<N>` runs, every bed (the preset's and the others) fitted over the injection
/// temperatures that all of them ran (at least two with a contrast), each run cut to the
/// group's shortest, then the mean and sample SD of the beds' lumped rates beside the seed's
/// value. This is the scatter of Table 4's own figures, which one bed's fit ± does not show.
/// Writes `lumped_realisations.csv`.
pub fn lumped_section(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    type Beds<'a> = BTreeMap<u64, Vec<&'a RunData>>;
    let mut groups: BTreeMap<(u32, String, String), Beds> = BTreeMap::new();
    for r in all {
        if let Some(seed) = bed_seed(r.variant.as_deref()) {
            let key = (r.d_mm, format!("{}", r.flux), format!("{}", r.fill_height));
            groups
                .entry(key)
                .or_default()
                .entry(seed)
                .or_default()
                .push(r);
        }
    }
    let mut csv = String::from("d_mm,flux,fill_height_m,bed,temperatures,t_last_s,decay_rate_1_s,decay_rate_se_pct,initial_decay_rate_1_s,initial_decay_rate_se_pct\n");
    let mut any = false;
    for ((d, flux, h), beds) in &groups {
        if beds.len() < 2 {
            continue;
        }
        // The temperatures with a decay (a contrast) in every bed.
        let with_decay = |rs: &[&RunData]| -> Vec<u32> {
            rs.iter()
                .filter(|r| decay_series(r).is_some())
                .map(|r| r.t_inj)
                .collect()
        };
        let mut temps: Vec<u32> = with_decay(beds.values().next().map_or(&[], |v| v));
        for rs in beds.values() {
            let here = with_decay(rs);
            temps.retain(|t| here.contains(t));
        }
        temps.sort_unstable();
        temps.dedup();
        if temps.len() < 2 {
            continue;
        }
        let members: Vec<&&RunData> = beds
            .values()
            .flatten()
            .filter(|r| temps.contains(&r.t_inj))
            .collect();
        let t_end = members
            .iter()
            .map(|r| r.rows.last().map_or(0.0, |x| x[0]))
            .fold(f64::INFINITY, f64::min);
        if !any {
            let _ = writeln!(md, "\n## Table 4 per bed realisation (each bed's lumped fit over the temperatures all beds ran, every run cut to the group's shortest; mean ± SD of the beds beside the seed)\n\n| d (mm) | flux | fill (m) | bed | temperatures (K) | to t (s) | whole decay (1/s) | initial drop (1/s) |\n|---|---|---|---|---|---|---|---|");
            any = true;
        }
        let tlist = temps.iter().map(u32::to_string).collect::<Vec<_>>();
        let mut rates: [Vec<f64>; 2] = Default::default();
        for (seed, rs) in beds {
            let series: Vec<DecaySeries> = rs
                .iter()
                .filter(|r| temps.contains(&r.t_inj))
                .filter_map(|r| decay_series(&cut_to(r, t_end)))
                .collect();
            let [k, kse, i, ise] = lumped_rates(&series);
            rates[0].push(k);
            rates[1].push(i);
            let bed = if *seed == crate::presets::SCENE_B_SEED {
                format!("seed{seed} (preset)")
            } else {
                format!("seed{seed}")
            };
            let _ = writeln!(
                csv,
                "{d},{flux},{h},{bed},{},{t_end},{k},{kse},{i},{ise}",
                tlist.join(" ")
            );
            let _ = writeln!(
                md,
                "| {d} | {flux} | {h} | {bed} | {} | {t_end:.3} | {k:.2} ± {kse:.1} % | {i:.2} ± {ise:.1} % |",
                tlist.join(", ")
            );
        }
        let [(km, ksd, n), (im, isd, _)] = rates.each_ref().map(|c| mean_sd(c));
        // The seed's rate with its ±, and how far the beds' mean lies from it in the combined
        // sigma of the seed's ± and the beds' SD.
        let seed = seed_table4(*d, flux.parse().unwrap_or(f64::NAN));
        let versus = |m: f64, sd: f64| match seed {
            Some(s) => format!(
                "; the seed's {} ± {} %: {:+.1} sigma",
                s.2,
                s.3,
                sigmas_from_seed(m, sd, s.2, s.3)
            ),
            None => String::new(),
        };
        let _ = writeln!(
            md,
            "| {d} | {flux} | {h} | **mean ± SD of {n} beds** | {} | {t_end:.3} | {km:.2} ± {ksd:.2} ({:.1} %){} | {im:.2} ± {isd:.2} ({:.1} %){} |",
            tlist.join(", "),
            100.0 * ksd / km,
            versus(km, ksd),
            100.0 * isd / im,
            versus(im, isd)
        );
    }
    if !any {
        return Ok(());
    }
    let f = out.join("lumped_realisations.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}
