//! Line and point plots, category maps (the stability map) and work-precision diagrams.

use super::field::TITLE_H;
use super::{ensure_font, PlotError, TmpImage, FAMILY};
use plotters::prelude::*;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeriesStyle {
    Line,
    Points,
    LinePoints,
}

/// One labelled data series of a line plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
}

impl Series {
    pub fn line(label: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            style: SeriesStyle::Line,
        }
    }
    pub fn points(label: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            style: SeriesStyle::Points,
        }
    }
}

/// Image size of [`line_plot_png`].
pub const LINE_PLOT_SIZE: (u32, u32) = (800, 560);

/// Ten distinguishable colours (matplotlib's tab10), for plots with many curves.
const TAB10: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Six colours for line plots: tab10's first five, then black.
fn palette(i: usize) -> RGBColor {
    match i % 6 {
        5 => RGBColor(0, 0, 0),
        k => TAB10[k],
    }
}

/// Line/point plot of several series with a legend; axis ranges cover all finite points.
/// Returns (width, height) in pixels.
pub fn line_plot_png(
    path: &Path,
    series: &[Series],
    x_label: &str,
    y_label: &str,
    title: &str,
) -> Result<(u32, u32), PlotError> {
    let finite = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    if finite().next().is_none() {
        return Err(PlotError::Empty("no finite points"));
    }
    ensure_font()?;
    let (mut x0, mut x1, mut y0, mut y1) = finite().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    );
    let pad = |lo: &mut f64, hi: &mut f64| {
        let w = if *hi > *lo { *hi - *lo } else { 1.0 };
        *lo -= 0.04 * w;
        *hi += 0.04 * w;
    };
    pad(&mut x0, &mut x1);
    pad(&mut y0, &mut y1);
    let png = TmpImage::png(path);
    let png_tmp = png.tmp.clone();
    let root = BitMapBackend::new(&png_tmp, LINE_PLOT_SIZE).into_drawing_area();
    tryd!(path, root.fill(&WHITE));
    let mut chart = tryd!(
        path,
        ChartBuilder::on(&root)
            .caption(title, (FAMILY, 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
    );
    tryd!(
        path,
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
    );
    for (n, s) in series.iter().enumerate() {
        let colour = palette(n);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let line = matches!(s.style, SeriesStyle::Line | SeriesStyle::LinePoints);
        let dots = matches!(s.style, SeriesStyle::Points | SeriesStyle::LinePoints);
        if line {
            let ann = tryd!(
                path,
                chart.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            );
            ann.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        }
        if dots {
            let ann = tryd!(
                path,
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())),)
            );
            if !line {
                ann.label(s.label.clone())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
            }
        }
    }
    tryd!(
        path,
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
    );
    tryd!(path, root.present());
    png.commit()?;
    Ok(LINE_PLOT_SIZE)
}

/// One panel of a [`category_map_png`]: `cells[iy][ix]` indexes `categories`.
pub struct CategoryPanel {
    pub title: String,
    pub cells: Vec<Vec<usize>>,
}

/// A grid of panels (rows of [`CategoryPanel`]), each a map of categories over two discrete
/// axes, with the axes' tick labels, the category names (a legend with their colours) and a title.
pub struct CategoryMap<'a> {
    pub panels: &'a [Vec<CategoryPanel>],
    pub x_ticks: &'a [String],
    pub y_ticks: &'a [String],
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub categories: &'a [String],
    pub title: &'a str,
}

/// Draw a [`CategoryMap`] (a stability map). Returns (width, height) in pixels.
pub fn category_map_png(path: &Path, map: &CategoryMap) -> Result<(u32, u32), PlotError> {
    let CategoryMap {
        panels,
        x_ticks,
        y_ticks,
        x_label,
        y_label,
        categories,
        title,
    } = *map;
    // tab10 in the categories' order: stable green, then red, blue, ...
    const C: [RGBColor; 9] = [
        TAB10[2], TAB10[1], TAB10[0], TAB10[3], TAB10[4], TAB10[5], TAB10[6], TAB10[8], TAB10[7],
    ];
    let rows = panels.len();
    let cols = panels.iter().map(|r| r.len()).max().unwrap_or(0);
    if rows == 0 || cols == 0 {
        return Err(PlotError::Empty("no panels"));
    }
    ensure_font()?;
    let (pw, ph) = (300u32, 260u32);
    let legend_h = 30 * categories.len().div_ceil(3) as u32 + 10;
    let size = (pw * cols as u32, ph * rows as u32 + TITLE_H + legend_h);
    let png = TmpImage::png(path);
    let png_tmp = png.tmp.clone();
    let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
    tryd!(path, root.fill(&WHITE));
    let body = tryd!(path, root.titled(title, (FAMILY, 20)));
    let (grid_area, legend) = body.split_vertically(ph * rows as u32);
    let areas = grid_area.split_evenly((rows, cols));
    let (nx, ny) = (x_ticks.len(), y_ticks.len());
    for (r, row) in panels.iter().enumerate() {
        for (c, p) in row.iter().enumerate() {
            let area = &areas[r * cols + c];
            let mut chart = tryd!(
                path,
                ChartBuilder::on(area)
                    .caption(&p.title, (FAMILY, 14))
                    .margin(6)
                    .x_label_area_size(34)
                    .y_label_area_size(44)
                    .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
            );
            tryd!(
                path,
                chart.draw_series(p.cells.iter().enumerate().flat_map(|(iy, line)| {
                    line.iter().enumerate().map(move |(ix, &k)| {
                        Rectangle::new(
                            [
                                (ix as f64 - 0.46, iy as f64 - 0.46),
                                (ix as f64 + 0.46, iy as f64 + 0.46),
                            ],
                            C[k % C.len()].filled(),
                        )
                    })
                }))
            );
            tryd!(
                path,
                chart
                    .configure_mesh()
                    .disable_mesh()
                    .x_labels(nx)
                    .y_labels(ny)
                    .x_label_formatter(&|v| {
                        let i = v.round();
                        if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < nx {
                            x_ticks[i as usize].clone()
                        } else {
                            String::new()
                        }
                    })
                    .y_label_formatter(&|v| {
                        let i = v.round();
                        if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < ny {
                            y_ticks[i as usize].clone()
                        } else {
                            String::new()
                        }
                    })
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .label_style((FAMILY, 11))
                    .axis_desc_style((FAMILY, 12))
                    .draw()
            );
        }
    }
    // Legend: three categories a line.
    let lines = legend.split_evenly((categories.len().div_ceil(3).max(1), 3));
    for (k, (name, area)) in categories.iter().zip(lines.iter()).enumerate() {
        tryd!(
            path,
            area.draw(&Rectangle::new(
                [(10, 8), (28, 24)],
                C[k % C.len()].filled()
            ))
        );
        tryd!(
            path,
            area.draw(&Text::new(name.clone(), (34, 9), (FAMILY, 13).into_font()))
        );
    }
    tryd!(path, root.present());
    png.commit()?;
    Ok(size)
}

/// One panel of a [`work_precision_png`]: error against cost on log-log axes.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkPrecisionPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// One curve per family of settings, points joined in the order given. Points that are not
    /// finite, or have x <= 0, are left out.
    pub series: Vec<Series>,
    /// The Pareto front (no other point is both cheaper and more accurate), drawn as a wide grey
    /// band through ringed points, in the order given.
    pub front: Vec<(f64, f64)>,
    /// Errors below this (zero errors included) are drawn at it; the panel says so.
    pub y_floor: f64,
}

/// Tick label of a log axis: 1, 2 and 5 times a power of ten (`2e-3`), nothing between.
fn log_tick(v: &f64) -> String {
    // (the key points are 10^k (1 + i) up to rounding)
    let m = v / 10f64.powf((v.log10() + 1e-9).floor());
    if [1.0, 2.0, 5.0].iter().any(|t| (m - t).abs() < 1e-6 * t) {
        format!("{v:.0e}")
    } else {
        String::new()
    }
}

/// Work-precision diagrams: panels of [`WorkPrecisionPanel`] in rows of `cols`, log-log, with the
/// Pareto front marked and one legend (the families of the first panel, the same colours in
/// every panel) under the panels. Returns (width, height) in pixels.
pub fn work_precision_png(
    path: &Path,
    panels: &[WorkPrecisionPanel],
    cols: usize,
    title: &str,
) -> Result<(u32, u32), PlotError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols);
    if rows == 0 {
        return Err(PlotError::Empty("no panels"));
    }
    ensure_font()?;
    let names: Vec<String> = panels[0].series.iter().map(|s| s.label.clone()).collect();
    let (pw, ph) = (520u32, 400u32);
    let per_line = 3usize;
    let legend_h = 24 * (names.len() + 1).div_ceil(per_line) as u32 + 12;
    let size = (pw * cols as u32, ph * rows as u32 + TITLE_H + legend_h);
    let png = TmpImage::png(path);
    let png_tmp = png.tmp.clone();
    let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
    tryd!(path, root.fill(&WHITE));
    let body = tryd!(path, root.titled(title, (FAMILY, 20)));
    let (grid_area, legend) = body.split_vertically(ph * rows as u32);
    let areas = grid_area.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let floor = p.y_floor;
        let clamp = |q: (f64, f64)| (q.0, q.1.max(floor));
        let ok = |q: &(f64, f64)| q.0.is_finite() && q.1.is_finite() && q.0 > 0.0;
        let all: Vec<(f64, f64)> = p
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .chain(p.front.iter().copied())
            .filter(ok)
            .map(clamp)
            .collect();
        if all.is_empty() {
            continue;
        }
        let (x0, x1, y0, y1) = all.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(a, b, c, d), q| (a.min(q.0), b.max(q.0), c.min(q.1), d.max(q.1)),
        );
        // Some room either side, and a power of ten inside (the log axis ticks start there).
        let decade = |lo: f64, hi: f64| {
            let d = 10f64.powf(lo.log10().ceil());
            (if d > hi { d / 10.0 } else { lo }, hi)
        };
        let (x0, x1) = decade(x0 / 1.4, x1 * 1.4);
        let (y0, y1) = decade(y0 / 1.6, y1 * 1.6);
        let floored = all.iter().any(|q| q.1 <= floor);
        let caption = if floored {
            format!("{} (< {floor:.0e} drawn at it)", p.title)
        } else {
            p.title.clone()
        };
        let mut chart = tryd!(
            path,
            ChartBuilder::on(area)
                .caption(caption, (FAMILY, 15))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        );
        tryd!(
            path,
            chart
                .configure_mesh()
                .x_desc(p.x_label.as_str())
                .y_desc(p.y_label.as_str())
                .x_label_formatter(&log_tick)
                .y_label_formatter(&log_tick)
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .bold_line_style(RGBColor(225, 225, 225))
                .light_line_style(TRANSPARENT)
                .draw()
        );
        let front: Vec<(f64, f64)> = p.front.iter().copied().filter(ok).map(clamp).collect();
        let band = RGBColor(150, 150, 150).mix(0.45).stroke_width(9);
        tryd!(
            path,
            chart.draw_series(LineSeries::new(front.clone(), band))
        );
        for (n, s) in p.series.iter().enumerate() {
            let colour = TAB10[n % TAB10.len()];
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(ok).map(clamp).collect();
            tryd!(
                path,
                chart.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            );
            tryd!(
                path,
                chart.draw_series(pts.iter().map(|&q| Circle::new(q, 3, colour.filled())))
            );
        }
        tryd!(
            path,
            chart.draw_series(
                front
                    .iter()
                    .map(|&q| Circle::new(q, 6, BLACK.stroke_width(1)))
            )
        );
    }
    let lines = legend.split_evenly(((names.len() + 1).div_ceil(per_line), per_line));
    for (k, area) in lines.iter().enumerate().take(names.len() + 1) {
        if k < names.len() {
            let colour = TAB10[k % TAB10.len()];
            tryd!(
                path,
                area.draw(&PathElement::new(
                    vec![(10, 12), (34, 12)],
                    colour.stroke_width(2)
                ))
            );
            tryd!(path, area.draw(&Circle::new((22, 12), 3, colour.filled())));
            tryd!(
                path,
                area.draw(&Text::new(
                    names[k].clone(),
                    (40, 5),
                    (FAMILY, 13).into_font()
                ))
            );
        } else {
            tryd!(
                path,
                area.draw(&PathElement::new(
                    vec![(10, 12), (34, 12)],
                    RGBColor(150, 150, 150).mix(0.45).stroke_width(9)
                ))
            );
            tryd!(
                path,
                area.draw(&Circle::new((22, 12), 6, BLACK.stroke_width(1)))
            );
            tryd!(
                path,
                area.draw(&Text::new(
                    "Pareto front (nothing cheaper is as accurate)",
                    (40, 5),
                    (FAMILY, 13).into_font()
                ))
            );
        }
    }
    tryd!(path, root.present());
    png.commit()?;
    Ok(size)
}
