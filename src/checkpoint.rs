//! On-disk checkpoints of a coupled run, so a run killed at any moment loses at most one
//! checkpoint interval and resumes bit for bit.
//!
//! Layout: `<out>/checkpoints/step-<macro step, 12 digits>/` holding
//!
//! | file            | what |
//! |-----------------|------|
//! | `<unit>.state`  | the unit's fmi2SerializeFMUstate bytes (they carry their own checksum and GUID) |
//! | `master.state`  | the master's state ([`MasterState`], bincode) |
//! | `time.txt`      | the time of the checkpoint \[s\], for people and scripts |
//! | `manifest.json` | format, scene hash, macro step, time, and the size and FNV-1a 64 hash of every file above |
//!
//! A checkpoint is written into `step-....tmp`, every file fsynced, then renamed into place and
//! the folder fsynced: a reader sees a whole checkpoint or none. The newest [`KEEP`] are kept.
//! On resume every file is checked against the manifest and the scene before any unit is
//! touched; a damaged checkpoint is refused, naming the file and the check, and the previous
//! one is tried.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Checkpoints kept on disk.
pub const KEEP: usize = 2;
/// Version of the layout above.
pub const FORMAT: u32 = 1;
/// Name of the checkpoint folder inside a run's output folder.
pub const DIR: &str = "checkpoints";

/// The master's part of a checkpoint: what the coupling and the record need to go on exactly
/// as an uninterrupted run would.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MasterState {
    /// Macro steps completed.
    pub step: u64,
    /// Time \[s\] (step * h).
    pub time: f64,
    /// Per link: the value last set on the input, the one before it, and whether that exists
    /// (the extrapolating schemes read them).
    pub links: Vec<LinkState>,
    /// Snapshot frames recorded so far.
    pub frames: Vec<crate::record::Frame>,
    /// Coupling iterations of every macro step so far.
    pub coupling_iterations: Vec<u32>,
    /// Wall and CPU seconds spent stepping so far, over all invocations \[s\].
    pub wall_seconds: f64,
    pub cpu_seconds: f64,
    /// Invocations of `hotbed run` that contributed (1 for a run never resumed).
    pub invocations: u32,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkState {
    pub from_name: String,
    pub to_name: String,
    pub value: Vec<f64>,
    pub previous: Vec<f64>,
    pub has_previous: bool,
    pub has_value: bool,
}

#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    format: u32,
    scene: String,
    scene_hash: String,
    step: u64,
    time: f64,
    macro_step: f64,
    files: Vec<FileEntry>,
}

#[derive(Debug, Serialize, Deserialize)]
struct FileEntry {
    name: String,
    bytes: u64,
    fnv64: String,
}

/// A checkpoint read back and checked.
#[derive(Debug)]
pub struct Loaded {
    pub dir: PathBuf,
    pub master: MasterState,
    /// (unit name, serialized state).
    pub units: Vec<(String, Vec<u8>)>,
}

/// Hash of what a checkpoint must agree with: the scene as run, less its output folder and
/// checkpoint interval (neither changes a result).
pub fn scene_hash(scene: &crate::scene::Scene) -> String {
    let mut s = scene.clone();
    s.output.dir = String::new();
    s.output.checkpoint_interval = 0.0;
    let mut h = fmi2_shell::hash::Fnv128::default();
    h.write(s.to_toml().as_bytes());
    format!("{:032x}", h.finish())
}

fn io_err(f: &Path, e: std::io::Error) -> String {
    format!("{}: {e}", f.display())
}

fn write_synced(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let mut f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    f.write_all(bytes).map_err(|e| io_err(path, e))?;
    f.sync_all().map_err(|e| io_err(path, e))
}

fn sync_dir(dir: &Path) -> Result<(), String> {
    std::fs::File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(|e| io_err(dir, e))
}

fn step_name(step: u64) -> String {
    format!("step-{step:012}")
}

/// Write a checkpoint of `units` (name, serialized state) and `master` under `root`
/// (`<out>/checkpoints`), atomically; keep the newest [`KEEP`]. Returns its folder.
pub fn write(
    root: &Path,
    scene: &crate::scene::Scene,
    h: f64,
    units: &[(String, Vec<u8>)],
    master: &MasterState,
) -> Result<PathBuf, String> {
    std::fs::create_dir_all(root).map_err(|e| io_err(root, e))?;
    let name = step_name(master.step);
    let tmp = root.join(format!("{name}.tmp"));
    let _ = std::fs::remove_dir_all(&tmp);
    // A checkpoint that cannot be written whole (a full disk) leaves nothing behind.
    let dest = write_into(&tmp, root, &name, scene, h, units, master).inspect_err(|_| {
        let _ = std::fs::remove_dir_all(&tmp);
    })?;
    // Keep the newest KEEP; drop older ones and any half-written leftovers of a killed run.
    let mut all = list(root);
    all.sort();
    if all.len() > KEEP {
        for (_, d) in &all[..all.len() - KEEP] {
            let _ = std::fs::remove_dir_all(d);
        }
    }
    if let Ok(rd) = std::fs::read_dir(root) {
        for e in rd.flatten() {
            let p = e.path();
            if p != tmp && p.extension().is_some_and(|x| x == "tmp") {
                let _ = std::fs::remove_dir_all(&p);
            }
        }
    }
    Ok(dest)
}

/// The files of a checkpoint into `tmp`, synced, then `tmp` renamed to `root/name`.
fn write_into(
    tmp: &Path,
    root: &Path,
    name: &str,
    scene: &crate::scene::Scene,
    h: f64,
    units: &[(String, Vec<u8>)],
    master: &MasterState,
) -> Result<PathBuf, String> {
    std::fs::create_dir_all(tmp).map_err(|e| io_err(tmp, e))?;
    let master_bytes = bincode::serialize(master).map_err(|e| format!("master state: {e}"))?;
    let time_text = format!("{:e}\n", master.time);
    let mut files: Vec<(String, &[u8])> = units
        .iter()
        .map(|(n, b)| (format!("{n}.state"), b.as_slice()))
        .collect();
    files.push(("master.state".into(), &master_bytes));
    files.push(("time.txt".into(), time_text.as_bytes()));
    let mut entries = Vec::new();
    for (n, b) in &files {
        write_synced(&tmp.join(n), b)?;
        entries.push(FileEntry {
            name: n.clone(),
            bytes: b.len() as u64,
            fnv64: format!("{:016x}", fmi2_shell::hash::fnv1a64(b)),
        });
    }
    let manifest = Manifest {
        format: FORMAT,
        scene: scene.name.clone(),
        scene_hash: scene_hash(scene),
        step: master.step,
        time: master.time,
        macro_step: h,
        files: entries,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())?;
    write_synced(&tmp.join("manifest.json"), text.as_bytes())?;
    sync_dir(tmp)?;
    let dest = root.join(name);
    let _ = std::fs::remove_dir_all(&dest);
    std::fs::rename(tmp, &dest).map_err(|e| io_err(&dest, e))?;
    sync_dir(root)?;
    Ok(dest)
}

/// Complete checkpoints under `root`: (step, folder), any order.
pub fn list(root: &Path) -> Vec<(u64, PathBuf)> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(root) {
        for e in rd.flatten() {
            let p = e.path();
            let Some(n) = p.file_name().and_then(|n| n.to_str()) else {
                continue;
            };
            if let Some(step) = n.strip_prefix("step-").and_then(|s| s.parse::<u64>().ok()) {
                if p.is_dir() {
                    out.push((step, p));
                }
            }
        }
    }
    out
}

/// Read and check one checkpoint folder against the scene, the macro step `h`, the end time
/// and the unit names. Every refusal names the file and the check.
pub fn read(
    dir: &Path,
    scene: &crate::scene::Scene,
    h: f64,
    unit_names: &[&str],
) -> Result<Loaded, String> {
    let mpath = dir.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).map_err(|e| io_err(&mpath, e))?;
    let m: Manifest = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a checkpoint manifest: {e}", mpath.display()))?;
    if m.format != FORMAT {
        return Err(format!(
            "{}: format {} (this hotbed reads {FORMAT})",
            mpath.display(),
            m.format
        ));
    }
    let want = scene_hash(scene);
    if m.scene_hash != want {
        return Err(format!(
            "{}: written for another scene (`{}`, hash {}; this run is `{}`, hash {want}): \
             a resume must use the same scene and options",
            mpath.display(),
            m.scene,
            m.scene_hash,
            scene.name
        ));
    }
    if m.macro_step.to_bits() != h.to_bits() {
        return Err(format!(
            "{}: macro step {} s, this run's is {h} s",
            mpath.display(),
            m.macro_step
        ));
    }
    let mut bytes_of = std::collections::BTreeMap::new();
    for f in &m.files {
        if f.name.contains('/') || f.name.contains("..") {
            return Err(format!("{}: bad file name `{}`", mpath.display(), f.name));
        }
        let p = dir.join(&f.name);
        let b = std::fs::read(&p).map_err(|e| io_err(&p, e))?;
        if b.len() as u64 != f.bytes {
            return Err(format!(
                "{}: {} bytes, the manifest says {} (truncated or overwritten)",
                p.display(),
                b.len(),
                f.bytes
            ));
        }
        let got = format!("{:016x}", fmi2_shell::hash::fnv1a64(&b));
        if got != f.fnv64 {
            return Err(format!(
                "{}: content hash {got}, the manifest says {} (damaged)",
                p.display(),
                f.fnv64
            ));
        }
        bytes_of.insert(f.name.clone(), b);
    }
    let take = |n: &str| {
        bytes_of
            .get(n)
            .cloned()
            .ok_or_else(|| format!("{}: lists no `{n}`", mpath.display()))
    };
    // time.txt must agree with the manifest, the step count and the scene's end time.
    let tpath = dir.join("time.txt");
    let ttext = String::from_utf8(take("time.txt")?)
        .map_err(|_| format!("{}: not text", tpath.display()))?;
    let t: f64 = ttext
        .trim()
        .parse()
        .map_err(|_| format!("{}: `{}` is not a number", tpath.display(), ttext.trim()))?;
    let t_end = scene.time.t_end;
    // The last macro step may be shortened to end at t_end.
    let t_step = crate::record::checkpoint_time(m.step as usize, h, t_end);
    if !t.is_finite() || t < 0.0 || t > t_end * (1.0 + 1e-12) {
        return Err(format!(
            "{}: time {t} s is outside the run [0, {t_end}] s",
            tpath.display()
        ));
    }
    // (JSON numbers need not round-trip to the last bit: the manifest's time is compared to
    // 1e-12; time.txt and master.state are exact.)
    if (t - t_step).abs() > 1e-9 * h.max(t_step) || (t - m.time).abs() > 1e-12 * t.abs().max(h) {
        return Err(format!(
            "{}: time {t} s does not match step {} x {h} s = {t_step} s in the manifest",
            tpath.display(),
            m.step
        ));
    }
    let master: MasterState = bincode::deserialize(&take("master.state")?)
        .map_err(|e| format!("{}: {e}", dir.join("master.state").display()))?;
    if master.step != m.step || master.time.to_bits() != t.to_bits() {
        return Err(format!(
            "{}: step {} at {} s, the manifest says step {} and time.txt {t} s",
            dir.join("master.state").display(),
            master.step,
            master.time,
            m.step,
        ));
    }
    let mut units = Vec::new();
    for n in unit_names {
        units.push((n.to_string(), take(&format!("{n}.state"))?));
    }
    Ok(Loaded {
        dir: dir.to_path_buf(),
        master,
        units,
    })
}

/// The newest checkpoint under `root` that passes [`read`], and the refusals of any newer
/// ones (each naming its file and why).
pub fn newest_valid(
    root: &Path,
    scene: &crate::scene::Scene,
    h: f64,
    unit_names: &[&str],
) -> (Option<Loaded>, Vec<String>) {
    let mut all = list(root);
    all.sort();
    let mut refused = Vec::new();
    for (_, d) in all.iter().rev() {
        match read(d, scene, h, unit_names) {
            Ok(l) => return (Some(l), refused),
            Err(e) => refused.push(e),
        }
    }
    (None, refused)
}

/// Every unit's serialized FMU state with its name, for [`write`].
pub fn unit_states(
    sys: &mut crate::master::coupling::System,
) -> Result<Vec<(String, Vec<u8>)>, crate::master::FmuError> {
    sys.units
        .iter_mut()
        .map(|u| u.serialize().map(|b| (u.name().to_string(), b)))
        .collect()
}

/// Put a checkpoint read by [`read`] back into `sys`: each unit's state (in unit order; entries
/// past the units, such as a caller's own extra state, are left to the caller) and the links'
/// buffers. Errors name the file.
pub fn restore(sys: &mut crate::master::coupling::System, l: &Loaded) -> Result<(), String> {
    for (u, (name, bytes)) in sys.units.iter_mut().zip(&l.units) {
        u.deserialize(bytes)
            .map_err(|e| format!("{}: {e}", l.dir.join(format!("{name}.state")).display()))?;
    }
    restore_links(&mut sys.links, &l.master.links)
        .map_err(|e| format!("{}: {e}", l.dir.join("master.state").display()))
}

/// The links' state, for [`MasterState::links`].
pub fn link_states(c: &crate::master::coupling::Connections) -> Vec<LinkState> {
    c.links
        .iter()
        .map(|l| LinkState {
            from_name: l.from_name.clone(),
            to_name: l.to_name.clone(),
            value: l.value.clone(),
            previous: l.previous.clone(),
            has_previous: l.has_previous,
            has_value: l.has_value,
        })
        .collect()
}

/// Put saved link states back (same links, same order, same lengths, or an error).
pub fn restore_links(
    c: &mut crate::master::coupling::Connections,
    s: &[LinkState],
) -> Result<(), String> {
    if s.len() != c.links.len() {
        return Err(format!(
            "{} links saved, the system has {}",
            s.len(),
            c.links.len()
        ));
    }
    for (l, st) in c.links.iter_mut().zip(s) {
        if l.from_name != st.from_name
            || l.to_name != st.to_name
            || l.value.len() != st.value.len()
            || l.previous.len() != st.previous.len()
        {
            return Err(format!(
                "saved link {} -> {} ({} values) does not match {} -> {} ({} values)",
                st.from_name,
                st.to_name,
                st.value.len(),
                l.from_name,
                l.to_name,
                l.value.len()
            ));
        }
        l.value.clone_from(&st.value);
        l.previous.clone_from(&st.previous);
        l.has_previous = st.has_previous;
        l.has_value = st.has_value;
    }
    Ok(())
}
