//! Bubble detection, rise velocity, temperature-decay fits and the reference correlations, on
//! synthetic fields with known answers.

mod common;
use common::Rng;

use hotbed::analysis::bubble::{
    bubble_mean_temperature, detect_bubble, rise_summary, rise_velocity, BubbleOptions, Select,
};
use hotbed::analysis::davidson::{archimedes, davidson_harrison, u_mf_wen_yu, G};
use hotbed::analysis::fit::{bubble_h, fit_decay, fit_decay_points, DecayMethod, DecaySeries};
use hotbed::grid::Grid;

/// Scene-B-like grid, finer than the paper's so discs are well resolved: 0.21 x 0.015 x 0.6 m.
fn grid() -> Grid {
    Grid::new([84, 2, 240], [0.21, 0.015, 0.6])
}

/// Porosity 0.4 with a disc of 0.9 of radius r centred at (xc, zc), same at every depth.
fn disc_field(g: &Grid, xc: f64, zc: f64, r: f64) -> Vec<f64> {
    (0..g.cells())
        .map(|c| {
            let (i, j, k) = g.ijk(c);
            let p = g.centre(i, j, k);
            if (p[0] - xc).powi(2) + (p[2] - zc).powi(2) < r * r {
                0.9
            } else {
                0.4
            }
        })
        .collect()
}

#[test]
fn disc_diameter_and_centre_are_recovered() {
    let g = grid();
    let dx = g.dx()[0]; // 2.5 mm, = dz
    for &(r, xc, zc) in &[
        (0.02, 0.105, 0.15),
        (0.031, 0.0913, 0.2571),
        (0.045, 0.1, 0.4),
    ] {
        let b = detect_bubble(&g, &disc_field(&g, xc, zc, r), &BubbleOptions::default())
            .unwrap()
            .unwrap();
        // Counting cell centres inside the disc misses or adds only cells cut by the rim, a band
        // of width <= dx/sqrt(2) on either side: |dA| <= 2 pi r dx / sqrt(2), so
        // |dd| = |dA| 2/(pi d) <= sqrt(2) dx worst case; lattice-point errors largely cancel, so
        // one cell is a strict but safe bound.
        assert!(
            (b.diameter - 2.0 * r).abs() < dx,
            "d = {} vs {}",
            b.diameter,
            2.0 * r
        );
        assert!((b.centre[0] - xc).abs() < 0.5 * dx && (b.centre[1] - zc).abs() < 0.5 * dx);
        assert!((b.volume - b.area * 0.015).abs() < 1e-15);
        assert_eq!(b.cells.len(), 2 * b.columns.len());
    }
}

#[test]
fn selection_picks_largest_or_nearest() {
    let g = grid();
    let mut f = disc_field(&g, 0.105, 0.45, 0.04);
    let small = disc_field(&g, 0.105, 0.06, 0.015);
    for (a, b) in f.iter_mut().zip(&small) {
        *a = a.max(*b);
    }
    let largest = detect_bubble(&g, &f, &BubbleOptions::default())
        .unwrap()
        .unwrap();
    assert!((largest.centre[1] - 0.45).abs() < 0.003);
    let opts = BubbleOptions {
        select: Select::NearestTo { x: 0.105, z: 0.0 },
        ..Default::default()
    };
    let nozzle = detect_bubble(&g, &f, &opts).unwrap().unwrap();
    assert!((nozzle.centre[1] - 0.06).abs() < 0.003);
    // Threshold is a parameter: above the disc porosity there is no bubble.
    let none = BubbleOptions {
        threshold: 0.95,
        ..Default::default()
    };
    assert!(detect_bubble(&g, &f, &none).unwrap().is_none());
    // Bad input names the field.
    let err = detect_bubble(&g, &f[1..], &BubbleOptions::default()).unwrap_err();
    assert!(err.to_string().contains("porosity"));
}

#[test]
fn bubble_mean_temperature_weights() {
    let g = grid();
    let f = disc_field(&g, 0.105, 0.3, 0.03);
    let b = detect_bubble(&g, &f, &BubbleOptions::default())
        .unwrap()
        .unwrap();
    // T = 700 K at depth j = 0 and 500 K at j = 1, 300 K outside: plain mean 600 K.
    let t: Vec<f64> = (0..g.cells())
        .map(|c| match (f[c] > 0.75, g.ijk(c).1) {
            (false, _) => 300.0,
            (true, 0) => 700.0,
            _ => 500.0,
        })
        .collect();
    assert!((bubble_mean_temperature(&g, &b, &t, None).unwrap() - 600.0).abs() < 1e-9);
    // Weighting by gas density rho ~ 1/T (eps rho): (700/700 + 500/500) / (1/700 + 1/500)
    // = harmonic mean 583.33 K: the enthalpy-mean temperature at constant pressure.
    let w: Vec<f64> = t.iter().map(|&v| 0.9 * 352.0 / v).collect();
    let tm = bubble_mean_temperature(&g, &b, &t, Some(&w)).unwrap();
    assert!((tm - 2.0 / (1.0 / 700.0 + 1.0 / 500.0)).abs() < 1e-9);
}

#[test]
fn rise_velocity_of_a_moving_disc() {
    let g = grid();
    let u_b = 0.5; // m/s, the seed's Table 3 value for 2 mm
    let (mut ts, mut zs) = (Vec::new(), Vec::new());
    for m in 0..11 {
        let t = 0.2 + 0.017 * m as f64; // 3.4 cells per frame: not commensurate with the grid
        let b = detect_bubble(
            &g,
            &disc_field(&g, 0.105, 0.15 + u_b * (t - 0.2), 0.03),
            &BubbleOptions::default(),
        )
        .unwrap()
        .unwrap();
        ts.push(t);
        zs.push(b.centre[1]);
    }
    let fit = rise_velocity(&ts, &zs).unwrap();
    // The pixelised centroid is off by at most dz/2 = 1.25 mm in each frame; for 11 frames
    // 0.017 s apart the least-squares slope then errs by at most
    // 1.25 mm * sum|t - t_mean| / S_tt = 1.25 mm * 0.51 s / 0.0318 s^2 = 0.020 m/s. Its standard
    // error must cover the actual error within 3 sigma.
    println!("U_b = {} +- {}", fit.slope, fit.slope_se);
    assert!((fit.slope - u_b).abs() < 0.020, "U_b = {}", fit.slope);
    assert!((fit.slope - u_b).abs() <= 3.0 * fit.slope_se + 1e-12);
    let s = rise_summary(&fit, 1.1, 0.5).unwrap();
    assert!((s.u0 - 2.2).abs() < 1e-12);
    assert!((s.ratio - 2.2 / fit.slope).abs() < 1e-12);
}

#[test]
fn exact_exponential_gives_exact_k_lumped_over_injection_temperatures() {
    let k = 10.51; // 1/s, seed Table 4 (2 mm, 17.55 kg/m2s)
    let t0 = 0.2;
    let series: Vec<DecaySeries> = [500.0, 700.0, 900.0]
        .iter()
        .map(|&tb0| {
            let t: Vec<f64> = (0..40).map(|m| 0.1 + 0.01 * m as f64).collect();
            let t_bubble = t
                .iter()
                .map(|&t| 300.0 + (tb0 - 300.0) * (-k * (t - t0)).exp())
                .collect();
            DecaySeries {
                t,
                t_bubble,
                t_background: 300.0,
            }
        })
        .collect();
    for method in [DecayMethod::LogLinear, DecayMethod::GaussNewton] {
        let fit = fit_decay(&series, t0, method).unwrap();
        assert!((fit.k - k).abs() < 1e-10 * k, "{method:?}: k = {}", fit.k);
        assert!(fit.k_se < 1e-8 && fit.n == 3 * 30);
    }
    // h_b = k rho Cp d_b / 4 for a cylinder (V/A = d_b/4).
    let fit = fit_decay(&series, t0, DecayMethod::GaussNewton).unwrap();
    let (h, _) = bubble_h(&fit, 1.17, 1010.0, 0.06, 0.0).unwrap();
    assert!((h - k * 1.17 * 1010.0 * 0.06 / 4.0).abs() < 1e-6);
}

#[test]
fn noisy_exponential_k_and_its_uncertainty() {
    // 200 synthetic experiments: theta = exp(-k tau) + N(0, 0.02), 40 samples over 0.3 s.
    let k = 10.0;
    let sigma = 0.02;
    let mut rng = Rng(42);
    let taus: Vec<f64> = (0..40).map(|m| 0.0075 * m as f64).collect();
    let mut ks = Vec::new();
    let mut ses = Vec::new();
    let mut inside3 = 0;
    for _ in 0..200 {
        let pts: Vec<(f64, f64)> = taus
            .iter()
            .map(|&t| (t, (-k * t).exp() + sigma * rng.normal()))
            .collect();
        let fit = fit_decay_points(&pts, DecayMethod::GaussNewton).unwrap();
        if (fit.k - k).abs() < 3.0 * fit.k_se {
            inside3 += 1;
        }
        ks.push(fit.k);
        ses.push(fit.k_se);
    }
    let n = ks.len() as f64;
    let mean = ks.iter().sum::<f64>() / n;
    let sd = (ks.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se_mean = ses.iter().sum::<f64>() / n;
    // Linearised theory: sigma_k = sigma / sqrt(sum (tau e^{-k tau})^2).
    let theory = sigma
        / taus
            .iter()
            .map(|&t| (t * (-k * t).exp()).powi(2))
            .sum::<f64>()
            .sqrt();
    println!("k mean {mean:.4}, scatter {sd:.4}, reported se {se_mean:.4}, theory {theory:.4}, within 3 se: {inside3}/200");
    // Unbiased to within 4 standard errors of the mean of 200 draws.
    assert!((mean - k).abs() < 4.0 * sd / n.sqrt());
    // Reported sigma matches the true scatter and the linear theory: the sample sd of 200
    // draws is itself uncertain by 1/sqrt(2*199) = 5 %, so 20 % is a 4-sigma bound.
    assert!((se_mean / sd - 1.0).abs() < 0.2 && (se_mean / theory - 1.0).abs() < 0.2);
    // 3 sigma covers 99.7 %; with 200 draws at least 193 (binomial 3-sigma lower bound ~196).
    assert!(inside3 >= 193, "{inside3}/200 within 3 sigma");
    // The log-linear fit with theta^2 weights is consistent at this noise level.
    let pts: Vec<(f64, f64)> = taus
        .iter()
        .map(|&t| (t, (-k * t).exp() + sigma * rng.normal()))
        .collect();
    let ll = fit_decay_points(&pts, DecayMethod::LogLinear).unwrap();
    assert!((ll.k - k).abs() < 4.0 * ll.k_se.max(theory));
}

#[test]
fn wen_yu_minimum_fluidization_for_scene_b() {
    // 2 mm glass (2526 kg/m3) in air at 300 K (rho 1.17, mu 1.85e-5):
    // Ar = 1.17 * 2524.83 * 9.81 * 8e-9 / (1.85e-5)^2 = 6.7738e5;
    // Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7 = sqrt(1135.69 + 27637) - 33.7 = 135.93;
    // u_mf = Re_mf mu / (rho d) = 1.0746 m/s, just below the seed's u_bg = 1.1 m/s.
    let (rho, mu) = (1.17, 1.85e-5);
    let ar = archimedes(2e-3, 2526.0, rho, mu, G).unwrap();
    assert!((ar / 6.7738e5 - 1.0).abs() < 1e-4, "Ar = {ar}");
    let umf = u_mf_wen_yu(2e-3, 2526.0, rho, mu, G).unwrap();
    assert!((umf - 1.0746).abs() < 1e-3, "u_mf = {umf}");
    assert!(umf < 1.1);
    // Ergun-based check: at u_mf the bed weight balances the Ergun drop,
    // (1-e)(rho_p - rho) g = 150 (1-e)^2 mu U/(e^3 d^2) + 1.75 (1-e) rho U^2/(e^3 d).
    // Wen-Yu's constants correspond to e_mf ~ 0.4; solving Ergun for U at e = 0.40 and 0.42
    // must bracket it.
    let ergun_umf = |e: f64| {
        let d = 2e-3;
        let a = 1.75 * rho / (e.powi(3) * d);
        let b = 150.0 * (1.0 - e) * mu / (e.powi(3) * d * d);
        let c = -(2526.0 - rho) * G;
        (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
    };
    println!(
        "u_mf Wen-Yu {umf:.4}, Ergun e=0.40: {:.4}, e=0.42: {:.4}",
        ergun_umf(0.40),
        ergun_umf(0.42)
    );
    assert!(ergun_umf(0.40) < umf && umf < ergun_umf(0.42));
    // Small-Ar limit: u_mf -> d^2 (rho_p - rho) g / (1650 mu) (Stokes regime).
    let (d, rp) = (50e-6, 2526.0);
    let stokes = d * d * (rp - rho) * G / (2.0 * 33.7 / 0.0408 * mu);
    assert!((u_mf_wen_yu(d, rp, rho, mu, G).unwrap() / stokes - 1.0).abs() < 1e-3);
    assert!(u_mf_wen_yu(2e-3, 1.0, rho, mu, G).is_err());
}

#[test]
fn davidson_harrison_for_scene_b() {
    // 2 mm, u_bg 1.1 m/s, air rho 1.17, Cp 1010, k 0.026, d_b = 0.06 m:
    // convective (2/pi) 1.1 * 1.17 * 1010 = 827.52; conductive 0.6 sqrt(30.72) 9.81^0.25 / 0.06^0.25
    // = 0.6 * 5.5427 * 1.7698 / 0.49492 = 11.89 W/m2K.
    let dh = davidson_harrison(1.1, 1.17, 1010.0, 0.026, 0.06, G).unwrap();
    assert!((dh.convective - 827.52).abs() < 0.01, "{dh:?}");
    assert!((dh.conductive - 11.89).abs() < 0.01, "{dh:?}");
    assert!((dh.total() - dh.convective - dh.conductive).abs() < 1e-12);
    assert!(davidson_harrison(1.1, 1.17, 1010.0, 0.026, 0.0, G).is_err());
}
