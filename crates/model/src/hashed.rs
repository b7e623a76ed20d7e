//! A file beside its content-hash sidecar (`<file>` and `<sum>` holding the FNV-1a 64 hash of
//! the file as 16 hex digits): the settled-bed cache and the settling checkpoints.
//!
//! Written as a pair so that a process killed at any point (SIGKILL, out of memory, a session
//! that ends) loses at most the write in progress, never what was there before it:
//!
//! 1. the new content into `<file>.<pid>.tmp`, its hash into `<sum>.<pid>.tmp`;
//! 2. the sidecar renamed into place, then the content.
//!
//! A kill between the two renames leaves the new sidecar beside the old content. The reader
//! then finds the new content still in `<file>.<pid>.tmp` (complete: it was written before the
//! first rename) and finishes the write by renaming it into place. A kill in step 1 leaves the
//! old pair, which still matches, and a partial temporary file that matches nothing (removed by
//! the next write once its process is gone).

use std::path::{Path, PathBuf};

/// The hash as the sidecar holds it.
fn hex(bytes: &[u8]) -> String {
    format!("{:016x}", fmi2_shell::hash::fnv1a64(bytes))
}

fn io_err(f: &Path, e: std::io::Error) -> String {
    format!("{}: {e}", f.display())
}

/// `<path>.<pid>.tmp`.
fn tmp_of(path: &Path, pid: u32) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(format!(".{pid}.tmp"));
    PathBuf::from(s)
}

/// The temporary files `<path>.<pid>.tmp` beside `path`, with their pids.
fn tmps_of(path: &Path) -> Vec<(u32, PathBuf)> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return Vec::new();
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let prefix = format!("{name}.");
    let mut out: Vec<(u32, PathBuf)> = entries
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().into_string().ok()?;
            let pid = n.strip_prefix(&prefix)?.strip_suffix(".tmp")?;
            let pid: u32 = pid.parse().ok()?;
            Some((pid, e.path()))
        })
        .collect();
    out.sort();
    out
}

/// Whether process `pid` may still be writing (always true where that cannot be told).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

/// Write `bytes` to `file` and their hash to `sum` (see the module doc for the order).
pub fn write(file: &Path, sum: &Path, bytes: &[u8]) -> Result<(), String> {
    let pid = std::process::id();
    let (tmp, sum_tmp) = (tmp_of(file, pid), tmp_of(sum, pid));
    std::fs::write(&tmp, bytes).map_err(|e| io_err(&tmp, e))?;
    std::fs::write(&sum_tmp, format!("{}\n", hex(bytes))).map_err(|e| io_err(&sum_tmp, e))?;
    std::fs::rename(&sum_tmp, sum).map_err(|e| io_err(sum, e))?;
    std::fs::rename(&tmp, file).map_err(|e| io_err(file, e))?;
    // What killed writers left behind (a state can be hundreds of MB).
    for (p, t) in tmps_of(file).into_iter().chain(tmps_of(sum)) {
        if p != pid && !alive(p) {
            let _ = std::fs::remove_file(t);
        }
    }
    Ok(())
}

/// The content of `file` if it matches `sum`; else the content of a write that was killed
/// between its two renames (then renamed into place, finishing it). `Err` says why neither.
pub fn read(file: &Path, sum: &Path) -> Result<Vec<u8>, String> {
    let want = std::fs::read_to_string(sum).map_err(|e| io_err(sum, e))?;
    let want = want.trim();
    let bytes = std::fs::read(file).map_err(|e| io_err(file, e));
    if let Ok(b) = &bytes {
        if hex(b) == want {
            return Ok(bytes.unwrap_or_default());
        }
    }
    for (_, t) in tmps_of(file) {
        let Ok(b) = std::fs::read(&t) else { continue };
        if hex(&b) == want {
            log::info!(
                "{}: the write that {} was made for was stopped before its last rename; \
                 finishing it from {}",
                file.display(),
                sum.display(),
                t.display()
            );
            std::fs::rename(&t, file).map_err(|e| io_err(file, e))?;
            return Ok(b);
        }
    }
    Err(match bytes {
        Ok(b) => format!(
            "{}: content hash {} does not match {} ({want})",
            file.display(),
            hex(&b),
            sum.display()
        ),
        Err(e) => e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hotbed_hashed_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_written_pair_reads_back() {
        let d = dir("pair");
        let (f, s) = (d.join("bed.dat"), d.join("bed.dat.fnv64"));
        write(&f, &s, b"first").unwrap();
        write(&f, &s, b"second").unwrap();
        assert_eq!(read(&f, &s).unwrap(), b"second");
        // Only the pair is left.
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 2);
    }

    #[test]
    fn a_write_killed_between_its_renames_is_finished_by_the_reader() {
        let d = dir("killed");
        let (f, s) = (d.join("k.settling"), d.join("k.settling.fnv64"));
        write(&f, &s, b"old state").unwrap();
        // What a writer with pid 4000000 (above Linux's pid_max) leaves when it dies right after
        // renaming its sidecar: the new sidecar, the old state and the new state's tmp.
        let tmp = tmp_of(&f, 4_000_000);
        std::fs::write(&tmp, b"new state").unwrap();
        std::fs::write(&s, format!("{}\n", hex(b"new state"))).unwrap();
        assert_eq!(read(&f, &s).unwrap(), b"new state");
        assert_eq!(std::fs::read(&f).unwrap(), b"new state");
        assert!(!tmp.exists());
    }

    #[test]
    fn a_write_killed_before_its_renames_leaves_the_old_pair() {
        let d = dir("partial");
        let (f, s) = (d.join("b.dat"), d.join("b.dat.fnv64"));
        write(&f, &s, b"old").unwrap();
        let stale = [tmp_of(&f, 4_000_001), tmp_of(&s, 4_000_001)];
        std::fs::write(&stale[0], b"half a st").unwrap();
        std::fs::write(&stale[1], "0123").unwrap();
        assert_eq!(read(&f, &s).unwrap(), b"old");
        // The next write removes what the dead writer left.
        write(&f, &s, b"newer").unwrap();
        assert!(stale.iter().all(|p| !p.exists()));
        assert_eq!(read(&f, &s).unwrap(), b"newer");
    }

    #[test]
    fn a_mismatch_names_both_files_and_both_hashes() {
        let d = dir("mismatch");
        let (f, s) = (d.join("c.dat"), d.join("c.dat.fnv64"));
        write(&f, &s, b"state").unwrap();
        std::fs::write(&f, b"changed").unwrap();
        let e = read(&f, &s).unwrap_err();
        assert!(e.contains("c.dat:") && e.contains("c.dat.fnv64"), "{e}");
        assert!(
            e.contains(&hex(b"changed")) && e.contains(&hex(b"state")),
            "{e}"
        );
        let e = read(&d.join("none"), &s).unwrap_err();
        assert!(e.contains("none"), "{e}");
    }
}
