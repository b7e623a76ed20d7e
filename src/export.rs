//! `hotbed export`: write a scene's two FMUs.
//!
//! Each `<modelIdentifier>.fmu` holds `modelDescription.xml` (generated from the unit's own
//! variable table, so XML and value references cannot drift), `binaries/linux64/<id>.so` (the
//! cdylib built by `cargo build --release --workspace`) and `resources/` with `scene.toml` (and,
//! for the DEM unit, the settled bed, so every instance starts from the same packed bed) and,
//! from [`export_scene`], `start_inputs.bin`: the coupling inputs' start values
//! ([`crate::start_values`]).

use crate::master::archive;
use crate::scene::Scene;
use fmi2_shell::{Log, Unit};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}")]
    Io(String),
    #[error("{unit}: {why}")]
    Unit { unit: String, why: String },
    #[error(
        "cannot find {lib}: build the FMU libraries first with `cargo build --release --workspace` \
         (looked in {looked}; or set HOTBED_LIB_DIR)"
    )]
    MissingLibrary { lib: String, looked: String },
    #[error(transparent)]
    Archive(#[from] archive::ArchiveError),
}

/// Folders where the unit libraries may be: $HOTBED_LIB_DIR, the executable's folder and its
/// parent (`target/release/` both for the binary and, via `deps/`, for tests).
pub fn library_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(d) = std::env::var("HOTBED_LIB_DIR") {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(d) = exe.parent() {
            dirs.push(d.to_path_buf());
            if let Some(p) = d.parent() {
                dirs.push(p.to_path_buf());
            }
        }
    }
    dirs
}

/// Both unit libraries are there: checked before anything slow (a bed's preparation) is done
/// for a run through the FMUs, so a missing `.so` is an error at once, not after minutes.
pub fn check_unit_libraries() -> Result<(), ExportError> {
    find_library(<crate::gas::GasUnit as Unit>::MODEL_IDENTIFIER)?;
    find_library(<crate::dem::DemUnit as Unit>::MODEL_IDENTIFIER)?;
    Ok(())
}

/// Path of the built library `lib<id>.so`.
pub fn find_library(model_identifier: &str) -> Result<PathBuf, ExportError> {
    let lib = format!("lib{model_identifier}.so");
    let dirs = library_dirs();
    for d in &dirs {
        let p = d.join(&lib);
        if p.is_file() {
            return Ok(p);
        }
    }
    Err(ExportError::MissingLibrary {
        lib,
        looked: dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// One file under `resources/`: name and bytes.
pub type Resource = (String, Vec<u8>);

/// Extra files a unit ships in `resources/` besides `scene.toml`.
pub type Resources = Vec<Resource>;

/// Export unit `U` for `scene` into `out_dir/<id>.fmu`; `extra` are additional resources.
pub fn export_unit<U: Unit>(
    scene: &Scene,
    extra: Resources,
    out_dir: &Path,
) -> Result<PathBuf, ExportError> {
    let id = U::MODEL_IDENTIFIER;
    // Stage the resources and build the unit from them, exactly as an importer will. The
    // staging folder has an unpredictable name and is removed on every path out (and on a
    // signal).
    let stage =
        crate::interrupt::TempDir::new(&crate::interrupt::temp_prefix(&format!("export-{id}")))
            .map_err(|e| ExportError::Io(format!("{id}: cannot make a temporary folder: {e}")))?;
    let res = stage.path().join("resources");
    let io = |e: std::io::Error| ExportError::Io(format!("{}: {e}", res.display()));
    std::fs::create_dir_all(&res).map_err(io)?;
    let scene_text = scene.to_toml();
    let mut files: Vec<(String, Vec<u8>)> = vec![(
        "resources/scene.toml".into(),
        scene_text.clone().into_bytes(),
    )];
    std::fs::write(res.join("scene.toml"), &scene_text).map_err(io)?;
    for (name, bytes) in extra {
        std::fs::write(res.join(&name), &bytes).map_err(io)?;
        files.push((format!("resources/{name}"), bytes));
    }
    let unit = instantiate_staged::<U>(&res)?;
    drop(stage);
    let xml = fmi2_shell::model_description_xml(
        &unit,
        &format!("{id}_{}", scene.name),
        &format!("hotbed {id} unit for scene `{}`", scene.name),
        Some(fmi2_shell::Experiment {
            start_time: Some(0.0),
            stop_time: Some(scene.time.t_end),
            tolerance: None,
            step_size: Some(scene.macro_step()),
        }),
    );
    let lib = find_library(id)?;
    let so = std::fs::read(&lib).map_err(|e| ExportError::Io(format!("{}: {e}", lib.display())))?;
    files.insert(0, ("modelDescription.xml".into(), xml.into_bytes()));
    files.insert(1, (format!("binaries/linux64/{id}.so"), so));
    let path = out_dir.join(format!("{id}.fmu"));
    archive::write_fmu(&path, &files)?;
    Ok(path)
}

fn instantiate_staged<U: Unit>(res: &Path) -> Result<U, ExportError> {
    U::instantiate(Some(res), &Log::silent()).map_err(|why| ExportError::Unit {
        unit: U::MODEL_IDENTIFIER.into(),
        why,
    })
}

/// Unit `U` instantiated from `scene` and `extra` staged as its `resources/`, as an importer
/// will (the staging folder is removed on return).
fn staged_unit<U: Unit>(scene: &Scene, extra: &Resources) -> Result<U, ExportError> {
    let id = U::MODEL_IDENTIFIER;
    let stage =
        crate::interrupt::TempDir::new(&crate::interrupt::temp_prefix(&format!("start-{id}")))
            .map_err(|e| ExportError::Io(format!("{id}: cannot make a temporary folder: {e}")))?;
    let res = stage.path().join("resources");
    let io = |e: std::io::Error| ExportError::Io(format!("{}: {e}", res.display()));
    std::fs::create_dir_all(&res).map_err(io)?;
    std::fs::write(res.join("scene.toml"), scene.to_toml()).map_err(io)?;
    for (name, bytes) in extra {
        std::fs::write(res.join(name), bytes).map_err(io)?;
    }
    instantiate_staged::<U>(&res)
}

/// Real blocks `names` of `unit` as they are right after instantiation.
fn initial_fields<U: Unit>(unit: &U, names: &[&str]) -> Result<Vec<Vec<f64>>, ExportError> {
    let vars = unit.variables();
    names
        .iter()
        .map(|n| {
            let why = |why: String| ExportError::Unit {
                unit: U::MODEL_IDENTIFIER.into(),
                why,
            };
            let var = vars
                .find(n)
                .ok_or_else(|| why(format!("no variable `{n}`")))?;
            let mut v = vec![0.0; vars.vars[var].len];
            unit.get_real(var, 0, &mut v).map_err(why)?;
            Ok(v)
        })
        .collect()
}

/// The start values of both units' coupling inputs ([`crate::start_values`]): the gas unit's
/// initial output fields become the DEM's input starts; the DEM, instantiated with them and
/// its bed (`dem_res`), gives its initial coupling fields (the ones it publishes at
/// fmi2ExitInitializationMode when nothing is changed before) as the gas's input starts.
/// Returns the `(gas, dem)` resource entries.
pub fn start_resources(
    scene: &Scene,
    dem_res: &Resources,
) -> Result<(Resource, Resource), ExportError> {
    use crate::{dem, gas, start_values};
    let encode = |names: &[&str], f: &[Vec<f64>]| {
        let named: Vec<(&str, &[f64])> = names
            .iter()
            .zip(f)
            .map(|(n, v)| (*n, v.as_slice()))
            .collect();
        (
            start_values::RESOURCE.to_string(),
            start_values::encode(&named),
        )
    };
    let g = staged_unit::<gas::GasUnit>(scene, &Vec::new())?;
    let gas_out = initial_fields(&g, &gas::unit::OUTPUT_FIELDS)?;
    drop(g);
    let dem_start = encode(&dem::unit::INPUT_FIELDS, &gas_out);
    let mut res = dem_res.clone();
    res.push(dem_start.clone());
    let d = staged_unit::<dem::DemUnit>(scene, &res)?;
    let dem_out = initial_fields(&d, &dem::unit::OUTPUT_FIELDS)?;
    Ok((encode(&gas::unit::INPUT_FIELDS, &dem_out), dem_start))
}

/// Export both units of `scene` into `out_dir`: `hotbed_gas.fmu` and `hotbed_dem.fmu`, their
/// coupling inputs starting at the other unit's initial fields ([`start_resources`]).
pub fn export_scene(scene: &Scene, out_dir: &Path) -> Result<[PathBuf; 2], ExportError> {
    let mut dem_res = dem_resources(scene)?;
    let (gas_start, dem_start) = start_resources(scene, &dem_res)?;
    dem_res.push(dem_start);
    Ok([
        export_unit::<crate::gas::GasUnit>(scene, vec![gas_start], out_dir)?,
        export_unit::<crate::dem::DemUnit>(scene, dem_res, out_dir)?,
    ])
}

/// Folder of the settled-bed cache: `$HOTBED_CACHE_DIR`, else `$XDG_CACHE_HOME/hotbed/beds`,
/// else `~/.cache/hotbed/beds`, else the system temp folder.
pub fn bed_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("HOTBED_CACHE_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("hotbed").join("beds");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache").join("hotbed").join("beds");
    }
    std::env::temp_dir().join("hotbed-beds")
}

pub use crate::prepare::bed_key;

/// The file names in the bed cache of a scene's bed stages: the settled bed and its settling
/// checkpoint, and, for a pre-fluidised bed, the prepared bed and its fluidising checkpoint.
struct BedFiles {
    settled: String,
    settling: String,
    /// (prepared bed, fluidising checkpoint folder).
    prepared: Option<(String, String)>,
}

fn bed_files(scene: &Scene) -> BedFiles {
    let bed_key = bed_key(scene);
    let prepared = scene.preparation.as_ref().filter(|p| p.fluidize).map(|p| {
        let key = crate::prepare::prepared_key(scene, p);
        (format!("{key}.prepared.dat"), format!("{key}.preparing"))
    });
    BedFiles {
        settled: format!("{bed_key}.dat"),
        settling: format!("{bed_key}.settling"),
        prepared,
    }
}

/// A cached bed's bytes if the file and its checksum sidecar agree and it reads as a bed of
/// the expected particle count; None otherwise (then it is settled again).
fn cached_bed(file: &Path, sum: &Path) -> Option<Vec<u8>> {
    if !sum.exists() {
        return None;
    }
    let bytes = match crate::hashed::read(file, sum) {
        Ok(b) => b,
        Err(e) => {
            log::warn!("{e}: settling the bed again");
            return None;
        }
    };
    match crate::dem::bed::parse_bed(&bytes, &file.display().to_string()) {
        Ok(_) => Some(bytes),
        Err(e) => {
            log::warn!("{e}: settling the bed again");
            None
        }
    }
}

/// The DEM unit's extra resources: a `Fill` bed settled once (cached by [`bed_key`] under
/// [`bed_cache_dir`], checked against a content hash before use), or a `File` bed read from
/// its path, shipped as `resources/bed.dat` so every instance starts from the same bed and
/// the FMU needs nothing outside its archive. Other beds are built by the unit itself.
pub fn dem_resources(scene: &Scene) -> Result<Resources, ExportError> {
    use crate::scene::Bed;
    let unit = |why: String| ExportError::Unit {
        unit: "hotbed_dem".into(),
        why,
    };
    match &scene.particles.bed {
        Bed::Fill { .. } => {}
        Bed::File { path } => {
            let p = Path::new(path);
            // Checked here so a bad file is named before anything is exported.
            crate::dem::bed::load_bed(p).map_err(|e| unit(e.to_string()))?;
            let bytes =
                std::fs::read(p).map_err(|e| ExportError::Io(format!("{}: {e}", p.display())))?;
            return Ok(vec![(crate::dem::BED_RESOURCE.to_string(), bytes)]);
        }
        _ => return Ok(Vec::new()),
    }
    // Settling and fluidising a large bed take long: both are checkpointed beside the bed
    // cache, and a signal stops them with a checkpoint (the same command goes on from there).
    let _poll = crate::interrupt::PollGuard::new();
    let interval = scene.output.checkpoint_interval;
    let stage = |file: String| crate::dem::bed::StageCheckpoints {
        path: bed_cache_dir().join(file),
        interval: if interval > 0.0 {
            interval
        } else {
            f64::INFINITY
        },
        stop_after: None,
        signal: crate::interrupt::requested_name,
    };
    let files = bed_files(scene);
    let settled = cached_or_build(&files.settled, || {
        let ck = stage(files.settling.clone());
        let bed = crate::dem::bed::build_bed_resumable(scene, None, Some(&ck), &|m| {
            eprintln!("hotbed: {m}")
        })
        .map_err(|e| unit(e.to_string()))?;
        Ok((bed, None))
    })?;
    let (Some(p), Some((prepared, preparing))) = (
        scene.preparation.as_ref().filter(|p| p.fluidize),
        files.prepared,
    ) else {
        return Ok(vec![(crate::dem::BED_RESOURCE.to_string(), settled.0)]);
    };
    // The pre-fluidised bed, from the settled one.
    let (bytes, report) = cached_or_build(&prepared, || {
        let settled_bed = crate::dem::bed::parse_bed(&settled.0, "settled bed")
            .map_err(|e| unit(e.to_string()))?;
        eprintln!(
            "hotbed: preparing `{}`: fluidising the settled bed at the background flow (nozzles closed)",
            scene.name
        );
        let ck = stage(preparing);
        let (bed, report) =
            crate::prepare::prepare_resumable(scene, p, &settled_bed, Some(&ck)).map_err(unit)?;
        eprintln!(
            "hotbed: prepared in {:.3} s of bed time ({:.0} s wall): bed height {:.4} m, pressure drop {:.0} Pa (weight {:.0} Pa)",
            report.time_s, report.wall_seconds, report.bed_height_m, report.pressure_drop_pa, report.weight_pa
        );
        let json = serde_json::to_vec_pretty(&report).unwrap_or_default();
        Ok((bed, Some(json)))
    })?;
    let mut res = vec![(crate::dem::BED_RESOURCE.to_string(), bytes)];
    if let Some(r) = report {
        res.push((crate::prepare::REPORT_RESOURCE.to_string(), r));
    }
    Ok(res)
}

/// A bed from the cache (`name` under [`bed_cache_dir`], checked against its hash sidecar),
/// or built by `build` and stored there; with an optional JSON report stored beside it.
fn cached_or_build(
    name: &str,
    build: impl FnOnce() -> Result<(crate::dem::particles::Particles, Option<Vec<u8>>), ExportError>,
) -> Result<(Vec<u8>, Option<Vec<u8>>), ExportError> {
    let dir = bed_cache_dir();
    let file = dir.join(name);
    let sum = dir.join(format!("{name}.fnv64"));
    let json = dir.join(format!("{name}.json"));
    if let Some(bytes) = cached_bed(&file, &sum) {
        return Ok((bytes, std::fs::read(&json).ok()));
    }
    let (bed, report) = build()?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| ExportError::Io(format!("{}: {e}", dir.display())))?;
    // The report first, then the bed and its hash (crate::hashed), so that a reader never
    // sees half a bed and a kill loses no bed that was complete.
    let pid = std::process::id();
    let bytes = crate::dem::bed::bed_bytes(&bed);
    let io = |f: &Path, e: std::io::Error| ExportError::Io(format!("{}: {e}", f.display()));
    if let Some(r) = &report {
        let jt = dir.join(format!("{name}.json.{pid}.tmp"));
        std::fs::write(&jt, r).map_err(|e| io(&jt, e))?;
        std::fs::rename(&jt, &json).map_err(|e| io(&json, e))?;
    }
    crate::hashed::write(&file, &sum, &bytes).map_err(ExportError::Io)?;
    Ok((bytes, report))
}

/// Where `scene`'s bed stands in the bed cache, in words (`hotbed campaign --status`): cached,
/// or which stage (settling, fluidising) has a checkpoint and how far it got.
pub fn bed_status(scene: &Scene) -> String {
    if !matches!(scene.particles.bed, crate::scene::Bed::Fill { .. }) {
        return "bed built by the unit".into();
    }
    let dir = bed_cache_dir();
    let files = bed_files(scene);
    let settled = dir.join(&files.settled);
    if let Some((prepared, preparing)) = &files.prepared {
        if dir.join(prepared).is_file() {
            return "bed prepared (cached)".into();
        }
        let ck = dir.join(preparing);
        if let Some((step, at)) = crate::checkpoint::list(&ck).into_iter().max() {
            return format!(
                "bed settled; fluidising, checkpoint at macro step {step} (t = {:.3} s of bed \
                 time, written {} ago)",
                step as f64 * scene.macro_step(),
                crate::outdir::age(&at)
            );
        }
        if settled.is_file() {
            return "bed settled (cached); fluidising not started".into();
        }
    } else if settled.is_file() {
        return "bed settled (cached)".into();
    }
    let ck = dir.join(&files.settling);
    match crate::dem::bed::settling_step(&ck) {
        Some(step) => format!(
            "bed settling, checkpoint at step {step} (written {} ago: {})",
            crate::outdir::age(&ck),
            ck.display()
        ),
        None => "bed not settled yet".into(),
    }
}

/// The preparation report of `scene`'s pre-fluidised bed, if it has been prepared (read from
/// the bed cache; see [`crate::prepare`]).
pub fn preparation_report(scene: &Scene) -> Option<crate::prepare::PrepReport> {
    let (prepared, _) = bed_files(scene).prepared?;
    // The report beside the prepared bed (cached_or_build's `<name>.json`).
    let bytes = std::fs::read(bed_cache_dir().join(format!("{prepared}.json"))).ok()?;
    serde_json::from_slice(&bytes).ok()
}
