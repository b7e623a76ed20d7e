//! What a run records, and the macro-step arithmetic every reader of a run shares: the rows
//! of `series.csv`, the field frames, and which step ends when.

/// One row of the time series.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Row {
    pub t: f64,
    pub values: Vec<f64>,
}

/// Everything a run recorded.
#[derive(Clone, Debug, Default)]
pub struct Record {
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
    /// Field snapshots at the scene's snapshot times: (t, porosity, T_gas, T_solid).
    pub frames: Vec<Frame>,
    /// Last exchanged fields at the end of the run.
    pub last: Option<Frame>,
    /// Frames for `animation.gif` (`--animate`; this invocation's steps only: a resumed run
    /// animates from where it resumed).
    pub animation: Vec<Frame>,
    pub coupling_iterations: Vec<usize>,
    /// Wall and CPU (user + system, all threads) time of the stepping loop \[s\].
    pub wall_seconds: f64,
    pub cpu_seconds: f64,
    pub steps: usize,
    /// The macro step a resumed run continued from.
    pub resumed_from_step: Option<usize>,
    /// `hotbed run` invocations that made this result (1 + resumes).
    pub invocations: u32,
    /// Checkpoints written by this invocation.
    pub checkpoints_written: usize,
    /// Files that could not be written (each named with why).
    pub write_failures: Vec<String>,
    /// The signal that stopped the run, if one did.
    pub interrupted: Option<String>,
    /// Whether series.csv on disk already holds every row (else it is written from `rows`).
    pub series_on_disk: bool,
    /// Why appending to series.csv failed, if it did (the rows are kept and written again at
    /// the end; `run::write_outputs` lists the file in `write_failures` if that fails too).
    pub series_failure: Option<String>,
    /// Wall time per stage of this invocation's stepping loop (see [`crate::stages`]; through
    /// FMUs only the master's stages are seen).
    pub stages: crate::stages::Times,
}

/// CPU time (user + system) of this process so far \[s\], from /proc/self/stat (0 elsewhere).
pub fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The fields after the command name (in parentheses, which may hold spaces).
    let rest = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime: fields 14 and 15 of the line, 12 and 13 after the name; 100 ticks/s.
    (ticks(11) + ticks(12)) / 100.0
}

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    pub t: f64,
    pub porosity: Vec<f64>,
    pub t_gas: Vec<f64>,
    /// Mean particle temperature per cell, heat_source / heat_coeff (NaN where no particles).
    pub t_solid: Vec<f64>,
    /// Interstitial gas velocity at the cell centres, x and z \[m/s\] (empty if not recorded).
    #[serde(default)]
    pub u_x: Vec<f64>,
    #[serde(default)]
    pub u_z: Vec<f64>,
}

/// Time at the end of macro step `step` of a run to `t_end` with step `h` (the last step may be
/// shortened to end at `t_end`; see [`macro_steps`]).
pub fn checkpoint_time(step: usize, h: f64, t_end: f64) -> f64 {
    let n = macro_steps(t_end, h);
    if step == n && (n as f64 * h - t_end).abs() > 1e-9 * h {
        t_end
    } else {
        step as f64 * h
    }
}

/// Macro steps of a run to `t_end` with step `h`: whole steps, and one shortened last step
/// when `t_end` is not a whole multiple of `h` (to round-off).
pub fn macro_steps(t_end: f64, h: f64) -> usize {
    let r = t_end / h;
    if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
        r.round().max(1.0) as usize
    } else {
        r.ceil() as usize
    }
}

/// The rows a run has written by the end of macro step `n`: t = 0, every `every`-th step and
/// the last of `n_steps`.
pub fn rows_written_by(n: usize, n_steps: usize, every: usize) -> Vec<usize> {
    let mut steps: Vec<usize> = (0..=n).step_by(every.max(1)).collect();
    if n == n_steps && steps.last() != Some(&n) {
        steps.push(n);
    }
    steps
}
