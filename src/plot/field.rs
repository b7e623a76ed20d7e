//! x-z heat maps of grid fields with colour bars (seed Figs. 4-7): one scale for several
//! frames, or one per frame with optional gas velocity arrows.

use super::{ensure_font, PlotError, TmpImage, FAMILY};
use crate::analysis::check_field;
use crate::grid::Grid;
use plotters::prelude::*;
use std::path::Path;

/// Which depth (y) cells a 2-D x-z picture shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthSlice {
    /// Mean over all j.
    Average,
    /// j = ny / 2.
    Middle,
    /// A given j (clamped to the grid).
    Index(usize),
}

/// The x-z plane of a field, index i + nx k.
pub fn xz_plane(grid: &Grid, field: &[f64], slice: DepthSlice) -> Vec<f64> {
    let [nx, ny, nz] = grid.n;
    match slice {
        DepthSlice::Average => crate::analysis::bubble::depth_average(grid, field),
        DepthSlice::Middle | DepthSlice::Index(_) => {
            let j = match slice {
                DepthSlice::Index(j) => j.min(ny - 1),
                _ => ny / 2,
            };
            (0..nz)
                .flat_map(|k| (0..nx).map(move |i| (i, k)))
                .map(|(i, k)| field[grid.index(i, j, k)])
                .collect()
        }
    }
}

/// Viridis, 9 control points, linearly interpolated; `s` in [0, 1].
pub fn viridis(s: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Colour range: the given one, else min/max of the data (widened if flat).
pub(super) fn colour_range(range: Option<(f64, f64)>, data: &[&[f64]]) -> (f64, f64) {
    let (lo, hi) = range.unwrap_or_else(|| {
        data.iter()
            .flat_map(|d| d.iter())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    });
    if !(lo.is_finite() && hi.is_finite()) {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

pub(super) const PANEL_H: u32 = 560;
pub(super) const BAR_W: u32 = 110;
pub(super) const TITLE_H: u32 = 40;

/// Width of one heat-map panel of height [`PANEL_H`] with the grid's x/z aspect ratio.
pub(super) fn panel_width(grid: &Grid) -> u32 {
    let plot_h = (PANEL_H - 70) as f64;
    (plot_h * grid.size[0] / grid.size[2]).round() as u32 + 80
}

pub(super) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

pub(super) fn draw_panel(
    path: &Path,
    area: &Area,
    grid: &Grid,
    plane: &[f64],
    (lo, hi): (f64, f64),
    caption: &str,
    arrows: Option<(&[f64], &[f64])>,
) -> Result<(), PlotError> {
    let [nx, _, nz] = grid.n;
    let d = grid.dx();
    let mut chart = tryd!(
        path,
        ChartBuilder::on(area)
            .caption(caption, (FAMILY, 18))
            .margin(6)
            .x_label_area_size(40)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..grid.size[0], 0.0..grid.size[2])
    );
    tryd!(
        path,
        chart.draw_series(
            (0..nz)
                .flat_map(|k| (0..nx).map(move |i| (i, k)))
                .map(|(i, k)| {
                    let v = plane[i + nx * k];
                    let s = (v - lo) / (hi - lo);
                    let (x0, z0) = (i as f64 * d[0], k as f64 * d[2]);
                    // No value (no particles in the cell): light grey.
                    let c = if v.is_finite() {
                        viridis(s)
                    } else {
                        RGBColor(225, 225, 225)
                    };
                    Rectangle::new([(x0, z0), (x0 + d[0], z0 + d[2])], c.filled())
                })
        )
    );
    if let Some((ux, uz)) = arrows {
        // One arrow per cell, from its centre, the fastest one cell wide.
        let vmax = ux
            .iter()
            .zip(uz)
            .map(|(a, b)| (a * a + b * b).sqrt())
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if vmax > 0.0 {
            let scale = 0.9 * d[0].min(d[2]) / vmax;
            let lines = (0..nz)
                .flat_map(|k| (0..nx).map(move |i| (i, k)))
                .filter_map(|(i, k)| {
                    let (a, b) = (ux[i + nx * k], uz[i + nx * k]);
                    if !(a.is_finite() && b.is_finite()) || a == 0.0 && b == 0.0 {
                        return None;
                    }
                    let (xc, zc) = ((i as f64 + 0.5) * d[0], (k as f64 + 0.5) * d[2]);
                    let (x1, z1) = (xc + a * scale, zc + b * scale);
                    // Head: two short strokes back from the tip at +-25 degrees.
                    let (l, ang) = (0.35 * (a * a + b * b).sqrt() * scale, b.atan2(a));
                    let h1 = (x1 - l * (ang - 0.44).cos(), z1 - l * (ang - 0.44).sin());
                    let h2 = (x1 - l * (ang + 0.44).cos(), z1 - l * (ang + 0.44).sin());
                    Some(PathElement::new(
                        vec![(xc, zc), (x1, z1), h1, (x1, z1), h2],
                        WHITE.stroke_width(1),
                    ))
                });
            tryd!(path, chart.draw_series(lines));
        }
    }
    tryd!(
        path,
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("z [m]")
            .x_labels(3)
            .y_labels(7)
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 14))
            .draw()
    );
    Ok(())
}

pub(super) fn draw_colour_bar(
    path: &Path,
    area: &Area,
    (lo, hi): (f64, f64),
) -> Result<(), PlotError> {
    let mut bar = tryd!(
        path,
        ChartBuilder::on(area)
            .margin_top(30)
            .margin_bottom(34)
            .margin_right(8)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, lo..hi)
    );
    let n = 128;
    tryd!(
        path,
        bar.draw_series((0..n).map(|m| {
            let (a, b) = (m as f64 / n as f64, (m + 1) as f64 / n as f64);
            Rectangle::new(
                [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
                viridis(0.5 * (a + b)).filled(),
            )
        }))
    );
    tryd!(
        path,
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(8)
            .label_style((FAMILY, 13))
            .draw()
    );
    Ok(())
}

/// One x-z heat map of `field` (grid order) with a colour bar; `range` = (min, max) of the colour
/// scale (None: the data's). Returns the image size (width, height) in pixels.
pub fn field_snapshot_png(
    path: &Path,
    grid: &Grid,
    field: &[f64],
    slice: DepthSlice,
    range: Option<(f64, f64)>,
    title: &str,
) -> Result<(u32, u32), PlotError> {
    multi_snapshot_png(path, grid, &[(f64::NAN, field)], slice, range, title)
}

/// Side-by-side x-z heat maps of several frames `(t [s], field)` sharing one colour scale,
/// each panel titled with its time (omitted where t is NaN). Returns (width, height) in pixels.
pub fn multi_snapshot_png(
    path: &Path,
    grid: &Grid,
    frames: &[(f64, &[f64])],
    slice: DepthSlice,
    range: Option<(f64, f64)>,
    title: &str,
) -> Result<(u32, u32), PlotError> {
    if frames.is_empty() {
        return Err(PlotError::Empty("no frames"));
    }
    for (_, f) in frames {
        check_field("field", f, grid.cells())?;
    }
    ensure_font()?;
    let planes: Vec<Vec<f64>> = frames
        .iter()
        .map(|(_, f)| xz_plane(grid, f, slice))
        .collect();
    let refs: Vec<&[f64]> = planes.iter().map(|p| p.as_slice()).collect();
    let range = colour_range(range, &refs);
    let pw = panel_width(grid);
    let size = (pw * frames.len() as u32 + BAR_W, PANEL_H + TITLE_H);
    let png = TmpImage::png(path);
    let png_tmp = png.tmp.clone();
    let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
    tryd!(path, root.fill(&WHITE));
    let body = tryd!(path, root.titled(title, (FAMILY, 22)));
    let (panels, bar) = body.split_horizontally(pw * frames.len() as u32);
    let cols = panels.split_evenly((1, frames.len()));
    for ((area, plane), (t, _)) in cols.iter().zip(&planes).zip(frames) {
        let caption = if t.is_nan() {
            String::new()
        } else {
            format!("t = {t:.3} s")
        };
        draw_panel(path, area, grid, plane, range, &caption, None)?;
    }
    draw_colour_bar(path, &bar, range)?;
    tryd!(path, root.present());
    png.commit()?;
    Ok(size)
}

/// Like [`multi_snapshot_png`], but every panel has its own colour scale and bar (the seed's
/// Figs. 4-7: the bubble cools fast, so one scale for all times flattens the later frames), and
/// optionally gas velocity arrows `(u_x, u_z)` per frame over the field (Fig. 5a).
pub fn snapshot_panels_png(
    path: &Path,
    grid: &Grid,
    frames: &[(f64, &[f64])],
    arrows: Option<&[(&[f64], &[f64])]>,
    slice: DepthSlice,
    range: Option<(f64, f64)>,
    title: &str,
) -> Result<(u32, u32), PlotError> {
    if frames.is_empty() {
        return Err(PlotError::Empty("no frames"));
    }
    // NaN is allowed here: cells without a value (no particles) are drawn grey.
    if frames.iter().any(|(_, f)| f.len() != grid.cells()) {
        return Err(PlotError::Empty("a field's length does not match the grid"));
    }
    if let Some(a) = arrows {
        if a.len() != frames.len() {
            return Err(PlotError::Empty("one velocity field per frame"));
        }
        for (ux, uz) in a {
            check_field("u_x", ux, grid.cells())?;
            check_field("u_z", uz, grid.cells())?;
        }
    }
    ensure_font()?;
    let pw = panel_width(grid) + BAR_W;
    let size = (pw * frames.len() as u32, PANEL_H + TITLE_H);
    let png = TmpImage::png(path);
    let png_tmp = png.tmp.clone();
    let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
    tryd!(path, root.fill(&WHITE));
    let body = tryd!(path, root.titled(title, (FAMILY, 22)));
    let cols = body.split_evenly((1, frames.len()));
    for (n, (area, (t, f))) in cols.iter().zip(frames).enumerate() {
        let plane = xz_plane(grid, f, slice);
        let finite: Vec<f64> = plane.iter().copied().filter(|v| v.is_finite()).collect();
        let r = colour_range(range, &[&finite]);
        let planes_u =
            arrows.map(|a| (xz_plane(grid, a[n].0, slice), xz_plane(grid, a[n].1, slice)));
        let (panel, bar) = area.split_horizontally(pw - BAR_W);
        let caption = if t.is_nan() {
            String::new()
        } else {
            format!("t = {t:.3} s")
        };
        draw_panel(
            path,
            &panel,
            grid,
            &plane,
            r,
            &caption,
            planes_u.as_ref().map(|(a, b)| (a.as_slice(), b.as_slice())),
        )?;
        draw_colour_bar(path, &bar, r)?;
    }
    tryd!(path, root.present());
    png.commit()?;
    Ok(size)
}
