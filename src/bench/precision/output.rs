//! The outputs of a sweep: the cheapest-setting statements, the CSV, the work-precision
//! diagram, and the three files written together.

use super::sweep::{cheapest_within, pareto_front, Sweep};
use crate::plot::{Series, SeriesStyle, WorkPrecisionPanel};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Error bounds the summary names the cheapest setting for.
pub const BOUNDS: [f64; 2] = [0.01, 0.001];

/// The cheapest-setting statements, one line per metric and bound.
pub fn summary(sweep: &Sweep) -> String {
    let mut out = String::new();
    for (m, metric) in sweep.metrics.iter().enumerate() {
        for b in BOUNDS {
            let pct = format!("{} %", b * 100.0);
            let _ = match cheapest_within(sweep, m, b) {
                Some(s) => writeln!(
                    out,
                    "{}: cheapest within {pct}: {} ({:.3} s, error {:.2e})",
                    metric.label, s.label, s.wall_seconds, s.errors[m]
                ),
                None => {
                    let best = sweep
                        .samples
                        .iter()
                        .filter(|s| s.failure.is_none())
                        .map(|s| s.errors[m])
                        .fold(f64::INFINITY, f64::min);
                    writeln!(
                        out,
                        "{}: nothing within {pct} (smallest error {best:.2e})",
                        metric.label
                    )
                }
            };
        }
    }
    out
}

/// The CSV: a `#` line with the note, a header, one row per sample (with `on_front_<metric>`).
pub fn csv(sweep: &Sweep) -> String {
    let fronts: Vec<Vec<usize>> = (0..sweep.metrics.len())
        .map(|m| pareto_front(&points(sweep, m)))
        .collect();
    let mut out = format!("# {}\n", sweep.note.replace('\n', " "));
    let mut head = vec!["family".to_string(), "label".to_string()];
    if let Some(s) = sweep.samples.first() {
        head.extend(s.params.iter().map(|p| p.0.to_string()));
    }
    head.push("wall_s".into());
    head.extend(sweep.metrics.iter().map(|m| m.key.to_string()));
    head.extend(sweep.metrics.iter().map(|m| format!("on_front_{}", m.key)));
    head.push("failure".into());
    out += &head.join(",");
    out.push('\n');
    let q = |s: &str| format!("\"{}\"", s.replace('"', "'"));
    for (i, s) in sweep.samples.iter().enumerate() {
        let mut row = vec![q(&s.family), q(&s.label)];
        row.extend(s.params.iter().map(|p| q(&p.1)));
        row.push(format!("{:.4}", s.wall_seconds));
        row.extend(s.errors.iter().map(|e| format!("{e:.6e}")));
        row.extend(fronts.iter().map(|f| (f.contains(&i) as u8).to_string()));
        row.push(q(s.failure.as_deref().unwrap_or("")));
        out += &row.join(",");
        out.push('\n');
    }
    out
}

/// (wall time, error `m`) of every sample; failed runs are NaN.
fn points(sweep: &Sweep, m: usize) -> Vec<(f64, f64)> {
    sweep
        .samples
        .iter()
        .map(|s| (s.wall_seconds, s.errors[m]))
        .collect()
}

/// The diagram: one panel per metric, one curve per family.
pub fn png(sweep: &Sweep, path: &Path) -> Result<(), String> {
    let mut families: Vec<&str> = Vec::new();
    for s in &sweep.samples {
        if !families.contains(&s.family.as_str()) {
            families.push(&s.family);
        }
    }
    let panels: Vec<WorkPrecisionPanel> = (0..sweep.metrics.len())
        .map(|m| {
            let pts = points(sweep, m);
            let series = families
                .iter()
                .map(|f| Series {
                    label: f.to_string(),
                    points: sweep
                        .samples
                        .iter()
                        .zip(&pts)
                        .filter(|(s, _)| s.family == *f)
                        .map(|(_, p)| *p)
                        .collect(),
                    style: SeriesStyle::LinePoints,
                })
                .collect();
            WorkPrecisionPanel {
                title: sweep.metrics[m].label.to_string(),
                x_label: "wall time [s]".into(),
                y_label: "error".into(),
                series,
                front: pareto_front(&pts).into_iter().map(|i| pts[i]).collect(),
                y_floor: 1e-6,
            }
        })
        .collect();
    crate::plot::work_precision_png(path, &panels, 2, &sweep.title)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Write `<name>.csv`, `<name>.png` and `<name>.txt` into `out`; returns the paths.
pub fn write(sweep: &Sweep, out: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let stem = out.join(&sweep.name);
    let csv_path = stem.with_extension("csv");
    let txt_path = stem.with_extension("txt");
    let png_path = stem.with_extension("png");
    let w = |p: &Path, s: String| std::fs::write(p, s).map_err(|e| format!("{}: {e}", p.display()));
    w(&csv_path, csv(sweep))?;
    w(&txt_path, format!("{}\n\n{}", sweep.note, summary(sweep)))?;
    png(sweep, &png_path)?;
    Ok(vec![csv_path, png_path, txt_path])
}
