//! `series.csv` written row by row as the run goes (appended, so a kill keeps what was
//! written), read back on a resume, and the progress line.

use super::*;

/// `series.csv`, appended and flushed row by row. A write failure is reported once; the rows
/// stay in the record and the whole file is written again at the end.
pub(super) struct Series {
    pub(super) path: PathBuf,
    pub(super) w: Option<std::io::BufWriter<std::fs::File>>,
    pub(super) failed: Option<String>,
}

pub(super) fn csv_line(r: &Row) -> String {
    let mut s = format!("{}", r.t);
    for v in &r.values {
        s.push_str(&format!(",{v}"));
    }
    s.push('\n');
    s
}

pub(super) fn csv_header(columns: &[String]) -> String {
    let mut s = String::from("t");
    for c in columns {
        s.push(',');
        s.push_str(c);
    }
    s.push('\n');
    s
}

impl Series {
    pub(super) fn create(path: &Path, columns: &[String], first: &Row) -> Series {
        let mut s = Series {
            path: path.to_path_buf(),
            w: None,
            failed: None,
        };
        match std::fs::File::create(path) {
            Ok(f) => {
                s.w = Some(std::io::BufWriter::new(f));
                s.write(&csv_header(columns));
                s.write(&csv_line(first));
            }
            Err(e) => s.fail(e),
        }
        s
    }

    /// The rows of an existing series, each with the byte offset of its line's end, up to
    /// the first line that is not a whole row of these columns (a half-written last line). The
    /// header must match. Nothing is changed.
    pub(super) fn read(path: &Path, columns: &[String]) -> Result<Vec<(Row, u64)>, RunError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            RunError::Io(format!(
                "{}: {e} (a resume needs the series of the run it continues)",
                path.display()
            ))
        })?;
        let header = csv_header(columns);
        if !text.starts_with(&header) {
            return Err(RunError::Io(format!(
                "{}: its header is not this run's columns (another scene?)",
                path.display()
            )));
        }
        let mut end = header.len();
        let mut rows = Vec::new();
        for line in text[header.len()..].split_inclusive('\n') {
            if !line.ends_with('\n') {
                break;
            }
            let mut it = line.trim_end().split(',').map(|v| v.parse::<f64>());
            let Some(Ok(rt)) = it.next() else { break };
            let values: Result<Vec<f64>, _> = it.collect();
            match values {
                Ok(values) if values.len() == columns.len() => {
                    end += line.len();
                    rows.push((Row { t: rt, values }, end as u64));
                }
                _ => break,
            }
        }
        Ok(rows)
    }

    /// Open an existing series for a resume: cut after byte `keep` (the end of the last row
    /// the checkpoint has; later rows are written again) and append.
    pub(super) fn append_at(path: &Path, keep: u64) -> Result<Series, RunError> {
        let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", path.display()));
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io)?;
        f.set_len(keep).map_err(io)?;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io)?;
        std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0)).map_err(io)?;
        Ok(Series {
            path: path.to_path_buf(),
            w: Some(std::io::BufWriter::new(f)),
            failed: None,
        })
    }

    pub(super) fn fail(&mut self, e: std::io::Error) {
        let msg = format!("{}: {e}", self.path.display());
        eprintln!("hotbed: warning: {msg} (rows are kept and written again at the end)");
        self.failed = Some(msg);
        self.w = None;
    }

    pub(super) fn write(&mut self, line: &str) {
        use std::io::Write;
        if let Some(w) = self.w.as_mut() {
            if let Err(e) = w.write_all(line.as_bytes()).and_then(|_| w.flush()) {
                self.fail(e);
            }
        }
    }

    pub(super) fn push(&mut self, r: &Row) {
        self.write(&csv_line(r));
    }

    /// Whether every row reached the file.
    pub(super) fn ok(&self) -> bool {
        self.failed.is_none() && self.w.is_some()
    }
}

/// Progress for a person: on a terminal the bar does it; otherwise (a log file, a background
/// run) one line every 30 s with the time, the macro step, particle-steps/s and the ETA.
pub(super) struct Progress {
    pub(super) on: bool,
    pub(super) particles: f64,
    pub(super) dem_steps_per_macro: f64,
    pub(super) n_first: usize,
    pub(super) n_steps: usize,
    pub(super) start: std::time::Instant,
    pub(super) last: std::time::Instant,
}

impl Progress {
    const EVERY_S: f64 = 30.0;
    pub(super) fn new(
        quiet: &bool,
        particles: Option<f64>,
        dem_steps_per_macro: f64,
        n_first: usize,
        n_steps: usize,
    ) -> Progress {
        use std::io::IsTerminal;
        Progress {
            on: !*quiet && !std::io::stdout().is_terminal(),
            particles: particles.unwrap_or(0.0),
            dem_steps_per_macro,
            n_first,
            n_steps,
            start: std::time::Instant::now(),
            last: std::time::Instant::now(),
        }
    }
    pub(super) fn tick(&mut self, n: usize, t: f64) {
        if !self.on || self.last.elapsed().as_secs_f64() < Self::EVERY_S {
            return;
        }
        self.last = std::time::Instant::now();
        let el = self.start.elapsed().as_secs_f64();
        let done = (n - self.n_first) as f64;
        let rate = done / el.max(1e-9);
        let eta = (self.n_steps - n) as f64 / rate.max(1e-300);
        println!(
            "progress: t = {t:.5} s, macro step {n}/{}, {:.3e} particle-steps/s, elapsed {}, ETA {}",
            self.n_steps,
            rate * self.dem_steps_per_macro * self.particles,
            hms(el),
            hms(eta)
        );
    }
}
