//! `hotbed validate CAMPAIGN`: the seed's Section 5 post-processing over the runs of a
//! `hotbed campaign table4` folder: the lumped decay fit over all injection temperatures of one
//! (size, flux) with its uncertainty (Table 4, Fig. 10), u0/U_b per size (Table 3), bubble
//! diameter (Fig. 8) and bubble gas temperature (Fig. 9) against time, each beside the seed's
//! values. Writes CSV and PNG files and `results.md` into the output folder.

pub mod formation;
pub mod table4;

use crate::analysis::davidson;
use crate::analysis::fit::DecaySeries;
use crate::plot::{line_plot_png, Series};
use crate::presets::SCENE_B_FILL;
pub use crate::seed::{EPS_MF, MIN_CONTRAST_K, SEED_TABLE3, SEED_TABLE4, T0, THETA_INITIAL};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The seed's Table 4 row for particle size `d` \[mm\] and nozzle mass flux `flux`, if it has one.
fn seed_table4(d: u32, flux: f64) -> Option<&'static (u32, f64, f64, f64, f64, f64)> {
    SEED_TABLE4
        .iter()
        .find(|s| s.0 == d && (s.1 - flux).abs() < 1e-9)
}

/// How far a rate `k` (uncertainty `u`, 1/s) lies from the seed's `seed_k` (± `seed_pct` %), in
/// the sigma that combines the two.
fn sigmas_from_seed(k: f64, u: f64, seed_k: f64, seed_pct: f64) -> f64 {
    (k - seed_k) / (u.powi(2) + (seed_k * seed_pct / 100.0).powi(2)).sqrt()
}

/// One run of the campaign, as read back.
#[derive(Clone, Debug)]
pub struct RunData {
    pub name: String,
    pub d_mm: u32,
    pub t_inj: u32,
    pub flux: f64,
    /// Filled bed height \[m\] ([`SCENE_B_FILL`] for the presets; others are the sensitivity).
    pub fill_height: f64,
    /// A sensitivity check's suffix ([`RunName::variant`]); None for a preset run.
    pub variant: Option<String>,
    pub finished: bool,
    pub scene: crate::scene::Scene,
    /// (t, found, diameter, z, T_mean) per series row.
    pub rows: Vec<[f64; 5]>,
    pub rise_velocity: Option<f64>,
}

/// What a run folder's name says: `scene_b_d2_t700_f17.55` (a preset), a fill-height variant
/// `scene_b_d2_t700_f17.55_h0.2`, or another sensitivity check `scene_b_d3_t900_f17.55_<tag>`
/// (e.g. `friction0.3`: the preset with one stated change, made from a scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct RunName {
    pub d_mm: u32,
    pub t_inj: u32,
    pub flux: f64,
    /// Filled bed height \[m\] ([`SCENE_B_FILL`] unless the name says `_h<m>`).
    pub fill_height: f64,
    /// The suffix after the flux (`h0.2`, `friction0.3`); None for a preset run.
    pub variant: Option<String>,
}

/// Parse a run folder's name ([`RunName`]).
pub fn parse_name(name: &str) -> Option<RunName> {
    let rest = name.strip_prefix("scene_b_d")?;
    let (d, rest) = rest.split_once("_t")?;
    let (t, rest) = rest.split_once("_f")?;
    let (f, variant) = match rest.split_once('_') {
        Some((f, v)) if !v.is_empty() => (f, Some(v.to_string())),
        Some(_) => return None,
        None => (rest, None),
    };
    // `h<number>` is a fill height (alone or before `_seed<N>`); any other suffix (`hg`,
    // `friction0.3`) a stated change.
    let fill_height = variant
        .as_deref()
        .and_then(|v| v.split('_').next())
        .and_then(|v| v.strip_prefix('h'))
        .and_then(|h| h.parse().ok())
        .unwrap_or(SCENE_B_FILL);
    Some(RunName {
        d_mm: d.parse().ok()?,
        t_inj: t.parse().ok()?,
        flux: f.parse().ok()?,
        fill_height,
        variant,
    })
}

/// Read every run folder of `campaign` whose name is a Scene B preset and that has a series.
pub fn read_runs(campaign: &Path) -> Result<Vec<RunData>, String> {
    let mut runs = Vec::new();
    let rd = std::fs::read_dir(campaign).map_err(|e| format!("{}: {e}", campaign.display()))?;
    let mut dirs: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for dir in dirs {
        let name = dir
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let Some(RunName {
            d_mm: d,
            t_inj: t,
            flux: f,
            fill_height: h,
            variant,
        }) = parse_name(&name)
        else {
            continue;
        };
        let series = dir.join("series.csv");
        let Ok(text) = std::fs::read_to_string(&series) else {
            continue;
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |c: &str| {
            header
                .iter()
                .position(|h| *h == c)
                .ok_or_else(|| format!("{}: no column `{c}`", series.display()))
        };
        let idx = [
            0,
            col("bubble.found")?,
            col("bubble.diameter")?,
            col("bubble.z")?,
            col("bubble.T_mean")?,
        ];
        let mut rows = Vec::new();
        for l in lines {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            if v.len() == header.len() {
                rows.push(idx.map(|i| v[i]));
            }
        }
        let summary: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or_default();
        runs.push(RunData {
            name,
            d_mm: d,
            t_inj: t,
            flux: f,
            fill_height: h,
            variant,
            finished: crate::campaign::finished(&dir).is_some(),
            scene: crate::presets::scene_b_fill(d, t, f, h)?,
            rows,
            rise_velocity: summary["bubble"]["rise_velocity_m_s"].as_f64(),
        });
    }
    Ok(runs)
}

fn u_bg(scene: &crate::scene::Scene) -> f64 {
    scene.inflow().map_or(f64::NAN, |x| x.1)
}

/// The decay series of one run: from the last sample with a bubble at or before T0 on.
fn decay_series(r: &RunData) -> Option<DecaySeries> {
    decay_series_from(r, T0)
}

/// The decay series of one run from the last sample with a bubble at or before `t0` \[s\] on,
/// if its contrast at that sample is at least [`MIN_CONTRAST_K`].
fn decay_series_from(r: &RunData, t0: f64) -> Option<DecaySeries> {
    let found: Vec<&[f64; 5]> = r
        .rows
        .iter()
        .filter(|x| x[1] > 0.5 && x[4].is_finite())
        .collect();
    let first = found.iter().rposition(|x| x[0] <= t0 + 1e-9)?;
    let pts = &found[first..];
    // An isothermal (300 K) injection has no contrast to decay: it carries no rate.
    if (pts[0][4] - 300.0).abs() < MIN_CONTRAST_K {
        return None;
    }
    (pts.len() >= 3).then(|| DecaySeries {
        t: pts.iter().map(|x| x[0]).collect(),
        t_bubble: pts.iter().map(|x| x[4]).collect(),
        t_background: 300.0,
    })
}

/// Mean and standard deviation of the bubble diameter over the seed's plateau window,
/// [`table4::PLATEAU`] (Fig. 8).
fn plateau_diameter(r: &RunData) -> Option<(f64, f64)> {
    plateau_diameter_in(r, table4::PLATEAU)
}

/// Mean and standard deviation of the bubble diameter for `window.0 <= t <= window.1` \[s\].
fn plateau_diameter_in(r: &RunData, window: (f64, f64)) -> Option<(f64, f64)> {
    let d: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| {
            x[0] >= window.0 - 1e-9 && x[0] <= window.1 + 1e-9 && x[1] > 0.5 && x[2].is_finite()
        })
        .map(|x| x[2])
        .collect();
    if d.is_empty() {
        return None;
    }
    let m = d.iter().sum::<f64>() / d.len() as f64;
    let s = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    Some((m, s))
}

/// The initial drop alone: each series from t0 until theta first falls below
/// [`THETA_INITIAL`], fitted together by the primary method ([`table4::METHOD`]).
fn initial_drop(series: &[DecaySeries]) -> Option<crate::analysis::fit::DecayFit> {
    table4::window_fit(series, T0, THETA_INITIAL)
}

/// Table 4's lumped fit of several runs' series by the seed's method (whole decay \[1/s\], its se in percent;
/// initial drop, its se in percent), NaN where there is no fit.
fn lumped_rates(series: &[DecaySeries]) -> [f64; 4] {
    let pick = |f: Option<crate::analysis::fit::DecayFit>| {
        f.map_or((f64::NAN, f64::NAN), |f| (f.k, 100.0 * f.rel_se()))
    };
    let (k, kse) = pick(table4::primary(series));
    let (i, ise) = pick(initial_drop(series));
    [k, kse, i, ise]
}

/// One run's own rates: (whole decay, its relative se; initial drop, its relative se), NaN
/// where there is no fit.
fn own_rates(r: &RunData) -> [f64; 4] {
    let Some(s) = decay_series(r) else {
        return [f64::NAN; 4];
    };
    let whole = table4::primary(std::slice::from_ref(&s));
    let init = initial_drop(std::slice::from_ref(&s));
    let pick = |f: Option<crate::analysis::fit::DecayFit>| {
        f.map_or((f64::NAN, f64::NAN), |f| (f.k, f.rel_se()))
    };
    let ((k, kse), (i, ise)) = (pick(whole), pick(init));
    [k, kse, i, ise]
}

/// A copy of run `r` with its rows up to `t_end` \[s\] only (a check compared at its own end).
fn cut_to(r: &RunData, t_end: f64) -> RunData {
    let mut cut = r.clone();
    cut.rows.retain(|x| x[0] <= t_end + 1e-9);
    cut
}

/// The sensitivity checks: every variant run (another fill height, or a stated change such as
/// the friction) beside the preset run of the same size, temperature and flux, each with its
/// own rates (one temperature, so not the lumped Table 4 fit). A check that ends earlier than
/// the preset run is compared with the preset run cut to the same end time. Another bed
/// (`_seed<N>`) is no change of the model: it is in the realisation tables instead. Writes
/// `sensitivity.csv`.
fn sensitivity(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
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

/// Whether a variant's tag names another bed realisation (`seed2`: the jitter of the lattice
/// drawn with seed 2; `h0.2_seed2` at another fill height), not a change of the model.
pub fn is_realisation(variant: &str) -> bool {
    variant.contains("seed") && bed_seed(Some(variant)).is_some()
}

/// The bed (the fill's jitter seed) of a run that differs from a preset in its bed at most:
/// [`crate::presets::SCENE_B_SEED`] for a preset run and a fill-height variant (`h0.2`), N for
/// `seed<N>` and `h0.2_seed<N>`; None for a change of the model (`friction0.3`).
pub fn bed_seed(variant: Option<&str>) -> Option<u64> {
    let mut seed = crate::presets::SCENE_B_SEED;
    for part in variant.map(|v| v.split('_')).into_iter().flatten() {
        if let Some(n) = part.strip_prefix("seed") {
            if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            seed = n.parse().ok()?;
        } else if part
            .strip_prefix('h')
            .is_none_or(|h| h.parse::<f64>().is_err())
        {
            return None;
        }
    }
    Some(seed)
}

/// U_b \[m/s\] of a run's own rows from T0 on, as `summary.json` fits it over the whole run
/// (here over the rows given, so a cut run gets its own).
fn rise_velocity(r: &RunData) -> f64 {
    let (t, z): (Vec<f64>, Vec<f64>) = r
        .rows
        .iter()
        .filter(|x| x[0] >= T0 && x[1] > 0.5 && x[3].is_finite())
        .map(|x| (x[0], x[3]))
        .unzip();
    crate::analysis::bubble::rise_velocity(&t, &z).map_or(f64::NAN, |f| f.slope)
}

/// Sample mean and standard deviation (n - 1) of the finite values.
fn mean_sd(v: &[f64]) -> (f64, f64, usize) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    (m, sd, n)
}

/// The run-to-run scatter of one bed realisation: for each preset with `seed<N>` variants
/// (the same scene, the lattice's jitter drawn again), the preset run cut to the variants'
/// end and the variants, each with its own rates, d_b and U_b, and their mean and standard
/// deviation. That scatter, not the fits' own ±, is the yardstick of the other sensitivity
/// checks. Writes `realisations.csv`.
fn realisations(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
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
fn lumped_realisations(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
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

/// Table 4's lumped fit for each stated change that ran at two or more temperatures with a
/// contrast (`_deposition` at 500, 700 and 900 K, say), beside the preset runs' lumped fit over
/// the same temperatures, every run cut to the group's shortest; the change in percent of the
/// preset's. A single temperature stays in the sensitivity table alone. Writes
/// `lumped_sensitivity.csv`.
fn lumped_sensitivity(all: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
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

/// Write the report for the runs of `campaign` into `out`; returns the path of results.md.
pub fn report(campaign: &Path, out: &Path) -> Result<PathBuf, String> {
    let all = read_runs(campaign)?;
    if all.is_empty() {
        return Err(format!(
            "{}: no Scene B run folders with a series.csv (run `hotbed campaign table4` first)",
            campaign.display()
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let io = |f: &Path, e: std::io::Error| format!("{}: {e}", f.display());
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# hotbed against the seed, Section 5 (generated by `hotbed validate {}`)\n",
        campaign.display()
    );
    // Runs.
    let mut csv = String::from("run,fill_height_m,finished,t_last_s,plateau_diameter_m,plateau_diameter_sd_m,rise_velocity_m_s,decay_rate_single_1_s\n");
    let _ = writeln!(md, "## Runs\n\n| run | finished | last t (s) | plateau d_b (m) | U_b (m/s) | own decay rate (1/s) |\n|---|---|---|---|---|---|");
    for r in &all {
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
    std::fs::write(&f, csv).map_err(|e| io(&f, e))?;
    sensitivity(&all, &mut md, out)?;
    lumped_sensitivity(&all, &mut md, out)?;
    realisations(&all, &mut md, out)?;
    lumped_realisations(&all, &mut md, out)?;
    // The seed's tables and figures: the preset runs only.
    let runs: Vec<RunData> = all.into_iter().filter(|r| r.variant.is_none()).collect();
    // Table 4 and Fig. 10: one lumped fit per (size, flux), finished runs only.
    table4::section(&runs, &mut md, out)?;
    // Table 3: u0 / U_b per size.
    let mut t3 = String::from(
        "d_mm,runs,u0_m_s,u_b_m_s,u_b_sd_m_s,u0_over_ub,seed_u0,seed_ub,seed_u0_over_ub,u_b_0.2_0.6_m_s\n",
    );
    let _ = writeln!(md, "\n## Table 3: u0 / U_b (u0 = u_bg / {EPS_MF}; U_b over {:.2}-{:.2} s, the seed's plateau; beside it over {:.1}-{:.1} s)\n\n| d (mm) | runs | u0 (m/s) | U_b (m/s) | u0/U_b | U_b 0.2-0.6 s | seed u0 | seed U_b | seed u0/U_b |\n|---|---|---|---|---|---|---|---|---|", table4::PLATEAU.0, table4::PLATEAU.1, table4::PLATEAU_SENSITIVITY.0, table4::PLATEAU_SENSITIVITY.1);
    for (d, s_u0, s_ub, s_ratio) in SEED_TABLE3 {
        let of = |w: (f64, f64)| -> Vec<f64> {
            runs.iter()
                .filter(|r| r.d_mm == d && r.finished)
                .map(|r| table4::rise_velocity_in(r, w))
                .filter(|u| u.is_finite())
                .collect()
        };
        let ubs = of(table4::PLATEAU);
        if ubs.is_empty() {
            continue;
        }
        let ub = ubs.iter().sum::<f64>() / ubs.len() as f64;
        let sd = (ubs.iter().map(|x| (x - ub).powi(2)).sum::<f64>() / ubs.len() as f64).sqrt();
        let wide = of(table4::PLATEAU_SENSITIVITY);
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
    std::fs::write(&f, t3).map_err(|e| io(&f, e))?;
    formation::section(&runs, &mut md, out)?;
    formation::fig9_section(&runs, &mut md, out)?;
    // Fig. 8 per (size, flux) and Fig. 9 per flux, with their data.
    let mut fig_csv = String::from("run,t_s,bubble_found,diameter_m,z_m,T_mean_K\n");
    for r in &runs {
        for x in &r.rows {
            let _ = writeln!(
                fig_csv,
                "{},{},{},{},{},{}",
                r.name, x[0], x[1], x[2], x[3], x[4]
            );
        }
    }
    let f = out.join("bubble_series.csv");
    std::fs::write(&f, fig_csv).map_err(|e| io(&f, e))?;
    let mut by_size_flux: BTreeMap<(u32, String), Vec<&RunData>> = BTreeMap::new();
    let mut by_flux: BTreeMap<String, Vec<&RunData>> = BTreeMap::new();
    for r in &runs {
        by_size_flux
            .entry((r.d_mm, format!("{}", r.flux)))
            .or_default()
            .push(r);
        by_flux.entry(format!("{}", r.flux)).or_default().push(r);
    }
    for ((d, flux), rs) in &by_size_flux {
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
    // The ordering of Fig. 8: bigger bubbles for hotter jets (per size and flux) and for smaller
    // particles (per temperature and flux), on the plateau diameters of finished runs.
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
    for (d, flux) in by_size_flux.keys() {
        ordering(
            &mut md,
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
            &mut md,
            format!("{t} K, {flux}"),
            "smaller particles, bigger bubble",
            "mm",
            false,
            &|r| (r.t_inj == t && format!("{}", r.flux) == flux).then_some(r.d_mm),
        );
    }
    let f = out.join("results.md");
    std::fs::write(&f, md).map_err(|e| io(&f, e))?;
    Ok(f)
}
