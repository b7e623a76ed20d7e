//! Output folders: one run or campaign at a time per folder (a flock that names its holder),
//! and the ages and dates their messages quote.

use std::path::Path;

/// The file in an output folder that [`lock_out`] locks.
pub const LOCK_FILE: &str = "hotbed.lock";

/// An exclusive lock (flock) on an output folder's [`LOCK_FILE`], held while this lives (and
/// released by the kernel however the process ends). The file keeps the holder's pid, command
/// and start time for whoever is refused.
#[derive(Debug)]
pub struct OutLock {
    _file: Option<std::fs::File>,
}

/// Lock `dir` for one run or campaign; refused, naming the holder, while another holds it.
/// On a filesystem without flock the run goes on unlocked, with a warning.
pub fn lock_out(dir: &Path) -> Result<OutLock, String> {
    use std::io::{Read, Seek, Write};
    use std::os::fd::AsRawFd;
    let path = dir.join(LOCK_FILE);
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io)?;
    // SAFETY: flock on a descriptor this function owns.
    if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() != Some(libc::EWOULDBLOCK) {
            eprintln!(
                "hotbed: warning: cannot lock {}: {e}; going on without the lock (do not start \
                 a second run into this folder)",
                path.display()
            );
            return Ok(OutLock { _file: None });
        }
        let mut text = String::new();
        let _ = (&mut f).take(2048).read_to_string(&mut text);
        let field = |k: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(k).map(|v| v.trim().to_string()))
                .map(|v| printable(&v, 300))
        };
        let holder = match (field("pid "), field("command "), field("started ")) {
            (Some(p), c, s) => format!(
                "pid {p}, `{}`, started {}",
                c.unwrap_or_default(),
                s.unwrap_or_else(|| "(unknown)".into())
            ),
            _ => "a process that has not written its details yet".into(),
        };
        return Err(format!(
            "{} is in use by another hotbed run or campaign ({holder}; lock {}): one at a time \
             per output folder; wait for it to end, or give another --out",
            dir.display(),
            path.display()
        ));
    }
    let cmd: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let text = format!(
        "pid {}\ncommand {}\nstarted {}\n",
        std::process::id(),
        printable(&cmd.join(" "), 1000),
        utc(started)
    );
    // The details are for whoever is refused; the lock holds without them (a full disk).
    if let Err(e) = f
        .set_len(0)
        .and_then(|_| f.seek(std::io::SeekFrom::Start(0)))
        .and_then(|_| f.write_all(text.as_bytes()))
        .and_then(|_| f.flush())
    {
        eprintln!("hotbed: warning: {}: {e}", path.display());
    }
    Ok(OutLock { _file: Some(f) })
}

/// `s` with control characters replaced and cut to at most `max` bytes (for messages).
fn printable(s: &str, max: usize) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if out.len() + c.len_utf8() > max {
            out.push_str("...");
            break;
        }
        out.push(if c.is_control() { '?' } else { c });
    }
    out
}

/// Seconds since 1970 as `YYYY-MM-DD hh:mm:ss UTC`.
pub fn utc(secs: u64) -> String {
    let days = (secs / 86400) as i64;
    let rem = secs % 86400;
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// How long ago `p` was last written, as H:MM:SS (0:00:00 if that cannot be told).
pub fn age(p: &Path) -> String {
    let secs = std::fs::metadata(p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .map_or(0.0, |d| d.as_secs_f64());
    crate::units::hms(secs)
}
