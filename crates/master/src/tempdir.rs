//! Temporary folders of this process: unpacked FMUs and staged resources, under the system
//! temp folder with unpredictable names (the `tempfile` crate), removed on drop (every error
//! path), by [`remove_all`] (an application's signal handler calls it before it exits), and,
//! for processes that are gone (a SIGKILL), swept by the next process's first [`temp_prefix`].

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary folders to remove if the process is stopped by a signal.
static TEMP_DIRS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Remove every temporary folder of this process now (a signal handler's last act).
pub fn remove_all() {
    let dirs = match TEMP_DIRS.lock() {
        Ok(mut d) => std::mem::take(&mut *d),
        Err(p) => std::mem::take(&mut *p.into_inner()),
    };
    for d in dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A temporary folder with an unpredictable name under the system temp folder, removed on drop
/// and when a signal stops the process.
#[derive(Debug)]
pub struct TempDir {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

impl TempDir {
    /// A new folder named `<prefix><random>`.
    pub fn new(prefix: &str) -> std::io::Result<TempDir> {
        let dir = tempfile::Builder::new().prefix(prefix).tempdir()?;
        let path = dir.path().to_path_buf();
        if let Ok(mut d) = TEMP_DIRS.lock() {
            d.push(path.clone());
        }
        Ok(TempDir {
            dir: Some(dir),
            path,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if let Ok(mut d) = TEMP_DIRS.lock() {
            d.retain(|p| p != &self.path);
        }
        if let Some(d) = self.dir.take() {
            let _ = d.close();
        }
    }
}

/// The name prefix of this process's temporary folders under the system temp folder:
/// `hotbed-<pid>-<what>-` (unpacked FMUs, staged resources). The first call sweeps the
/// folders of processes that are gone ([`sweep_dead_temp`]).
pub fn temp_prefix(what: &str) -> String {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    SWEPT.call_once(|| {
        sweep_dead_temp();
    });
    format!("hotbed-{}-{what}-", std::process::id())
}

/// The kinds of folder [`temp_prefix`] is called for (the sweep touches no other name).
const TEMP_KINDS: [&str; 3] = ["fmu", "export", "start"];

/// The pid in a temporary folder's name `hotbed-<pid>-<kind>-...` made by [`temp_prefix`].
fn temp_pid(name: &str) -> Option<i32> {
    let mut parts = name.strip_prefix("hotbed-")?.splitn(3, '-');
    let digits = parts.next()?;
    let kind = parts.next()?;
    parts.next()?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if !TEMP_KINDS.contains(&kind) {
        return None;
    }
    digits.parse().ok().filter(|&p| p > 0)
}

/// Whether process `pid` exists (a zombie not yet reaped counts).
fn process_alive(pid: i32) -> bool {
    // SAFETY: signal 0 only checks that the process exists and may be signalled.
    if unsafe { libc::kill(pid, 0) } == 0 {
        return true;
    }
    std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Remove the temporary folders (`hotbed-<pid>-...`, see [`temp_prefix`]) of processes that
/// are gone, so a run killed with SIGKILL does not leave its unpacked FMUs in the temp folder
/// for good. Returns what was removed.
pub fn sweep_dead_temp() -> Vec<PathBuf> {
    let own = std::process::id() as i32;
    let mut removed = Vec::new();
    let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) else {
        return removed;
    };
    for e in rd.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        // Folders only (never through a link), of processes that are gone.
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if pid == own || !is_dir || process_alive(pid) {
            continue;
        }
        let p = e.path();
        if std::fs::remove_dir_all(&p).is_ok() {
            removed.push(p);
        }
    }
    removed
}
