//! Table 4 and Fig. 10 by the seed's method, and how far each choice of the method moves them.
//!
//! **The primary figure** follows the seed's words (Section 5), fixed on 2026-12-23 before the
//! figures below were computed with it: "the decays for all temperatures are fitted
//! simultaneously" (every run of one size and flux with a contrast, lumped), after the
//! injection "(t0 = 0.2)", and "we explicitly assume a decay to zero" (one parameter,
//! theta = exp(-k tau)). The seed names no weighting and no end of the window, and blames the
//! tail for "the relatively poor quality of the fit for the larger particle sizes", so the tail
//! was inside its window: an unweighted least-squares fit of theta to every sample from t0 to
//! the run's end, the standard error of k from the residual scatter as its ±.
//!
//! **The sensitivity table** changes one choice at a time: the theta^2-weighted log-linear fit,
//! the initial-drop windows (until theta first falls below 0.15 / 0.2 / 0.3), t0 +- 0.01 s,
//! coarser sampling (5 and 10 ms; the series is sampled every 2.5 ms) and a two-parameter fit
//! (1 - c) e^(-k tau) + c that shows the tail. Only the primary figure enters the verdict.
//!
//! **Bubble size and rise**: the seed's plateau "beyond, say, t = 0.25 s", and "the data-points
//! at later times are less trustworthy", so d_b (Fig. 8, and A_b/V_b of Eq. 26) and U_b (Table 3)
//! are taken over [`PLATEAU`], 0.25-0.35 s; 0.2-0.6 s is their sensitivity.

pub use super::measures::rise_velocity_in;
pub use super::method::{primary, window_fit, METHOD, PLATEAU, PLATEAU_SENSITIVITY};

use super::measures::{
    decay_series_from, initial_drop, plateau_diameter, plateau_diameter_in, seed_table4,
    sigmas_from_seed, u_bg,
};
use super::runs::RunData;
use crate::analysis::davidson;
use crate::analysis::fit::{
    fit_decay, fit_decay_points, fit_decay_tail_points, DecayFit, DecayMethod, DecaySeries,
};
use crate::plot::{line_plot_png, Series};
use crate::seed::T0;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The initial-drop windows of the sensitivity table (theta thresholds).
pub const WINDOWS: [f64; 3] = [0.15, 0.2, 0.3];
/// The t0 shifts of the sensitivity table \[s\].
pub const T0_SHIFT: f64 = 0.01;
/// The coarser samplings of the sensitivity table \[s\].
pub const SAMPLINGS: [f64; 2] = [0.005, 0.01];

/// The samples whose tau is a whole multiple of `dt` \[s\] (the series at a coarser sampling).
fn decimate(pts: Vec<(f64, f64)>, dt: f64) -> Vec<(f64, f64)> {
    pts.into_iter()
        .filter(|p| {
            let m = p.0 / dt;
            (m - m.round()).abs() < 1e-6
        })
        .collect()
}

/// One line of the sensitivity table: what was changed, k \[1/s\] and its se, and for the
/// two-parameter fit its tail c with its se.
#[derive(Clone, Debug, PartialEq)]
pub struct Alternative {
    pub label: String,
    pub k: f64,
    pub k_se: f64,
    pub tail: Option<(f64, f64)>,
}

/// The sensitivity of Table 4's figure to the method's choices, for the runs of one row
/// (each with a contrast at T0).
pub fn alternatives(runs: &[&RunData]) -> Vec<Alternative> {
    let series: Vec<DecaySeries> = runs
        .iter()
        .filter_map(|r| decay_series_from(r, T0))
        .collect();
    let mut out = Vec::new();
    let mut push = |label: String, f: Option<DecayFit>| {
        let (k, k_se) = f.map_or((f64::NAN, f64::NAN), |f| (f.k, f.k_se));
        out.push(Alternative {
            label,
            k,
            k_se,
            tail: None,
        });
    };
    push(
        "log-linear weighted by theta^2 (whole window)".into(),
        fit_decay(&series, T0, DecayMethod::LogLinear).ok(),
    );
    for w in WINDOWS {
        push(
            format!("initial drop: until theta < {w}"),
            window_fit(&series, T0, w),
        );
    }
    for t0 in [T0 - T0_SHIFT, T0 + T0_SHIFT] {
        let s: Vec<DecaySeries> = runs
            .iter()
            .filter_map(|r| decay_series_from(r, t0))
            .collect();
        // A run that loses its contrast at the shifted t0 leaves the lump, as the 5 K rule says.
        push(format!("t0 = {t0:.2} s"), fit_decay(&s, t0, METHOD).ok());
    }
    for dt in SAMPLINGS {
        let mut pts = Vec::new();
        for s in &series {
            if let Ok(p) = s.normalised(T0) {
                pts.extend(decimate(p, dt));
            }
        }
        push(
            format!("sampled every {} ms", dt * 1e3),
            fit_decay_points(&pts, METHOD).ok(),
        );
    }
    let mut pts = Vec::new();
    for s in &series {
        if let Ok(p) = s.normalised(T0) {
            pts.extend(p);
        }
    }
    let tail = fit_decay_tail_points(&pts).ok();
    out.push(Alternative {
        label: "two parameters: (1 - c) exp(-k tau) + c".into(),
        k: tail.map_or(f64::NAN, |f| f.k),
        k_se: tail.map_or(f64::NAN, |f| f.k_se),
        tail: tail.map(|f| (f.c, f.c_se)),
    });
    out
}

/// Table 4 (primary figure, verdict, h_b), its sensitivity table and Fig. 10, one row per
/// (size, flux) of the finished preset runs. Writes `table4.csv`, `table4_sensitivity.csv` and
/// the Fig. 10 PNGs.
pub fn section(runs: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let io = |f: &Path, e: std::io::Error| format!("{}: {e}", f.display());
    let mut groups: BTreeMap<(u32, String), Vec<&RunData>> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.finished) {
        groups
            .entry((r.d_mm, format!("{}", r.flux)))
            .or_default()
            .push(r);
    }
    let mut t4 = String::from("d_mm,flux,temperatures,decay_rate_1_s,decay_rate_se_pct,initial_decay_rate_1_s,initial_decay_rate_se_pct,seed_decay_rate_1_s,seed_se_pct,difference_in_combined_sigma,d_b_m,h_b_eq26_W_m2K,h_b_eq26_se_W_m2K,h_b_seed_W_m2K,h_from_seed_rate_and_our_d_b_W_m2K,h_dh_eq27_W_m2K,h_dh_seed_W_m2K,d_b_0.2_0.6_m\n");
    let mut sens = String::from(
        "d_mm,flux,fit,decay_rate_1_s,decay_rate_se_pct,change_from_primary_pct,difference_in_combined_sigma,tail_c,tail_c_se\n",
    );
    let _ = writeln!(
        md,
        "\n## Table 4: lumped decay rate A_b h_b / (rho V_b Cp) and h_b\n\n\
         Primary figure (the seed's method): unweighted least squares of theta = exp(-k tau) on every \
         sample from t0 = {T0} s to the run's end, all temperatures with a contrast lumped; the ± is the \
         standard error of k. The verdict uses this figure only. d_b over {:.2}-{:.2} s (the seed's plateau).\n",
        PLATEAU.0, PLATEAU.1
    );
    let _ = writeln!(md, "| d (mm) | flux (kg/m2 s) | temperatures (K) | hotbed rate (1/s) | seed rate (1/s) | difference (combined sigma) | within seed ±? | d_b (m) | h_b Eq. 26 (W/m2 K) | seed h_b | h from seed rate, our d_b | h_DH Eq. 27 (2/pi) | seed h_DH |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut sens_md = String::new();
    for ((d, flux), rs) in &groups {
        let with: Vec<(&RunData, DecaySeries)> = rs
            .iter()
            .filter_map(|r| decay_series_from(r, T0).map(|s| (*r, s)))
            .collect();
        let series: Vec<DecaySeries> = with.iter().map(|x| x.1.clone()).collect();
        let temps: Vec<String> = with.iter().map(|x| x.0.t_inj.to_string()).collect();
        let Some(fit) = primary(&series) else {
            continue;
        };
        let (ik, ise) = initial_drop(&series)
            .map(|f| (f.k, 100.0 * f.rel_se()))
            .unwrap_or((f64::NAN, f64::NAN));
        // The bubbles of the runs in the fit (a run without contrast, 300 K, has no decay):
        // h_b = k rho Cp d_b / 4 pairs each rate with its own bubbles.
        let mean_sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt();
            (m, s)
        };
        let dbs: Vec<f64> = with
            .iter()
            .filter_map(|(r, _)| plateau_diameter(r).map(|x| x.0))
            .collect();
        let (db, db_se) = mean_sd(&dbs);
        let dbs_wide: Vec<f64> = with
            .iter()
            .filter_map(|(r, _)| plateau_diameter_in(r, PLATEAU_SENSITIVITY).map(|x| x.0))
            .collect();
        let db_wide = mean_sd(&dbs_wide).0;
        let scene = &rs[0].scene;
        let t_mean = {
            let all: Vec<f64> = series
                .iter()
                .flat_map(|s| s.t_bubble.iter().copied())
                .collect();
            all.iter().sum::<f64>() / all.len().max(1) as f64
        };
        let rho = scene.gas_density(t_mean);
        let cp = scene.gas.cp;
        let (h, h_se) = crate::analysis::fit::bubble_h(&fit, rho, cp, db, db_se)
            .unwrap_or((f64::NAN, f64::NAN));
        let dh = davidson::davidson_harrison(
            u_bg(scene),
            rho,
            cp,
            scene.gas.conductivity,
            db,
            davidson::G,
        )
        .map(|x| x.total())
        .unwrap_or(f64::NAN);
        let seed = seed_table4(*d, flux.parse().unwrap_or(f64::NAN));
        let (sk, sp, sh, sdh) =
            seed.map(|s| (s.2, s.3, s.4, s.5))
                .unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
        let diff = sigmas_from_seed(fit.k, fit.k_se, sk, sp);
        let h_seed_k = sk * rho * cp * db / 4.0;
        let _ = writeln!(
            t4,
            "{d},{flux},{},{},{},{ik},{ise},{sk},{sp},{diff},{db},{h},{h_se},{sh},{h_seed_k},{dh},{sdh},{db_wide}",
            temps.join(" "),
            fit.k,
            100.0 * fit.rel_se()
        );
        let verdict = if seed.is_none() {
            "no seed value".to_string()
        } else if (fit.k - sk).abs() <= sk * sp / 100.0 {
            "yes".to_string()
        } else {
            "no".to_string()
        };
        let _ = writeln!(
            md,
            "| {d} | {flux} | {} | **{:.2} ± {:.1} %** | {sk} ± {sp} % | {diff:+.1} | {verdict} | {db:.4} | {h:.0} ± {h_se:.0} | {sh:.1e} | {h_seed_k:.0} | {dh:.0} | {sdh:.1e} |",
            temps.join(", "),
            fit.k,
            100.0 * fit.rel_se()
        );
        // The sensitivity of this row to the method.
        let row_runs: Vec<&RunData> = with.iter().map(|x| x.0).collect();
        let _ = writeln!(
            sens_md,
            "\n**{d} mm, {flux} kg/(m2 s)** ({} K): primary {:.2} ± {:.1} % 1/s\n\n| fit | k (1/s) | ± | change from primary | from the seed (combined sigma) | tail c |\n|---|---|---|---|---|---|",
            temps.join(", "),
            fit.k,
            100.0 * fit.rel_se()
        );
        for a in alternatives(&row_runs) {
            let change = 100.0 * (a.k / fit.k - 1.0);
            let sig = sigmas_from_seed(a.k, a.k_se, sk, sp);
            let (c, c_se) = a.tail.unwrap_or((f64::NAN, f64::NAN));
            let (label, k, se_pct) = (&a.label, a.k, 100.0 * a.k_se / a.k.abs());
            let _ = writeln!(
                sens,
                "{d},{flux},{label},{k},{se_pct},{change},{sig},{c},{c_se}"
            );
            let tail = a
                .tail
                .map_or(String::new(), |(c, s)| format!("{c:.3} ± {s:.3}"));
            let _ = writeln!(
                sens_md,
                "| {label} | {k:.2} | {se_pct:.1} % | {change:+.1} % | {sig:+.1} | {tail} |"
            );
        }
        let _ = writeln!(
            sens_md,
            "\nd_b over {:.2}-{:.2} s: {db:.4} m; over {:.1}-{:.1} s: {db_wide:.4} m.",
            PLATEAU.0, PLATEAU.1, PLATEAU_SENSITIVITY.0, PLATEAU_SENSITIVITY.1
        );
        // Fig. 10: the lumped dimensionless decay with the primary fit and the tail fit.
        let mut plot = Vec::new();
        let mut pts_all = Vec::new();
        for (r, s) in &with {
            if let Ok(p) = s.normalised(T0) {
                pts_all.extend(p.iter().copied());
                plot.push(Series::points(&format!("{} K", r.t_inj), p));
            }
        }
        let tau_max = pts_all.iter().map(|p| p.0).fold(0.0, f64::max);
        let curve = |f: &dyn Fn(f64) -> f64| {
            (0..=50)
                .map(|i| {
                    let tau = tau_max * i as f64 / 50.0;
                    (tau, f(tau))
                })
                .collect::<Vec<_>>()
        };
        plot.push(Series::line(
            &format!("seed's method: exp(-{:.2} tau)", fit.k),
            curve(&|tau| (-fit.k * tau).exp()),
        ));
        if let Ok(tf) = fit_decay_tail_points(&pts_all) {
            plot.push(Series::line(
                &format!(
                    "with a tail: {:.2} exp(-{:.2} tau) + {:.2}",
                    1.0 - tf.c,
                    tf.k,
                    tf.c
                ),
                curve(&|tau| (1.0 - tf.c) * (-tf.k * tau).exp() + tf.c),
            ));
        }
        let f = out.join(format!("fig10_decay_d{d}_f{flux}.png"));
        line_plot_png(
            &f,
            &plot,
            "t - t0 (s)",
            "(T_b - T_bg) / (T_b(t0) - T_bg)",
            &format!("Fig. 10: {d} mm, {flux} kg/(m2 s)"),
        )
        .map_err(|e| e.to_string())?;
    }
    let _ = writeln!(
        md,
        "\n### Table 4: sensitivity of the figure to the method (not used in the verdict)\n{sens_md}"
    );
    let f = out.join("table4.csv");
    std::fs::write(&f, t4).map_err(|e| io(&f, e))?;
    let f = out.join("table4_sensitivity.csv");
    std::fs::write(&f, sens).map_err(|e| io(&f, e))?;
    Ok(())
}
