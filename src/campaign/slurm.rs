//! `hotbed campaign ... --slurm`: the campaign as SLURM jobs, written into
//! `<campaign>/slurm/` and run by nothing until `submit.sh` is run.
//!
//! * `prepare-<bed>.sbatch`, one per distinct prepared bed (a `fill` bed: settled and, where the
//!   scene pre-fluidises, fluidised): `hotbed campaign DIR --task K --bed-only` with K the first
//!   run on that bed; it fills the bed cache, so the runs on it find their bed made.
//! * `runs.sbatch`, a job array with one task per run: task K is `hotbed campaign DIR --task K`,
//!   which skips a finished run, resumes one with a checkpoint from its newest checkpoint (a
//!   requeued, preempted or timed-out task goes on bit for bit) and starts the others fresh.
//! * `submit.sh` submits the prepare jobs, then the array with `--dependency=afterok:` on all of
//!   them (job ids from `sbatch --parsable`); run again, finished runs are skipped.
//!
//! Every path in them is absolute; the bed cache the writer sees (`HOTBED_CACHE_DIR`, see
//! [`crate::export::bed_cache_dir`]) is exported to every job, so jobs and writer share it.

use super::{check_names, plan, scene_of, CampaignOptions, CampaignRun};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The folder of the SLURM files inside the campaign folder.
pub const DIR: &str = "slurm";

/// Largest `--cpus-per-task`.
pub const MAX_CPUS: u32 = 4096;

/// The job options given with `--slurm`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// SLURM's time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or `D-HH:MM:SS`.
    pub time: Option<String>,
    pub cpus_per_task: Option<u32>,
}

/// The SLURM options from the command line: None without `--slurm`; an error, naming the flag
/// and value, for a value SLURM would refuse or a job option given without `--slurm`.
pub fn options(
    slurm: bool,
    partition: Option<String>,
    time: Option<String>,
    cpus_per_task: Option<u32>,
) -> Result<Option<SlurmOptions>, String> {
    if !slurm {
        for (flag, given) in [
            ("--partition", partition.is_some()),
            ("--time", time.is_some()),
            ("--cpus-per-task", cpus_per_task.is_some()),
        ] {
            if given {
                return Err(format!(
                    "campaign: {flag} is a SLURM job option: give it with --slurm"
                ));
            }
        }
        return Ok(None);
    }
    if let Some(p) = &partition {
        check_partition(p)?;
    }
    if let Some(t) = &time {
        check_time(t)?;
    }
    if let Some(c) = cpus_per_task {
        if c == 0 || c > MAX_CPUS {
            return Err(format!(
                "campaign --cpus-per-task {c}: give 1 to {MAX_CPUS} CPUs per run"
            ));
        }
    }
    Ok(Some(SlurmOptions {
        partition,
        time,
        cpus_per_task,
    }))
}

fn quote_200(s: &str) -> String {
    format!("{:?}", s.chars().take(200).collect::<String>())
}

/// A partition name, or several separated by commas (SLURM takes the first that can run the job).
pub fn check_partition(p: &str) -> Result<(), String> {
    let bad = p.is_empty()
        || p.len() > 256
        || p.split(',').any(|n| {
            n.is_empty()
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        });
    if bad {
        return Err(format!(
            "campaign --partition {}: a partition name is letters, digits, `_`, `-` and `.` \
             (several separated by commas), at most 256 characters",
            quote_200(p)
        ));
    }
    Ok(())
}

/// A SLURM time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or `D-HH:MM:SS`, each field
/// at most 4 digits; minutes and seconds below 60 where hours are given.
pub fn check_time(t: &str) -> Result<(), String> {
    let err = |why: &str| {
        Err(format!(
            "campaign --time {}: {why} (SLURM's forms: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, \
             D-HH:MM:SS; e.g. 24:00:00 or 2-00:00:00)",
            quote_200(t)
        ))
    };
    if t.is_empty() || t.len() > 32 {
        return err("not a time limit");
    }
    let field = |s: &str| !s.is_empty() && s.len() <= 4 && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !field(d)) {
        return err("the days before `-` are not a number");
    }
    let parts: Vec<&str> = rest.split(':').collect();
    if parts.len() > 3 || !parts.iter().all(|p| field(p)) {
        return err("not numbers separated by `:`");
    }
    let n: Vec<u32> = parts.iter().map(|p| p.parse().unwrap_or(0)).collect();
    // Which fields are bounded by 60: with days, (HH[, MM[, SS]]); without, MM, MM:SS, HH:MM:SS.
    let bounded: &[usize] = match (days.is_some(), n.len()) {
        (true, 1) => &[],
        (true, 2) => &[1],
        (true, _) => &[1, 2],
        (false, 1) => &[],
        (false, 2) => &[1],
        (false, _) => &[1, 2],
    };
    if bounded.iter().any(|&i| n[i] >= 60) {
        return err("minutes and seconds after a `:` are below 60");
    }
    if n.iter().all(|&x| x == 0) && days.is_none_or(|d| d.bytes().all(|b| b == b'0')) {
        return err("a time limit of zero");
    }
    Ok(())
}

/// `p` as it may stand in an `#SBATCH` line and unquoted in the scripts: absolute, and no
/// whitespace, quote, `%`, `$`, `\`, backtick or control character. An error names the
/// character and what the path is.
fn plain_path(p: &Path, what: &str) -> Result<String, String> {
    let s = p.to_str().ok_or_else(|| {
        format!(
            "{what} {}: not UTF-8; a SLURM job file needs a plain path",
            p.display()
        )
    })?;
    if !p.is_absolute() {
        return Err(format!("{what} {s}: not absolute"));
    }
    if let Some(c) = s.chars().find(|c| {
        c.is_whitespace()
            || c.is_control()
            || matches!(
                c,
                '\'' | '"' | '%' | '$' | '\\' | '`' | '#' | ';' | '&' | '|'
            )
    }) {
        return Err(format!(
            "{what} {}: holds {c:?}, which the SLURM job files cannot carry unquoted (`#SBATCH` \
             lines do not quote; `%` is a file-name pattern there): use a folder whose path is \
             letters, digits and `/._-+,=:@`",
            quote_200(s)
        ));
    }
    Ok(s.to_string())
}

/// One bed to prepare: its label (the file name's part), the 1-based runs whose beds it makes
/// one after another (the settled bed, then each distinct pre-fluidised bed made from it: a
/// settled bed is made by one job only) and every run on it.
#[derive(Clone, Debug, PartialEq)]
pub struct BedJob {
    pub label: String,
    pub tasks: Vec<usize>,
    pub runs: Vec<String>,
}

/// The distinct prepared beds of `runs` (those the bed cache holds: `fill` beds), grouped by
/// their settled bed, in the order of their first run; labelled `d<diameter in mm>`, with `-2`,
/// `-3`, ... for further settled beds of the same size (another fill height or seed).
pub fn beds(runs: &[CampaignRun], opts: &CampaignOptions) -> Vec<BedJob> {
    // (settled key, prepared keys made) per job.
    let mut keys: Vec<(String, Vec<Option<String>>)> = Vec::new();
    let mut jobs: Vec<BedJob> = Vec::new();
    let mut per_size: std::collections::BTreeMap<String, usize> = Default::default();
    for (k, r) in runs.iter().enumerate() {
        let scene = scene_of(r, opts);
        if !matches!(scene.particles.bed, crate::scene::Bed::Fill { .. }) {
            continue;
        }
        let settled = crate::export::bed_key(&scene);
        let prepared = scene
            .preparation
            .as_ref()
            .filter(|p| p.fluidize)
            .map(|p| crate::prepare::prepared_key(&scene, p));
        if let Some(i) = keys.iter().position(|x| x.0 == settled) {
            jobs[i].runs.push(r.name.clone());
            if !keys[i].1.contains(&prepared) {
                keys[i].1.push(prepared);
                jobs[i].tasks.push(k + 1);
            }
            continue;
        }
        let size = format!("d{}", scene.particles.diameter * 1e3)
            .replace('.', "p")
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(24)
            .collect::<String>();
        let n = per_size.entry(size.clone()).or_insert(0);
        *n += 1;
        let label = if *n == 1 { size } else { format!("{size}-{n}") };
        keys.push((settled, vec![prepared]));
        jobs.push(BedJob {
            label,
            tasks: vec![k + 1],
            runs: vec![r.name.clone()],
        });
    }
    jobs
}

/// A name for the jobs from the campaign folder's name.
fn job_base(out: &Path) -> String {
    let n: String = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        .take(40)
        .collect();
    if n.is_empty() {
        "hotbed".into()
    } else {
        format!("hotbed-{n}")
    }
}

/// The `#SBATCH` lines every job shares.
fn common_directives(s: &SlurmOptions, text: &mut String) {
    if let Some(p) = &s.partition {
        let _ = writeln!(text, "#SBATCH --partition={p}");
    }
    if let Some(t) = &s.time {
        let _ = writeln!(text, "#SBATCH --time={t}");
    }
    let _ = writeln!(text, "#SBATCH --ntasks=1");
    if let Some(c) = s.cpus_per_task {
        let _ = writeln!(text, "#SBATCH --cpus-per-task={c}");
    }
    // A preempted job goes back into the queue (and resumes from its checkpoint); its log is
    // appended to, not overwritten.
    let _ = writeln!(text, "#SBATCH --requeue");
    let _ = writeln!(text, "#SBATCH --open-mode=append");
}

/// What every job's shell sets before hotbed runs.
fn environment(cache: &str, lib: Option<&str>, text: &mut String) {
    text.push_str("set -euo pipefail\n");
    let _ = writeln!(
        text,
        "# The bed cache the campaign was written with: every job prepares into and reads from it."
    );
    let _ = writeln!(text, "export HOTBED_CACHE_DIR={cache}");
    if let Some(l) = lib {
        let _ = writeln!(text, "export HOTBED_LIB_DIR={l}");
    }
    text.push_str(
        "# The DEM's threads: the CPUs SLURM gave the task (the bits do not depend on the count).\n\
         export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n",
    );
}

/// Write the SLURM files of the campaign (and its plan) into `opts.out`; returns the files
/// written, `submit.sh` last. Runs nothing.
pub fn write(
    runs: &[CampaignRun],
    opts: &CampaignOptions,
    s: &SlurmOptions,
) -> Result<Vec<PathBuf>, String> {
    check_names(runs)?;
    if runs.is_empty() {
        return Err("campaign --slurm: the campaign has no runs".into());
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    let out =
        std::fs::canonicalize(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    let opts = CampaignOptions {
        out: out.clone(),
        ..opts.clone()
    };
    // Not while a campaign runs in this folder (its plan would change under it).
    let _lock = crate::outdir::lock_out(&out)?;
    let dir_s = plain_path(&out, "campaign folder")?;
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .map_err(|e| format!("campaign --slurm: the hotbed executable's path: {e}"))?;
    let exe_s = plain_path(&exe, "hotbed executable")?;
    let cache = std::path::absolute(crate::export::bed_cache_dir())
        .map_err(|e| format!("campaign --slurm: the bed cache folder: {e}"))?;
    let cache_s = plain_path(&cache, "bed cache folder (HOTBED_CACHE_DIR)")?;
    let lib = match std::env::var_os("HOTBED_LIB_DIR") {
        Some(l) => Some(plain_path(
            &std::path::absolute(PathBuf::from(l)).map_err(|e| format!("HOTBED_LIB_DIR: {e}"))?,
            "HOTBED_LIB_DIR",
        )?),
        None => None,
    };
    if !opts.in_process {
        crate::export::check_unit_libraries().map_err(|e| e.to_string())?;
    }
    let mut written = plan::write(runs, &opts)?;
    let sdir = out.join(DIR);
    let logs = sdir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    let sdir_s = format!("{dir_s}/{DIR}");
    let base = job_base(&out);
    // The options every task passes on (the plan's scenes already hold --t-end).
    let mut pass = String::new();
    if opts.in_process {
        pass.push_str(" --in-process");
    }
    if let Some(c) = opts.checkpoint_interval {
        let _ = write!(pass, " --checkpoint-interval {c}");
    }
    let header = |text: &mut String, what: &str| {
        let _ = writeln!(
            text,
            "#!/bin/bash\n# {what}\n# Written by `hotbed campaign --slurm` (hotbed {}); submit \
             with {sdir_s}/submit.sh.",
            env!("CARGO_PKG_VERSION")
        );
    };
    let beds = beds(runs, &opts);
    let mut prepare_files = Vec::new();
    for b in &beds {
        let mut t = String::new();
        header(
            &mut t,
            &format!(
                "Prepares bed `{}` into the bed cache for {} run(s): {}.",
                b.label,
                b.runs.len(),
                b.runs.join(", ")
            ),
        );
        let _ = writeln!(t, "#SBATCH --job-name={base}-prepare-{}", b.label);
        let _ = writeln!(t, "#SBATCH --chdir={dir_s}");
        let _ = writeln!(t, "#SBATCH --output={sdir_s}/logs/prepare-{}.out", b.label);
        common_directives(s, &mut t);
        environment(&cache_s, lib.as_deref(), &mut t);
        t.push_str(
            "# Each line makes the bed of one run (a bed already in the cache is left as it is);\n\
             # a requeued job goes on from the bed's stage checkpoint.\n",
        );
        for &k in &b.tasks {
            let _ = writeln!(
                t,
                "{exe_s} campaign {dir_s} --task {k} --bed-only{pass}   # {}",
                runs[k - 1].name
            );
        }
        let f = sdir.join(format!("prepare-{}.sbatch", b.label));
        plan::write_atomic(&f, t.as_bytes())?;
        prepare_files.push(f.clone());
        written.push(f);
    }
    let mut t = String::new();
    header(
        &mut t,
        &format!(
            "The campaign's {} runs, one array task each: task K runs run K.",
            runs.len()
        ),
    );
    let _ = writeln!(t, "#SBATCH --job-name={base}-runs");
    let _ = writeln!(t, "#SBATCH --array=1-{}", runs.len());
    let _ = writeln!(t, "#SBATCH --chdir={dir_s}");
    let _ = writeln!(t, "#SBATCH --output={sdir_s}/logs/run-%a.out");
    common_directives(s, &mut t);
    let _ = writeln!(t, "# Tasks (run folders under {dir_s}):");
    for (k, r) in runs.iter().enumerate() {
        let _ = writeln!(t, "#   {} {}", k + 1, r.name);
    }
    environment(&cache_s, lib.as_deref(), &mut t);
    t.push_str(
        "# A finished run is skipped; one with a checkpoint resumes from its newest (bit for bit);\n\
         # any other starts fresh.\n",
    );
    let _ = writeln!(
        t,
        "exec {exe_s} campaign {dir_s} --task \"$SLURM_ARRAY_TASK_ID\"{pass}"
    );
    let runs_file = sdir.join("runs.sbatch");
    plan::write_atomic(&runs_file, t.as_bytes())?;
    written.push(runs_file.clone());
    // submit.sh
    let mut t = String::new();
    header(
        &mut t,
        "Submits the bed preparations, then the runs' array after all of them succeeded.",
    );
    t.push_str(
        "set -euo pipefail\n\
         # sbatch --parsable prints `<job id>` or `<job id>;<cluster>`.\n\
         submit() {\n  \
           local out id\n  \
           out=$(sbatch --parsable \"$@\")\n  \
           id=${out%%;*}\n  \
           case $id in\n    \
             ''|*[!0-9]*) echo \"submit.sh: sbatch $*: no job id in its output: $out\" >&2; exit 1 ;;\n  \
           esac\n  \
           echo \"$id\"\n\
         }\n\
         deps=\"\"\n",
    );
    for (b, f) in beds.iter().zip(&prepare_files) {
        let _ = writeln!(t, "id=$(submit {})", f.display());
        let _ = writeln!(
            t,
            "echo \"bed {}: job $id ({} run(s))\"\ndeps=\"$deps:$id\"",
            b.label,
            b.runs.len()
        );
    }
    let _ = writeln!(
        t,
        "if [ -n \"$deps\" ]; then\n  \
           id=$(submit --dependency=afterok$deps --kill-on-invalid-dep=yes {rf})\n\
         else\n  \
           id=$(submit {rf})\n\
         fi\n\
         echo \"runs: job array $id ({n} tasks); logs in {sdir_s}/logs; \
         where they stand: {exe_s} campaign {dir_s} --status\"",
        rf = runs_file.display(),
        n = runs.len()
    );
    let submit = sdir.join("submit.sh");
    plan::write_atomic(&submit, t.as_bytes())?;
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&submit, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| format!("{}: {e}", submit.display()))?;
    }
    written.push(submit);
    Ok(written)
}
