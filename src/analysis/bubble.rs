//! Bubble detection and bubble statistics on porosity fields (seed Section 5, Figs. 8-9,
//! Table 3).
//!
//! Pseudo-2D reading: the bed is a few cells deep (y), so the bubble is traced on the
//! depth-averaged porosity of each (i, k) column (the paper's "average porosity in a grid cell"),
//! thresholded (0.75 in the paper) and labelled with 4-connectivity in the x-z plane. A column
//! in the bubble contributes all its depth cells: area A = n_columns dx dz, volume V = A l_y,
//! and the effective diameter is that of a cylinder of the same volume, d_b = sqrt(4 A / pi).

use super::fit::{linear_fit, LineFit};
use super::{check_field, AnalysisError};
use crate::grid::Grid;

/// Which connected low-solids region is "the bubble".
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Select {
    /// The component with the most cells.
    Largest,
    /// The component containing the point (x, z) [m], else the one with a cell nearest to it
    /// (e.g. the nozzle exit).
    NearestTo { x: f64, z: f64 },
}

/// Bubble detection settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BubbleOptions {
    /// Columns with depth-averaged porosity strictly above this are bubble [-] (paper: 0.75).
    pub threshold: f64,
    pub select: Select,
}

impl Default for BubbleOptions {
    fn default() -> Self {
        BubbleOptions {
            threshold: 0.75,
            select: Select::Largest,
        }
    }
}

/// One detected bubble.
#[derive(Clone, Debug, PartialEq)]
pub struct Bubble {
    /// The (i, k) columns of the bubble.
    pub columns: Vec<(usize, usize)>,
    /// All grid cells (every depth cell of each column), in grid order.
    pub cells: Vec<usize>,
    /// Projected area in the x-z plane [m2].
    pub area: f64,
    /// Volume A l_y [m3].
    pub volume: f64,
    /// Effective (cylinder) diameter sqrt(4 A / pi) [m].
    pub diameter: f64,
    /// Centroid (x, z) of the bubble area [m].
    pub centre: [f64; 2],
}

/// Depth-averaged field on the (i, k) plane, index i + nx k.
pub fn depth_average(grid: &Grid, field: &[f64]) -> Vec<f64> {
    let [nx, ny, nz] = grid.n;
    let mut out = vec![0.0; nx * nz];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                out[i + nx * k] += field[grid.index(i, j, k)];
            }
        }
    }
    out.iter_mut().for_each(|v| *v /= ny as f64);
    out
}

/// Find the bubble in a porosity field (grid order). `Ok(None)` when no column exceeds the
/// threshold.
pub fn detect_bubble(
    grid: &Grid,
    porosity: &[f64],
    opts: &BubbleOptions,
) -> Result<Option<Bubble>, AnalysisError> {
    check_field("porosity", porosity, grid.cells())?;
    if !opts.threshold.is_finite() {
        return Err(AnalysisError::InvalidParameter {
            name: "threshold",
            value: opts.threshold,
            why: "must be finite",
        });
    }
    let [nx, ny, nz] = grid.n;
    let avg = depth_average(grid, porosity);
    let inside: Vec<bool> = avg.iter().map(|&e| e > opts.threshold).collect();
    // Label 4-connected components with an explicit stack (no recursion depth limits).
    let mut label = vec![usize::MAX; nx * nz];
    let mut components: Vec<Vec<(usize, usize)>> = Vec::new();
    for start in 0..nx * nz {
        if !inside[start] || label[start] != usize::MAX {
            continue;
        }
        let id = components.len();
        let mut comp = Vec::new();
        let mut stack = vec![start];
        label[start] = id;
        while let Some(c) = stack.pop() {
            let (i, k) = (c % nx, c / nx);
            comp.push((i, k));
            let mut visit = |n: usize| {
                if inside[n] && label[n] == usize::MAX {
                    label[n] = id;
                    stack.push(n);
                }
            };
            if i > 0 {
                visit(c - 1);
            }
            if i + 1 < nx {
                visit(c + 1);
            }
            if k > 0 {
                visit(c - nx);
            }
            if k + 1 < nz {
                visit(c + nx);
            }
        }
        components.push(comp);
    }
    if components.is_empty() {
        return Ok(None);
    }
    let d = grid.dx();
    let centre_of = |i: usize, k: usize| [(i as f64 + 0.5) * d[0], (k as f64 + 0.5) * d[2]];
    let chosen = match opts.select {
        Select::Largest => components
            .iter()
            .enumerate()
            .max_by_key(|(id, c)| (c.len(), std::cmp::Reverse(*id)))
            .map(|(id, _)| id)
            .unwrap_or(0),
        Select::NearestTo { x, z } => {
            let dist2 = |comp: &Vec<(usize, usize)>| {
                comp.iter()
                    .map(|&(i, k)| {
                        let c = centre_of(i, k);
                        (c[0] - x).powi(2) + (c[1] - z).powi(2)
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let (ci, _, ck) = grid.cell_of([x, 0.0, z]);
            let holder = label[ci + nx * ck];
            if holder != usize::MAX {
                holder
            } else {
                (0..components.len())
                    .min_by(|&a, &b| dist2(&components[a]).total_cmp(&dist2(&components[b])))
                    .unwrap_or(0)
            }
        }
    };
    let mut columns = components.swap_remove(chosen);
    columns.sort_by_key(|&(i, k)| (k, i));
    let n = columns.len() as f64;
    let area = n * d[0] * d[2];
    let mut centre = [0.0; 2];
    for &(i, k) in &columns {
        let c = centre_of(i, k);
        centre[0] += c[0] / n;
        centre[1] += c[1] / n;
    }
    let mut cells: Vec<usize> = columns
        .iter()
        .flat_map(|&(i, k)| (0..ny).map(move |j| (i, j, k)))
        .map(|(i, j, k)| grid.index(i, j, k))
        .collect();
    cells.sort_unstable();
    Ok(Some(Bubble {
        columns,
        cells,
        area,
        volume: area * grid.size[1],
        diameter: (4.0 * area / std::f64::consts::PI).sqrt(),
        centre,
    }))
}

/// Mean gas temperature of the bubble [K]: volume-weighted over its cells (uniform grid, so a
/// plain mean), or weighted by `weight` per cell (e.g. eps rho, giving the enthalpy-mean
/// temperature of the gas at constant Cp).
pub fn bubble_mean_temperature(
    grid: &Grid,
    bubble: &Bubble,
    t_gas: &[f64],
    weight: Option<&[f64]>,
) -> Result<f64, AnalysisError> {
    check_field("T_gas", t_gas, grid.cells())?;
    if let Some(w) = weight {
        check_field("weight", w, grid.cells())?;
    }
    let (mut sw, mut swt) = (0.0, 0.0);
    for &c in &bubble.cells {
        let w = weight.map_or(1.0, |w| w[c]);
        sw += w;
        swt += w * t_gas[c];
    }
    if sw.is_nan() || sw <= 0.0 {
        return Err(AnalysisError::Degenerate {
            what: "bubble mean temperature",
            why: "empty bubble or zero total weight",
        });
    }
    Ok(swt / sw)
}

/// Bubble rise velocity U_b [m/s] from the centre heights z(t): least-squares slope, with its
/// standard error.
pub fn rise_velocity(t: &[f64], z_centre: &[f64]) -> Result<LineFit, AnalysisError> {
    linear_fit(t, z_centre)
}

/// u0 / U_b of seed Table 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseSummary {
    /// Bubble rise velocity [m/s] and its standard error.
    pub u_b: f64,
    pub u_b_se: f64,
    /// Emulsion interstitial velocity u0 = u_bg / eps_mf [m/s].
    pub u0: f64,
    /// u0 / U_b and its standard error. Above 1 the gas in the emulsion overtakes the bubble
    /// (a "slow", cloudless bubble: the background gas flows up through it, with small
    /// circulation zones at its sides, seed Fig. 5b).
    pub ratio: f64,
    pub ratio_se: f64,
}

/// Combine the rise fit with u0 = u_bg / eps_mf (the seed uses eps_mf = 0.5).
pub fn rise_summary(fit: &LineFit, u_bg: f64, eps_mf: f64) -> Result<RiseSummary, AnalysisError> {
    let u0 = super::davidson::emulsion_interstitial_velocity(u_bg, eps_mf)?;
    if fit.slope.is_nan() || fit.slope <= 0.0 {
        return Err(AnalysisError::Degenerate {
            what: "rise summary",
            why: "bubble centre does not rise",
        });
    }
    let ratio = u0 / fit.slope;
    Ok(RiseSummary {
        u_b: fit.slope,
        u_b_se: fit.slope_se,
        u0,
        ratio,
        ratio_se: ratio * fit.slope_se / fit.slope,
    })
}
