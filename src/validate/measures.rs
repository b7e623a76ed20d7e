//! What one run's rows give, and how it compares with the seed: the decay series from t0, the
//! plateau diameter, the rise velocity, the whole-decay and initial-drop rates (of one run or
//! lumped over several), and the distance from the seed's Table 4 in combined sigma.

use super::method::{primary, window_fit, PLATEAU};
use super::runs::RunData;
use crate::analysis::fit::{DecayFit, DecaySeries};
use crate::seed::{MIN_CONTRAST_K, SEED_TABLE4, T0, THETA_INITIAL};

/// The seed's Table 4 row for particle size `d` \[mm\] and nozzle mass flux `flux`, if it has one.
pub fn seed_table4(d: u32, flux: f64) -> Option<&'static (u32, f64, f64, f64, f64, f64)> {
    SEED_TABLE4
        .iter()
        .find(|s| s.0 == d && (s.1 - flux).abs() < 1e-9)
}

/// How far a rate `k` (uncertainty `u`, 1/s) lies from the seed's `seed_k` (± `seed_pct` %), in
/// the sigma that combines the two.
pub fn sigmas_from_seed(k: f64, u: f64, seed_k: f64, seed_pct: f64) -> f64 {
    (k - seed_k) / (u.powi(2) + (seed_k * seed_pct / 100.0).powi(2)).sqrt()
}

pub fn u_bg(scene: &crate::scene::Scene) -> f64 {
    scene.inflow().map_or(f64::NAN, |x| x.1)
}

/// The decay series of one run: from the last sample with a bubble at or before T0 on.
pub fn decay_series(r: &RunData) -> Option<DecaySeries> {
    decay_series_from(r, T0)
}

/// The decay series of one run from the last sample with a bubble at or before `t0` \[s\] on,
/// if its contrast at that sample is at least [`MIN_CONTRAST_K`].
pub fn decay_series_from(r: &RunData, t0: f64) -> Option<DecaySeries> {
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
/// [`PLATEAU`] (Fig. 8).
pub fn plateau_diameter(r: &RunData) -> Option<(f64, f64)> {
    plateau_diameter_in(r, PLATEAU)
}

/// Mean and standard deviation of the bubble diameter for `window.0 <= t <= window.1` \[s\].
pub fn plateau_diameter_in(r: &RunData, window: (f64, f64)) -> Option<(f64, f64)> {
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
/// [`THETA_INITIAL`], fitted together by the primary method ([`super::method::METHOD`]).
pub fn initial_drop(series: &[DecaySeries]) -> Option<DecayFit> {
    window_fit(series, T0, THETA_INITIAL)
}

/// Table 4's lumped fit of several runs' series by the seed's method (whole decay \[1/s\], its se in percent;
/// initial drop, its se in percent), NaN where there is no fit.
pub fn lumped_rates(series: &[DecaySeries]) -> [f64; 4] {
    let pick = |f: Option<DecayFit>| f.map_or((f64::NAN, f64::NAN), |f| (f.k, 100.0 * f.rel_se()));
    let (k, kse) = pick(primary(series));
    let (i, ise) = pick(initial_drop(series));
    [k, kse, i, ise]
}

/// One run's own rates: (whole decay, its relative se; initial drop, its relative se), NaN
/// where there is no fit.
pub fn own_rates(r: &RunData) -> [f64; 4] {
    let Some(s) = decay_series(r) else {
        return [f64::NAN; 4];
    };
    let whole = primary(std::slice::from_ref(&s));
    let init = initial_drop(std::slice::from_ref(&s));
    let pick = |f: Option<DecayFit>| f.map_or((f64::NAN, f64::NAN), |f| (f.k, f.rel_se()));
    let ((k, kse), (i, ise)) = (pick(whole), pick(init));
    [k, kse, i, ise]
}

/// U_b \[m/s\] of a run's own rows from T0 on, as `summary.json` fits it over the whole run
/// (here over the rows given, so a cut run gets its own).
pub fn rise_velocity(r: &RunData) -> f64 {
    let (t, z): (Vec<f64>, Vec<f64>) = r
        .rows
        .iter()
        .filter(|x| x[0] >= T0 && x[1] > 0.5 && x[3].is_finite())
        .map(|x| (x[0], x[3]))
        .unzip();
    crate::analysis::bubble::rise_velocity(&t, &z).map_or(f64::NAN, |f| f.slope)
}

/// Sample mean and standard deviation (n - 1) of the finite values.
pub fn mean_sd(v: &[f64]) -> (f64, f64, usize) {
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

/// U_b \[m/s\]: a line through the bubble centre's height for `window.0 <= t <= window.1`.
pub fn rise_velocity_in(r: &RunData, window: (f64, f64)) -> f64 {
    let (t, z): (Vec<f64>, Vec<f64>) = r
        .rows
        .iter()
        .filter(|x| {
            x[0] >= window.0 - 1e-9 && x[0] <= window.1 + 1e-9 && x[1] > 0.5 && x[3].is_finite()
        })
        .map(|x| (x[0], x[3]))
        .unzip();
    crate::analysis::bubble::rise_velocity(&t, &z).map_or(f64::NAN, |f| f.slope)
}
