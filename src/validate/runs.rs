//! The runs of a campaign as `hotbed validate` reads them back: each run folder's name
//! ([`RunName`]: size, temperature, flux and a variant) and its bubble series ([`RunData`]),
//! which variant is another bed rather than a change of the model, and a run cut to an end time.

use crate::presets::SCENE_B_FILL;
use std::path::{Path, PathBuf};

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

/// A copy of run `r` with its rows up to `t_end` \[s\] only (a check compared at its own end).
pub fn cut_to(r: &RunData, t_end: f64) -> RunData {
    let mut cut = r.clone();
    cut.rows.retain(|x| x[0] <= t_end + 1e-9);
    cut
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
