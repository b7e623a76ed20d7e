//! A work-precision sweep's data ([`Sweep`]: its error measures and one [`Sample`] per run),
//! the Pareto front and the cheapest run within a bound, and running one setting in process.

use crate::run::{run_scene, Record, RunOptions};
use crate::scene::Scene;

/// One error measure of a sweep.
#[derive(Clone, Debug)]
pub struct Metric {
    /// CSV column.
    pub key: &'static str,
    /// Panel title.
    pub label: &'static str,
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Sample {
    /// The curve it belongs to.
    pub family: String,
    /// What was set, in words.
    pub label: String,
    /// The settings as CSV columns (the same keys in every sample of a sweep).
    pub params: Vec<(&'static str, String)>,
    pub wall_seconds: f64,
    /// One per [`Sweep::metrics`]; NaN when the run failed.
    pub errors: Vec<f64>,
    /// Why the run failed.
    pub failure: Option<String>,
}

/// A whole sweep: what was compared against what, and every run.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// File stem of the outputs.
    pub name: String,
    pub title: String,
    /// The reduction and the reference, in words (printed, and the CSV's first line).
    pub note: String,
    pub metrics: Vec<Metric>,
    pub samples: Vec<Sample>,
}

/// Indices of the Pareto-optimal points of (cost, error): no other point has a cost and an
/// error both at most its own with one of them smaller. Points with a non-finite coordinate are
/// never on the front; of equal points only one is. Sorted by cost (errors then decrease).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The cheapest sample whose error `m` is at most `bound`.
pub fn cheapest_within(sweep: &Sweep, m: usize, bound: f64) -> Option<&Sample> {
    sweep
        .samples
        .iter()
        .filter(|s| s.failure.is_none() && s.errors[m] <= bound)
        .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
}

fn options(t_end: f64) -> RunOptions {
    RunOptions {
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-precision-{}", std::process::id())),
        ),
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        t_end: Some(t_end),
        ..Default::default()
    }
}

/// Run a scene; the record or why it failed.
pub fn run(scene: &Scene) -> Result<Record, String> {
    let r = run_scene(scene, &options(scene.time.t_end)).map_err(|e| e.to_string());
    let _ = std::fs::remove_dir_all(options(0.0).out_dir.unwrap_or_default());
    r
}

/// Run a scene `repeats` times (at least once): the first record with the smallest wall time
/// (the runs are deterministic, so only the time differs).
pub fn run_best_of(scene: &Scene, repeats: usize) -> Result<Record, String> {
    let mut best = run(scene)?;
    for _ in 1..repeats {
        let w = run(scene)?.wall_seconds;
        best.wall_seconds = best.wall_seconds.min(w);
    }
    Ok(best)
}

pub fn sample(
    family: &str,
    label: String,
    params: Vec<(&'static str, String)>,
    result: Result<(f64, Vec<f64>), String>,
    metrics: usize,
) -> Sample {
    match result {
        Ok((wall, errors)) => Sample {
            family: family.into(),
            label,
            params,
            wall_seconds: wall,
            errors,
            failure: None,
        },
        Err(e) => Sample {
            family: family.into(),
            label,
            params,
            wall_seconds: f64::NAN,
            errors: vec![f64::NAN; metrics],
            failure: Some(e),
        },
    }
}

/// One sample as a line of the report printed while a sweep goes on.
pub fn print_sample(s: &Sample) {
    match &s.failure {
        None => {
            let e: Vec<String> = s.errors.iter().map(|e| format!("{e:.3e}")).collect();
            println!(
                "  {:<62} {:>8.3} s  {}",
                s.label,
                s.wall_seconds,
                e.join(" ")
            );
        }
        Some(f) => println!("  {:<62} failed: {f}", s.label),
    }
}
