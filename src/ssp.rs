//! SSP 1.0 (System Structure and Parameterization, Modelica Association 2019): a `.ssp` is a
//! zip holding `SystemStructure.ssd` and, under `resources/`, the FMUs it references.
//!
//! `hotbed export SCENE --ssp` writes one for the two units ([`describe`] + [`write_ssp`]):
//! one `ssd:Component` per FMU (`source="resources/<id>.fmu"`) with an `ssd:Connector` for
//! every input, output and parameter of its model description (kind and type), an
//! `ssd:Connection` from every output element to the input element of the same name on the
//! other component, an inline `ssv:ParameterSet` binding every parameter to its start value,
//! and `ssd:DefaultExperiment` (startTime, stopTime) with an `ssc:Annotation` of type
//! [`ANNOTATION_TYPE`] carrying the macro step and the coupling scheme (SSP 1.0 has no step
//! size). `hotbed cosim FILE.ssp` reads it back ([`open`] + [`system`]); without the annotation
//! the step is the smallest DefaultExperiment stepSize of the components' FMUs.
//!
//! Supported when reading: one top-level system of FMU components (no nested systems, no
//! signal dictionaries, no system-level connectors in connections, no linear transformations),
//! parameter sets inline or in an `.ssv` file of the package, with or without `prefix`.
//! Anything else is refused naming the element.

mod describe;
mod read;
mod ssd;
mod system;
mod write;

pub use describe::{describe, fmu_model_description};
pub use ssd::{
    Component, Connection, Connector, Kind, Ssd, Value, ANNOTATION_TYPE, FMU_MIME, NS_HOTBED,
    NS_SSC, NS_SSD, NS_SSV, SSD_FILE,
};
pub use system::system;

use crate::master::archive;
use std::path::{Path, PathBuf};

/// Write `path` (a `.ssp`): `SystemStructure.ssd` and each component's FMU under its
/// `source` (read from `fmus`, one file per component in the same order).
pub fn write_ssp(path: &Path, ssd: &Ssd, fmus: &[&Path]) -> Result<(), String> {
    if fmus.len() != ssd.components.len() {
        return Err(format!(
            "{} FMUs for {} components",
            fmus.len(),
            ssd.components.len()
        ));
    }
    let mut files = vec![(SSD_FILE.to_string(), ssd.to_xml().into_bytes())];
    for (c, f) in ssd.components.iter().zip(fmus) {
        let bytes = std::fs::read(f).map_err(|e| format!("{}: {e}", f.display()))?;
        files.push((c.source.clone(), bytes));
    }
    archive::write_fmu(path, &files).map_err(|e| e.to_string())
}

/// Unpack a `.ssp` into a fresh temporary folder (safely: see [`archive`]) and read its
/// `SystemStructure.ssd`. Components' sources must be relative paths inside the package.
pub fn open(path: &Path) -> Result<(crate::interrupt::TempDir, Ssd), String> {
    let dir = crate::interrupt::TempDir::new("hotbed-ssp-")
        .map_err(|e| format!("{}: cannot make a temporary folder: {e}", path.display()))?;
    archive::extract(path, dir.path()).map_err(|e| e.to_string())?;
    let root = dir.path().to_path_buf();
    let file = |rel: &str| -> Result<PathBuf, String> {
        archive::safe_relative(rel)
            .map(|p| root.join(p))
            .ok_or_else(|| {
                format!(
                    "{}: `{rel}` is not a relative path inside the package",
                    path.display()
                )
            })
    };
    let text = std::fs::read_to_string(root.join(SSD_FILE))
        .map_err(|e| format!("{}: {SSD_FILE}: {e}", path.display()))?;
    let ssd = Ssd::from_xml(&text, &|rel| {
        let p = file(rel)?;
        std::fs::read_to_string(&p).map_err(|e| format!("{}: {rel}: {e}", path.display()))
    })
    .map_err(|e| format!("{}: {e}", path.display()))?;
    for c in &ssd.components {
        let p = file(&c.source)?;
        if !p.is_file() {
            return Err(format!(
                "{}: component `{}`: `{}` is not in the package",
                path.display(),
                c.name,
                c.source
            ));
        }
    }
    Ok((dir, ssd))
}

/// `hotbed export SCENE --ssp`: `<out>/<scene>.ssp` of the two exported FMUs (DEM first, as
/// the scene's Gauss-Seidel order lists them), with the scene's macro step and scheme.
pub fn export_scene_ssp(
    scene: &crate::scene::Scene,
    fmus: &[PathBuf; 2],
    out_dir: &Path,
) -> Result<PathBuf, String> {
    let [gas, dem] = fmus;
    let list: [(&str, &Path); 2] = [("dem", dem), ("gas", gas)];
    let ssd = describe(
        &scene.name,
        &list,
        scene.time.t_end,
        Some(scene.macro_step()),
        Some(&scene.coupling.scheme),
    )?;
    let name: String = scene
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let path = out_dir.join(format!("{name}.ssp"));
    write_ssp(&path, &ssd, &[dem, gas])?;
    Ok(path)
}

#[cfg(test)]
mod tests;
