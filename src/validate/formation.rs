//! The forming bubble and the rising bubble against two-dimensional models, per preset run.
//!
//! **Formation** (Davidson & Harrison 1963's argument, written for a cylinder, per unit depth):
//! a bubble fed at a constant area rate q = u_inj w_nozzle \[m2/s\] with no leakage has area
//! A = q t; its centre, a cylinder with added mass 1 (potential flow) under buoyancy, rises
//! s = g t^2 / 4; it detaches when s equals its radius, at t_d = (4/g)^(2/3) (q/pi)^(1/3), with
//! A_d = q t_d. That is the upper bound of a bubble that keeps all its gas. The lower bound is
//! a bubble that loses gas through its whole boundary at the emulsion's u_mf, q = pi d u_mf:
//! d = q / (pi u_mf) (the leakage scale of Caram & Hsu 1986 / Nieuwland et al. 1996, here as
//! an estimate, not their model).
//!
//! **Rise**: a free two-dimensional bubble with a circular nose of radius d_b/2 rises at
//! 0.5 sqrt(g d_b/2) (Davies & Taylor's nose argument in 2-D); a bubble that fills the channel
//! is a plane slug, 0.23 sqrt(g W) (Garabedian 1957, W the bed width). d_b and U_b are over the
//! seed's plateau ([`super::method::PLATEAU`]).

use super::measures::{plateau_diameter, rise_velocity_in};
use super::method::PLATEAU;
use super::runs::RunData;
use std::fmt::Write as _;
use std::path::Path;

const G: f64 = 9.81;

/// The run's bubble at time `t` \[s\]: (equivalent diameter \[m\], centre height \[m\]) of the
/// sample nearest `t` with a bubble.
fn bubble_at(r: &RunData, t: f64) -> Option<(f64, f64)> {
    r.rows
        .iter()
        .filter(|x| x[1] > 0.5 && x[2].is_finite() && x[3].is_finite())
        .min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs()))
        .filter(|x| (x[0] - t).abs() < 0.003)
        .map(|x| (x[2], x[3]))
}

/// First time \[s\] at which the bubble's equivalent circle clears the nozzle's face by one
/// cell height (its centre higher than its radius plus one cell), if it does.
fn clears_nozzle(r: &RunData, dz: f64) -> Option<f64> {
    r.rows
        .iter()
        .filter(|x| x[1] > 0.5 && x[2].is_finite() && x[3].is_finite())
        .find(|x| x[3] - x[2] / 2.0 > dz)
        .map(|x| x[0])
}

/// The section "Bubble formation and rise against 2-D models" and `formation.csv`.
pub fn section(runs: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    let mut csv = String::from("run,q_m2_s,t_d_model_s,A_d_model_m2,A_018_model_m2,A_010_m2,A_018_m2,A_020_m2,d_leak_m,t_clear_s,d_b_m,width_m,u_b_m_s,u_b_free_2d_m_s,u_b_plane_slug_m_s\n");
    let _ = writeln!(
        md,
        "\n## Bubble formation and rise against 2-D models (preset runs)\n\n\
         q = u_inj x nozzle width (per unit depth, at the injection temperature). No-leakage \
         formation (Davidson & Harrison's argument for a cylinder): A = q t, detachment at \
         t_d = (4/g)^(2/3) (q/pi)^(1/3); injection stops at 0.18 s. Leakage scale: \
         d = q / (pi u_mf). hotbed's A = pi d_b^2 / 4 of its equivalent circle. 'Clears the \
         nozzle': the equivalent circle's bottom one cell above the floor. Rise over {:.2}-{:.2} s: \
         free 2-D bubble 0.5 sqrt(g d_b / 2), plane slug 0.23 sqrt(g W).\n\n\
         | run | q (m2/s) | model t_d (s) | model A at 0.18 s (m2) | hotbed A at 0.10 / 0.18 / 0.20 s (m2) | leakage d (m) | hotbed clears nozzle (s) | d_b (m) | d_b / W | U_b (m/s) | free 2-D (m/s) | plane slug (m/s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|",
        PLATEAU.0, PLATEAU.1
    );
    for r in runs.iter().filter(|r| r.finished && r.variant.is_none()) {
        let sc = &r.scene;
        let Some(nz) = sc.gas.nozzles.first() else {
            continue;
        };
        let q = nz.velocity[2] * (nz.span_a[1] - nz.span_a[0]);
        let t_switch = nz.switch_time;
        let t_d = (4.0 / G).powf(2.0 / 3.0) * (q / std::f64::consts::PI).powf(1.0 / 3.0);
        let a_d = q * t_d;
        let a_018 = q * t_switch.min(t_d);
        let area =
            |t: f64| bubble_at(r, t).map_or(f64::NAN, |(d, _)| std::f64::consts::PI * d * d / 4.0);
        let (a10, a18, a20) = (area(0.10), area(t_switch), area(0.20));
        let u_mf = {
            // Wen & Yu at the background gas (the emulsion's), as the preparation reports it.
            let (mu, d) = (sc.gas.viscosity, sc.particles.diameter);
            let rho = sc.gas_density(sc.gas.temperature);
            let ar = rho * (sc.particles.density - rho) * G * d.powi(3) / (mu * mu);
            ((33.7f64.powi(2) + 0.0408 * ar).sqrt() - 33.7) * mu / (rho * d)
        };
        let d_leak = q / (std::f64::consts::PI * u_mf);
        let dz = sc.domain.lz / sc.domain.cells[2] as f64;
        let t_clear = clears_nozzle(r, dz).unwrap_or(f64::NAN);
        let db = plateau_diameter(r).map_or(f64::NAN, |x| x.0);
        let w = sc.domain.lx;
        let ub = rise_velocity_in(r, PLATEAU);
        let free = 0.5 * (G * db / 2.0).sqrt();
        let slug = 0.23 * (G * w).sqrt();
        let _ = writeln!(
            csv,
            "{},{q},{t_d},{a_d},{a_018},{a10},{a18},{a20},{d_leak},{t_clear},{db},{w},{ub},{free},{slug}",
            r.name
        );
        let _ = writeln!(
            md,
            "| {} | {q:.3} | {t_d:.3} | {a_018:.4} | {a10:.4} / {a18:.4} / {a20:.4} | {d_leak:.3} | {t_clear:.3} | {db:.3} | {:.2} | {ub:.3} | {free:.3} | {slug:.3} |",
            r.name,
            db / w
        );
    }
    let f = out.join("formation.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}

/// Fig. 9 at 0.1 s: the bubble's mean gas temperature per size, injection temperature and flux,
/// beside the seed's two statements: at 0.1 s the smallest particles give the coolest bubble,
/// and the 3 mm bubble is "nearly equal to the injection temperature". Writes `fig9_t0.1.csv`.
pub fn fig9_section(runs: &[RunData], md: &mut String, out: &Path) -> Result<(), String> {
    const T: f64 = 0.1;
    let mut csv = String::from("flux,t_inj_K,d_mm,T_b_K,fraction_of_injection_contrast\n");
    let _ = writeln!(
        md,
        "\n## Fig. 9 at t = {T} s: bubble mean gas temperature (preset runs)\n\n\
         The seed: at 0.1 s \"the temperature ... in the 1 mm particle bed is smallest\" and \"the bubble \
         temperature is nearly equal to the injection temperature for the larger, 3 mm, particle system\". \
         Fraction = (T_b - 300 K) / (T_inj - 300 K).\n\n\
         | flux | T_inj (K) | 2 mm T_b (K), fraction | 3 mm T_b (K), fraction | smaller particles cooler? |\n|---|---|---|---|---|"
    );
    let mut keys: Vec<(String, u32)> = runs
        .iter()
        .filter(|r| r.variant.is_none() && r.t_inj > 300)
        .map(|r| (format!("{}", r.flux), r.t_inj))
        .collect();
    keys.sort();
    keys.dedup();
    for (flux, t_inj) in keys {
        let at = |d: u32| {
            runs.iter()
                .find(|r| {
                    r.variant.is_none()
                        && r.d_mm == d
                        && r.t_inj == t_inj
                        && format!("{}", r.flux) == flux
                })
                .and_then(|r| {
                    r.rows
                        .iter()
                        .filter(|x| x[1] > 0.5 && x[4].is_finite())
                        .min_by(|a, b| (a[0] - T).abs().total_cmp(&(b[0] - T).abs()))
                        .filter(|x| (x[0] - T).abs() < 0.003)
                        .map(|x| x[4])
                })
                .unwrap_or(f64::NAN)
        };
        let frac = |tb: f64| (tb - 300.0) / (t_inj as f64 - 300.0);
        let (t2, t3) = (at(2), at(3));
        for (d, tb) in [(2, t2), (3, t3)] {
            if tb.is_finite() {
                let _ = writeln!(csv, "{flux},{t_inj},{d},{tb},{}", frac(tb));
            }
        }
        let cooler = if t2.is_finite() && t3.is_finite() {
            if t2 < t3 {
                "yes"
            } else {
                "no"
            }
        } else {
            "-"
        };
        let _ = writeln!(
            md,
            "| {flux} | {t_inj} | {t2:.0}, {:.2} | {t3:.0}, {:.2} | {cooler} |",
            frac(t2),
            frac(t3)
        );
    }
    let f = out.join("fig9_t0.1.csv");
    std::fs::write(&f, csv).map_err(|e| format!("{}: {e}", f.display()))
}
