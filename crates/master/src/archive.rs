//! Safe extraction of a `.fmu` (a zip archive).
//!
//! Rejected, with the archive and the entry named: absolute paths, `..` components, symbolic
//! links, entries larger than [`MAX_ENTRY_BYTES`] and archives larger than [`MAX_TOTAL_BYTES`]
//! once unpacked (a zip bomb is caught while reading, not trusted from the header).

use std::fs;
use std::io::{self, Read};
use std::path::{Component, Path, PathBuf};

/// Largest single entry we unpack \[bytes\].
pub const MAX_ENTRY_BYTES: u64 = 2 << 30;
/// Largest total we unpack \[bytes\].
pub const MAX_TOTAL_BYTES: u64 = 4 << 30;

#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    #[error("{file}: {source}")]
    Io { file: String, source: io::Error },
    #[error("{file}: not a valid FMU (zip) archive: {why}")]
    Zip { file: String, why: String },
    #[error("{file}: entry `{entry}` rejected: {why}")]
    Entry {
        file: String,
        entry: String,
        why: String,
    },
}

/// Unpack limits \[bytes\].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest single entry.
    pub entry: u64,
    /// Largest total, enforced while streaming: never more than `total + 1` bytes are written.
    pub total: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            entry: MAX_ENTRY_BYTES,
            total: MAX_TOTAL_BYTES,
        }
    }
}

/// Unpack `fmu` into `dest` (created if needed); returns `dest`.
pub fn extract(fmu: &Path, dest: &Path) -> Result<PathBuf, ArchiveError> {
    extract_with_limits(fmu, dest, Limits::default())
}

/// [`extract`] with explicit limits.
pub fn extract_with_limits(
    fmu: &Path,
    dest: &Path,
    limits: Limits,
) -> Result<PathBuf, ArchiveError> {
    let file = fmu.display().to_string();
    let io_err = |source| ArchiveError::Io {
        file: file.clone(),
        source,
    };
    let f = fs::File::open(fmu).map_err(io_err)?;
    let mut zip = zip::ZipArchive::new(f).map_err(|e| ArchiveError::Zip {
        file: file.clone(),
        why: e.to_string(),
    })?;
    fs::create_dir_all(dest).map_err(io_err)?;
    let mut total = 0u64;
    for n in 0..zip.len() {
        let mut entry = zip.by_index(n).map_err(|e| ArchiveError::Zip {
            file: file.clone(),
            why: e.to_string(),
        })?;
        let name = entry.name().to_string();
        let reject = |why: &str| ArchiveError::Entry {
            file: file.clone(),
            entry: name.clone(),
            why: why.to_string(),
        };
        let rel = safe_relative(&name).ok_or_else(|| reject("absolute path or `..`"))?;
        if entry.is_symlink() {
            return Err(reject("symbolic links are not allowed"));
        }
        if entry.size() > limits.entry {
            return Err(reject(&format!(
                "declares {} bytes, more than the limit {}",
                entry.size(),
                limits.entry
            )));
        }
        let out = dest.join(&rel);
        if entry.is_dir() {
            fs::create_dir_all(&out).map_err(io_err)?;
            continue;
        }
        if let Some(parent) = out.parent() {
            fs::create_dir_all(parent).map_err(io_err)?;
        }
        let mut w = fs::File::create(&out).map_err(io_err)?;
        // Copy at most what both limits leave + 1 byte: the header's size is not trusted, and
        // the total is enforced while streaming, not after the entry.
        let room = limits.entry.min(limits.total.saturating_sub(total));
        let copied = io::copy(&mut (&mut entry).take(room + 1), &mut w).map_err(io_err)?;
        if copied > limits.entry {
            return Err(reject(&format!(
                "unpacks to more than the entry limit of {} bytes",
                limits.entry
            )));
        }
        total += copied;
        if total > limits.total {
            return Err(reject(&format!(
                "the archive unpacks to more than the total limit of {} bytes",
                limits.total
            )));
        }
    }
    Ok(dest.to_path_buf())
}

/// `name` as a relative path with only normal components, or None.
pub fn safe_relative(name: &str) -> Option<PathBuf> {
    if name.starts_with('/') || name.starts_with('\\') || name.contains('\0') {
        return None;
    }
    let p = Path::new(name);
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::Normal(s) => out.push(s),
            Component::CurDir => {}
            _ => return None,
        }
    }
    (!out.as_os_str().is_empty()).then_some(out)
}

/// Write a `.fmu`: `files` are (path inside the archive, bytes). Deflate-compressed.
pub fn write_fmu(path: &Path, files: &[(String, Vec<u8>)]) -> Result<(), ArchiveError> {
    let file = path.display().to_string();
    let io_err = |source| ArchiveError::Io {
        file: file.clone(),
        source,
    };
    let zip_err = |e: zip::result::ZipError| ArchiveError::Zip {
        file: file.clone(),
        why: e.to_string(),
    };
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(io_err)?;
    }
    // Written under a temporary name and renamed: a failed write leaves no half archive.
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        path.file_name().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    let write = || -> Result<(), ArchiveError> {
        let f = fs::File::create(&tmp).map_err(io_err)?;
        let mut zip = zip::ZipWriter::new(f);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        for (name, bytes) in files {
            zip.start_file(name.as_str(), opts).map_err(zip_err)?;
            io::Write::write_all(&mut zip, bytes).map_err(io_err)?;
        }
        zip.finish().map_err(zip_err)?.sync_all().map_err(io_err)?;
        fs::rename(&tmp, path).map_err(io_err)
    };
    write().inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn rejects_unsafe_names() {
        assert!(safe_relative("/etc/passwd").is_none());
        assert!(safe_relative("a/../../b").is_none());
        assert!(safe_relative("..").is_none());
        assert_eq!(
            safe_relative("binaries/linux64/x.so").unwrap(),
            PathBuf::from("binaries/linux64/x.so")
        );
    }
}
