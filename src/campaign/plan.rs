//! A campaign's plan on disk: `<campaign>/plan/plan.json` lists its runs in order and
//! `<campaign>/plan/scenes/<run>.toml` holds each run's scene as it runs (`--t-end` applied).
//! Written by every `hotbed campaign` and by `--slurm`; with it the campaign folder alone says
//! what the campaign is, so `hotbed campaign DIR --status`, `--task N` (one run, as a SLURM
//! array task does) and `hotbed campaign DIR` (the rest, one after another) need no other
//! argument. A scene is written only if it reads back to the same TOML, which is what the
//! units are made from, so a run from the plan is the run the campaign would have made.

use super::{check_names, scene_of, CampaignOptions, CampaignRun};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The plan's folder inside the campaign folder.
pub const DIR: &str = "plan";
/// The list of runs inside [`DIR`].
pub const FILE: &str = "plan.json";
/// Largest plan.json read back \[bytes\] (a million runs' names fit).
const MAX_PLAN_BYTES: u64 = 64 << 20;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanRun {
    pub name: String,
    /// The scene file, relative to the campaign folder.
    pub scene: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The hotbed version that wrote it.
    pub written_by: String,
    pub runs: Vec<PlanRun>,
}

/// Whether `what` is a campaign folder: one that holds `plan/plan.json`.
pub fn is_campaign(what: &str) -> bool {
    !what.is_empty() && Path::new(what).join(DIR).join(FILE).is_file()
}

/// The scene file of run `name` inside the campaign folder `out`.
pub fn scene_file(out: &Path, name: &str) -> PathBuf {
    out.join(DIR).join("scenes").join(format!("{name}.toml"))
}

/// Write the plan of `runs` into `opts.out` (each scene with the options applied); returns
/// the files written. Refused, naming the run, if a scene would not read back the same.
pub fn write(runs: &[CampaignRun], opts: &CampaignOptions) -> Result<Vec<PathBuf>, String> {
    check_names(runs)?;
    let scenes_dir = opts.out.join(DIR).join("scenes");
    std::fs::create_dir_all(&scenes_dir).map_err(|e| format!("{}: {e}", scenes_dir.display()))?;
    let mut written = Vec::new();
    let mut list = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let scene = scene_of(r, opts);
        let text = scene.to_toml();
        let file = scene_file(&opts.out, &r.name);
        write_atomic(&file, text.as_bytes())?;
        let back = Scene::load(&file).map_err(|e| {
            format!(
                "campaign run {} of {} ({}): its scene as written to {} does not read back: {e}",
                k + 1,
                runs.len(),
                r.name,
                file.display()
            )
        })?;
        if back.to_toml() != text || back.name != r.name {
            return Err(format!(
                "campaign run {} of {} ({}): its scene as written to {} reads back different \
                 (a run from the plan would not be the campaign's run)",
                k + 1,
                runs.len(),
                r.name,
                file.display()
            ));
        }
        list.push(PlanRun {
            name: r.name.clone(),
            scene: format!("{DIR}/scenes/{}.toml", r.name),
        });
        written.push(file);
    }
    let plan = Plan {
        written_by: format!("hotbed {}", env!("CARGO_PKG_VERSION")),
        runs: list,
    };
    let file = opts.out.join(DIR).join(FILE);
    let text = serde_json::to_string_pretty(&plan).map_err(|e| e.to_string())?;
    write_atomic(&file, text.as_bytes())?;
    written.push(file);
    Ok(written)
}

/// The runs of the campaign folder `dir` (from its plan) and the folder itself, absolute.
pub fn load(dir: &str) -> Result<(Vec<CampaignRun>, PathBuf), String> {
    use std::io::Read;
    let out = std::path::absolute(dir).map_err(|e| format!("{dir}: {e}"))?;
    let file = out.join(DIR).join(FILE);
    let mut text = String::new();
    std::fs::File::open(&file)
        .and_then(|f| f.take(MAX_PLAN_BYTES + 1).read_to_string(&mut text))
        .map_err(|e| format!("{}: {e}", file.display()))?;
    if text.len() as u64 > MAX_PLAN_BYTES {
        return Err(format!(
            "{}: larger than {MAX_PLAN_BYTES} bytes: not a plan hotbed wrote",
            file.display()
        ));
    }
    let plan: Plan = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}: {e} (not a plan this hotbed reads; write it again with `hotbed campaign ...`)",
            file.display()
        )
    })?;
    let mut runs = Vec::with_capacity(plan.runs.len());
    for (k, p) in plan.runs.iter().enumerate() {
        let expected = format!("{DIR}/scenes/{}.toml", p.name);
        if p.scene != expected {
            return Err(format!(
                "{}: run {} ({:?}): its scene is {:?}, not {expected:?}",
                file.display(),
                k + 1,
                p.name.chars().take(200).collect::<String>(),
                p.scene.chars().take(200).collect::<String>()
            ));
        }
        let path = scene_file(&out, &p.name);
        let scene = Scene::load(&path).map_err(|e| e.to_string())?;
        if scene.name != p.name {
            return Err(format!(
                "{}: its scene is named `{}`, but the plan's run {} is `{}`",
                path.display(),
                scene.name,
                k + 1,
                p.name
            ));
        }
        runs.push(CampaignRun {
            name: p.name.clone(),
            scene,
        });
    }
    check_names(&runs).map_err(|e| format!("{}: {e}", file.display()))?;
    if runs.is_empty() {
        return Err(format!("{}: the plan lists no runs", file.display()));
    }
    Ok((runs, out))
}

/// Write `bytes` to `file` through a temporary file beside it and a rename.
pub(crate) fn write_atomic(file: &Path, bytes: &[u8]) -> Result<(), String> {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = file.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, file))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            format!("{}: {e}", file.display())
        })
}
