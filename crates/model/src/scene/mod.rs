//! Scene files: everything a run needs, in one TOML document read with serde.
//!
//! Both units and the master read the same scene. Each FMU carries its scene in
//! `resources/scene.toml`; the grid size and the scene are structural (fixed at export).
//! Quantities may carry units (`diameter = "2 mm"`), see [`crate::units`].
//! Unknown keys are errors: a typo never passes silently.

use crate::grid::Grid;
pub use crate::properties::PropertyLaw;
use crate::units as u;
pub use check::*;
pub use preparation::Preparation;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod check;
mod preparation;

/// Why a scene could not be used: the file, the key and the value.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: key `{key}` = {value}: {why}")]
    Invalid {
        file: String,
        key: String,
        value: String,
        why: String,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name, used for output files.
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub time: TimeSettings,
    pub domain: Domain,
    pub gas: Gas,
    pub particles: Particles,
    #[serde(default)]
    pub coupling: Coupling,
    #[serde(default)]
    pub output: Output,
    /// Pre-fluidised start (seed Section 5): fluidise the settled bed at the background flow
    /// before t = 0 (see the application's bed preparation). Absent: the run starts from the settled bed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preparation: Option<Preparation>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSettings {
    /// End time of the run \[s\].
    #[serde(deserialize_with = "u::time")]
    pub t_end: f64,
    /// Gas (fluid) time step \[s\]; the gas unit accepts communication steps that are whole multiples.
    #[serde(deserialize_with = "u::time")]
    pub dt_fluid: f64,
    /// DEM steps per fluid step (the seed uses 10).
    pub dem_substeps: usize,
}

impl TimeSettings {
    /// DEM time step \[s\].
    pub fn dt_dem(&self) -> f64 {
        self.dt_fluid / self.dem_substeps as f64
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Box width (x) \[m\].
    #[serde(deserialize_with = "u::length")]
    pub lx: f64,
    /// Box depth (y) \[m\].
    #[serde(deserialize_with = "u::length")]
    pub ly: f64,
    /// Box height (z, against gravity) \[m\].
    #[serde(deserialize_with = "u::length")]
    pub lz: f64,
    /// Cells along x, y, z.
    #[serde(deserialize_with = "u::exact")]
    pub cells: [usize; 3],
}

impl Domain {
    pub fn grid(&self) -> Grid {
        Grid::new(self.cells, [self.lx, self.ly, self.lz])
    }
}

/// Face values of the gas solver's explicit convection.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Convection {
    /// Min-mod TVD (Roe 1986; seed Section 3.1), second order where the field is smooth.
    #[default]
    Tvd,
    /// First-order upwind: the upwind cell's value.
    Upwind,
}

impl Convection {
    pub fn is_tvd(&self) -> bool {
        *self == Convection::Tvd
    }
}

/// Gas (or liquid) model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FluidModel {
    /// Compressible ideal gas, rho = p M / (R T).
    IdealGas,
    /// Constant density (a liquid); the pressure equation is a plain constraint.
    ConstantDensity,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gas {
    pub model: FluidModel,
    /// Dynamic viscosity mu \[Pa s\].
    #[serde(deserialize_with = "u::viscosity")]
    pub viscosity: f64,
    /// Thermal conductivity k_f \[W/(m K)\].
    #[serde(deserialize_with = "u::conductivity")]
    pub conductivity: f64,
    /// How mu and k_f follow the gas temperature: `constant` (the default: the values above
    /// everywhere, the seed's model) or `sutherland` (air), anchored at `viscosity` and
    /// `conductivity` at the reference `temperature`; see [`crate::properties`]. Cp stays
    /// constant.
    // Left out of the TOML when default, so scene texts (the FMUs' GUIDs, the bed caches keyed
    // on them) of earlier versions stay the same.
    #[serde(default, skip_serializing_if = "PropertyLaw::is_constant")]
    pub properties: PropertyLaw,
    /// Heat capacity Cp \[J/(kg K)\].
    #[serde(deserialize_with = "u::heat_capacity")]
    pub cp: f64,
    /// Molar mass M \[kg/mol\] (ideal gas; air 0.02896).
    #[serde(default = "air_molar_mass", deserialize_with = "u::molar_mass")]
    pub molar_mass: f64,
    /// Density \[kg/m3\] for `constant_density`; for an ideal gas the initial density follows from p and T.
    #[serde(default, deserialize_with = "u::opt::density")]
    pub density: Option<f64>,
    /// Reference (outlet) pressure \[Pa\].
    #[serde(default = "atmosphere", deserialize_with = "u::pressure")]
    pub pressure: f64,
    /// Initial gas temperature \[K\].
    #[serde(deserialize_with = "u::temperature")]
    pub temperature: f64,
    /// Initial interstitial gas velocity \[m/s\] (x, y, z).
    #[serde(default, deserialize_with = "u::exact")]
    pub initial_velocity: [f64; 3],
    /// Solve the energy equation. An isothermal scene skips it.
    #[serde(default = "yes")]
    pub energy: bool,
    /// Face values of the explicit convection terms (energy and momentum): `tvd` (min-mod, the
    /// seed's scheme) or `upwind` (first order).
    // Left out of the TOML when default, so scene texts (and the bed caches keyed on them)
    // of earlier versions stay the same.
    #[serde(default, skip_serializing_if = "Convection::is_tvd")]
    pub convection: Convection,
    /// Gravity vector \[m/s2\].
    #[serde(default = "earth", deserialize_with = "u::exact")]
    pub gravity: [f64; 3],
    /// Pressure-velocity loop: relative tolerance on the pressure (the loop stops when the last
    /// correction, or its fixed-point error bound, is below it; see `gas::solver`).
    #[serde(default = "tol_default")]
    pub tolerance: f64,
    /// Boundaries, one per box face.
    pub boundaries: Boundaries,
    /// Nozzle patches on a face, overriding that face's condition on their area.
    #[serde(default)]
    pub nozzles: Vec<Nozzle>,
}

fn air_molar_mass() -> f64 {
    0.02896
}
fn atmosphere() -> f64 {
    101_325.0
}
fn yes() -> bool {
    true
}
fn earth() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
fn tol_default() -> f64 {
    1e-8
}

/// One condition per face of the box.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundaries {
    pub x_min: Boundary,
    pub x_max: Boundary,
    pub y_min: Boundary,
    pub y_max: Boundary,
    pub z_min: Boundary,
    pub z_max: Boundary,
}

impl Boundaries {
    /// Faces in the order x_min, x_max, y_min, y_max, z_min, z_max.
    pub fn faces(&self) -> [&Boundary; 6] {
        [
            &self.x_min,
            &self.x_max,
            &self.y_min,
            &self.y_max,
            &self.z_min,
            &self.z_max,
        ]
    }
}

/// Thermal condition of a wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Thermal {
    #[default]
    Adiabatic,
    /// Wall at a fixed temperature \[K\].
    Fixed {
        #[serde(deserialize_with = "u::temperature")]
        temperature: f64,
    },
}

/// Boundary kinds of seed Fig. 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Boundary {
    /// No-slip wall (flag 2/3).
    NoSlip {
        #[serde(default)]
        thermal: Thermal,
    },
    /// Free-slip wall.
    FreeSlip {
        #[serde(default)]
        thermal: Thermal,
    },
    /// Prescribed influx (flag 4): velocity \[m/s\] and temperature \[K\]; the density follows
    /// from the gas law. The velocity is the SUPERFICIAL one (volume flux per unit face area,
    /// eps u at the face): the mass flux entering is rho * velocity whatever the porosity next to
    /// the face. The same holds for nozzles.
    Inflow {
        #[serde(deserialize_with = "velocity3")]
        velocity: [f64; 3],
        #[serde(deserialize_with = "u::temperature")]
        temperature: f64,
    },
    /// Prescribed pressure \[Pa\] with zero normal temperature gradient (flag 5).
    PressureOutlet {
        #[serde(default = "atmosphere", deserialize_with = "u::pressure")]
        pressure: f64,
    },
    /// Periodic in this direction (the opposite face must be periodic too).
    Periodic,
}

/// A nozzle (flag 12): a rectangular patch on a face whose influx switches at `switch_time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Nozzle {
    /// Face: "z_min" etc.
    pub face: String,
    /// Patch extent along the face's first and second tangential axes \[m\]
    /// (for a z face: x then y).
    #[serde(deserialize_with = "u::exact")]
    pub span_a: [f64; 2],
    #[serde(deserialize_with = "u::exact")]
    pub span_b: [f64; 2],
    /// Influx velocity \[m/s\] and temperature \[K\] before `switch_time`.
    #[serde(deserialize_with = "u::exact")]
    pub velocity: [f64; 3],
    #[serde(deserialize_with = "u::temperature")]
    pub temperature: f64,
    /// Time of the switch \[s\] (0.18 s in the seed).
    #[serde(deserialize_with = "u::time")]
    pub switch_time: f64,
    /// Influx after the switch (the background gas).
    #[serde(deserialize_with = "u::exact")]
    pub velocity_after: [f64; 3],
    #[serde(deserialize_with = "u::temperature")]
    pub temperature_after: f64,
}

/// Time integrator for the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// The seed's first-order explicit scheme (Hoomans et al. 1996).
    #[default]
    Euler,
    /// Second-order velocity Verlet.
    VelocityVerlet,
}

/// How the tangential spring of a contact follows the contact plane and meets the Coulomb limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Tangential {
    /// The spring is rotated into the current tangent plane keeping its length, and the Coulomb
    /// limit bounds the whole tangential force, spring and dashpot (MODEL.md section 3).
    #[default]
    Rescaled,
    /// LIGGGHTS 3.8's `tangential history`: the spring is projected onto the tangent plane
    /// (it shortens as the plane turns), the Coulomb limit bounds the spring force k_t |xi|,
    /// and the dashpot acts only while the contact sticks. For comparing with LIGGGHTS on the
    /// same model (`hotbed bench dem --tangential`); not the seed's.
    LiggghtsHistory,
}

impl Tangential {
    fn is_default(&self) -> bool {
        *self == Tangential::default()
    }
}

/// Drag closure for beta.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// Ergun (eps < 0.8) / Wen-Yu (eps >= 0.8), seed Eq. 4.
    #[default]
    ErgunWenYu,
    /// Ergun and Wen-Yu blended smoothly across eps = 0.8 (Huilin & Gidaspow 2003): a check
    /// of the seed's switch, not the seed's model.
    HuilinGidaspow,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Particle diameter \[m\] (monodisperse); see `size_distribution` for polydisperse beds.
    #[serde(deserialize_with = "u::length")]
    pub diameter: f64,
    /// Optional polydisperse mix: (diameter \[m\], number fraction).
    #[serde(default, deserialize_with = "u::exact_vec")]
    pub size_distribution: Vec<[f64; 2]>,
    /// Particle density rho_p \[kg/m3\].
    #[serde(deserialize_with = "u::density")]
    pub density: f64,
    /// Particle heat capacity Cp_p \[J/(kg K)\].
    #[serde(deserialize_with = "u::heat_capacity")]
    pub cp: f64,
    /// Initial particle temperature \[K\].
    #[serde(deserialize_with = "u::temperature")]
    pub temperature: f64,
    /// Normal restitution e_n (particle-particle and particle-wall).
    pub e_n: f64,
    /// Tangential restitution beta_0.
    pub beta_0: f64,
    /// Coulomb friction coefficient mu_f (not printed in the seed; 0.1 by default).
    #[serde(default = "friction_default")]
    pub friction: f64,
    /// Coulomb friction of particle-wall contacts; `friction` when absent (the seed prints
    /// neither). A sensitivity knob: the front and back walls of a pseudo-2D bed carry part of
    /// its weight through it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_friction: Option<f64>,
    /// Normal spring stiffness k_n \[N/m\].
    #[serde(deserialize_with = "u::stiffness")]
    pub k_n: f64,
    /// Tangential stiffness k_t \[N/m\]; derived from k_n, e_n and beta_0 when absent.
    #[serde(default, deserialize_with = "u::opt::stiffness")]
    pub k_t: Option<f64>,
    #[serde(default)]
    pub integrator: Integrator,
    #[serde(default)]
    pub drag: DragLaw,
    /// The tangential spring's model (`rescaled`, the default, or `liggghts_history`). Left
    /// out of the scene's TOML when default, so the bed cache keys of existing scenes stay.
    #[serde(default, skip_serializing_if = "Tangential::is_default")]
    pub tangential: Tangential,
    /// Verlet skin as a fraction of d.
    #[serde(default = "skin_default")]
    pub skin: f64,
    /// Width of the smoothed delta kernel used to map particles to the grid and back: the
    /// half-width of the hat along each axis in cells of that axis (1 = trilinear weights).
    #[serde(default = "kernel_default")]
    pub kernel_width: f64,
    /// Fixed particles: no motion, no contacts (the packed-bed scene).
    #[serde(default)]
    pub fixed: bool,
    /// The DEM's skips, all on unless a scene turns one off (`hotbed bench skips` times and
    /// checks each against the full path this way).
    #[serde(default, skip_serializing_if = "Skips::is_default")]
    pub skips: Skips,
    /// How the bed is made.
    pub bed: Bed,
}

fn friction_default() -> f64 {
    0.1
}
fn skin_default() -> f64 {
    0.15
}
fn kernel_default() -> f64 {
    1.0
}

/// Work the DEM leaves out where it cannot change the result (`[particles.skips]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Skips {
    /// A bed of fixed particles only: no neighbour list, contacts or integration, and the
    /// kernel stencils mapped once (false: the full path every DEM step).
    #[serde(default = "yes")]
    pub fixed_particles: bool,
    /// Rebuild the neighbour list only once a particle moved half the skin (false: every DEM
    /// step).
    #[serde(default = "yes")]
    pub half_skin_rebuild: bool,
}

impl Default for Skips {
    fn default() -> Skips {
        Skips {
            fixed_particles: true,
            half_skin_rebuild: true,
        }
    }
}

impl Skips {
    pub fn is_default(&self) -> bool {
        *self == Skips::default()
    }
}

impl Particles {
    /// k_t from the seed's relation: 2/7 k_n (pi^2 + ln^2 beta_0)/(pi^2 + ln^2 e_n), unless given.
    pub fn k_t(&self) -> f64 {
        self.k_t.unwrap_or_else(|| {
            let pi2 = std::f64::consts::PI.powi(2);
            2.0 / 7.0 * self.k_n * (pi2 + self.beta_0.ln().powi(2)) / (pi2 + self.e_n.ln().powi(2))
        })
    }

    /// Friction of particle-wall contacts when the particles' friction is `friction` (the
    /// scene's, or the DEM FMU's `friction` parameter): `wall_friction` if set, else `friction`.
    pub fn wall_friction_for(&self, friction: f64) -> f64 {
        self.wall_friction.unwrap_or(friction)
    }
}

/// Initial particle arrangement.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Bed {
    /// Fill the box bottom to `height` (the particle count is that of a porosity 0.4 packing
    /// of that height) and settle it under gravity (cached in the FMU's resources when
    /// exported).
    Fill {
        #[serde(deserialize_with = "u::length")]
        height: f64,
        /// Seed of the jitter or of the deposition.
        #[serde(default)]
        seed: u64,
        /// Longest settling \[s\].
        #[serde(default = "settle_default", deserialize_with = "u::time")]
        settle_time: f64,
        /// How the particles start before settling.
        #[serde(default, skip_serializing_if = "Packing::is_lattice")]
        packing: Packing,
    },
    /// A primitive cubic array of `count` spheres with centre spacing `spacing`, starting at
    /// `origin` (the lower corner of the first sphere's cube).
    CubicLattice {
        #[serde(deserialize_with = "count3")]
        count: [usize; 3],
        #[serde(deserialize_with = "u::length")]
        spacing: f64,
        #[serde(deserialize_with = "origin3")]
        origin: [f64; 3],
    },
    /// A bed file (the `bed.dat` format of `hotbed_dem`'s resources, see `docs/scenes.md`),
    /// relative to the scene file.
    File { path: String },
}

/// [`u::exact`] for the fields of tagged enums, whose errors carry the enum's position (serde
/// buffers their content): the message names the field.
macro_rules! named_exact {
    ($($f:ident: [$t:ty; $n:literal] = $name:literal),* $(,)?) => {
        $(
            fn $f<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[$t; $n], D::Error> {
                u::exact(d).map_err(|e: D::Error| {
                    <D::Error as serde::de::Error>::custom(format!("`{}`: {e}", $name))
                })
            }
        )*
    };
}

named_exact! {
    velocity3: [f64; 3] = "velocity",
    count3: [usize; 3] = "count",
    origin3: [f64; 3] = "origin",
}

fn settle_default() -> f64 {
    0.3
}

/// The start of a `fill` bed's settling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Packing {
    /// A jittered simple-cubic lattice (spacing 1.1 d, solid fraction 0.39) that falls into
    /// place: ~0.2 s of settling for a 0.3 m bed. Left out of the scene's text (and so of its
    /// bed key) as the default.
    #[default]
    Lattice,
    /// A random packing by sequential deposition (drop and roll, `dem::deposit`), at rest and
    /// touching (solid fraction 0.585 away from the walls). Frictionless, so it still compacts
    /// ~6 % under gravity with friction: its settling costs about the lattice's, and when a
    /// preparation fluidises it next it goes there as deposited.
    Deposition,
}

impl Packing {
    pub fn is_lattice(&self) -> bool {
        *self == Packing::Lattice
    }
}

/// Coupling scheme between the two units (the master reads this; the CLI may override).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    /// "jacobi", "gauss_seidel_dem_first", "gauss_seidel_gas_first", "iterative".
    #[serde(default = "scheme_default")]
    pub scheme: String,
    /// Macro (communication) step \[s\]; a whole multiple of dt_fluid.
    #[serde(default, deserialize_with = "u::opt::time")]
    pub macro_step: Option<f64>,
    /// Iterative coupling: relaxation ("constant", "aitken" or "iqn_ils"), factor, tolerance,
    /// iteration limit.
    #[serde(default = "relax_default")]
    pub relaxation: String,
    #[serde(default = "omega_default")]
    pub omega: f64,
    #[serde(default = "ctol_default")]
    pub tolerance: f64,
    #[serde(default = "iter_default")]
    pub max_iterations: usize,
    /// Extrapolate inputs linearly from the last two exchanges.
    #[serde(default)]
    pub extrapolate: bool,
    /// IQN-ILS (`relaxation = "iqn_ils"`): past macro steps whose secant columns are reused.
    #[serde(default = "reuse_default")]
    pub reuse: usize,
}

fn reuse_default() -> usize {
    8
}

fn scheme_default() -> String {
    "gauss_seidel_dem_first".into()
}
fn relax_default() -> String {
    "aitken".into()
}
fn omega_default() -> f64 {
    0.5
}
fn ctol_default() -> f64 {
    1e-6
}
fn iter_default() -> usize {
    10
}

impl Default for Coupling {
    fn default() -> Self {
        Coupling {
            scheme: scheme_default(),
            macro_step: None,
            relaxation: relax_default(),
            omega: omega_default(),
            tolerance: ctol_default(),
            max_iterations: iter_default(),
            extrapolate: false,
            reuse: reuse_default(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output folder (relative to the working directory).
    #[serde(default = "out_default")]
    pub dir: String,
    /// Interval of VTK snapshots \[s\] (0 = none).
    #[serde(default = "vtk_default", deserialize_with = "u::time")]
    pub vtk_interval: f64,
    /// Interval of time-series rows \[s\].
    #[serde(default = "series_default", deserialize_with = "u::time")]
    pub series_interval: f64,
    /// Times of the temperature/porosity snapshot plots \[s\].
    #[serde(default)]
    pub snapshot_times: Vec<f64>,
    /// Wall time between checkpoints \[s\] (`"10 min"`); one is also written at the start,
    /// at the end and on SIGINT/SIGTERM.
    #[serde(default = "checkpoint_default", deserialize_with = "u::time")]
    pub checkpoint_interval: f64,
}

fn checkpoint_default() -> f64 {
    600.0
}

fn out_default() -> String {
    "out".into()
}
fn vtk_default() -> f64 {
    0.05
}
fn series_default() -> f64 {
    0.005
}

impl Default for Output {
    fn default() -> Self {
        Output {
            dir: out_default(),
            vtk_interval: vtk_default(),
            series_interval: series_default(),
            snapshot_times: Vec::new(),
            checkpoint_interval: checkpoint_default(),
        }
    }
}

impl Scene {
    /// Parse a scene from TOML text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Scene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            file: u::quote(file),
            message: u::toml_message(text, &e),
        })?;
        scene.validate(file)?;
        Ok(scene)
    }

    /// Read and validate a scene file. A relative bed file path is resolved against the
    /// scene file's folder.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            file: file.clone(),
            source,
        })?;
        let mut scene = Scene::from_toml(&text, &file)?;
        if let Bed::File { path: bed } = &mut scene.particles.bed {
            if Path::new(bed.as_str()).is_relative() {
                let dir = path.parent().unwrap_or(Path::new("."));
                *bed = dir.join(bed.as_str()).display().to_string();
            }
            if !Path::new(bed.as_str()).is_file() {
                return Err(SceneError::Invalid {
                    file,
                    key: "particles.bed.path".into(),
                    value: format!("\"{bed}\""),
                    why: "no such file (a relative path is read from the scene file's folder)"
                        .into(),
                });
            }
        }
        Ok(scene)
    }

    /// The scene as TOML (what an FMU carries in its resources).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scene always serialises")
    }

    /// Checks that serde cannot express, all before anything is allocated or run: every
    /// number finite and in its physical range, counts multiplied without overflow, the
    /// memory the run needs against the machine's, and no value that would make a run hang.
    /// The first problem is returned, naming the file, the key and the value.
    pub fn validate(&self, file: &str) -> Result<(), SceneError> {
        Check {
            file: &u::quote(file),
        }
        .scene(self)
    }
    /// Largest particle diameter \[m\].
    pub fn max_diameter(&self) -> f64 {
        self.particles
            .size_distribution
            .iter()
            .map(|p| p[0])
            .fold(self.particles.diameter, f64::max)
    }

    /// The bottom inflow's (temperature \[K\], superficial velocity u_bg \[m/s\]), if z_min is
    /// an inflow.
    pub fn inflow(&self) -> Option<(f64, f64)> {
        match &self.gas.boundaries.z_min {
            Boundary::Inflow {
                velocity,
                temperature,
            } => Some((*temperature, velocity[2])),
            _ => None,
        }
    }

    /// Gas density at temperature `t` \[kg/m3\]: the ideal gas at the scene's pressure, or the
    /// constant one.
    pub fn gas_density(&self, t: f64) -> f64 {
        match self.gas.model {
            FluidModel::ConstantDensity => self.gas.density.unwrap_or(1.0),
            FluidModel::IdealGas => {
                self.gas.pressure * self.gas.molar_mass / (crate::properties::R_GAS * t)
            }
        }
    }

    /// Macro (communication) step \[s\]: the scene's, or one fluid step.
    pub fn macro_step(&self) -> f64 {
        self.coupling.macro_step.unwrap_or(self.time.dt_fluid)
    }
}
