//! Files written whole or not at all: a temporary name beside the target, then a rename.

use std::path::Path;

/// Write `bytes` to `path` so that a reader never sees half a file: into a temporary file
/// beside it (`.<name>.<pid>.tmp`), synced, then renamed over `path`; on any error the
/// temporary file is removed and `path` is left as it was. Errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let tmp = temp_beside(path, "tmp");
    let r = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|_| std::fs::rename(&tmp, path));
    r.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: {e}", path.display())
    })
}

/// A temporary name beside `path` for this process: `.<name>.<pid>.<ext>`.
pub fn temp_beside(path: &Path, ext: &str) -> std::path::PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.{ext}", std::process::id()))
}
