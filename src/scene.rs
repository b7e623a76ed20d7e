//! Scene files: everything a run needs, in one TOML document read with serde.
//!
//! Both units and the master read the same scene. Each FMU carries its scene in
//! `resources/scene.toml`; the grid size and the scene are structural (fixed at export).
//! Quantities may carry units (`diameter = "2 mm"`), see [`crate::units`].
//! Unknown keys are errors: a typo never passes silently.

use crate::grid::Grid;
use crate::units as u;
use serde::{Deserialize, Serialize};
use std::path::Path;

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
    pub cells: [usize; 3],
}

impl Domain {
    pub fn grid(&self) -> Grid {
        Grid::new(self.cells, [self.lx, self.ly, self.lz])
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
    #[serde(default)]
    pub initial_velocity: [f64; 3],
    /// Solve the energy equation. An isothermal scene skips it.
    #[serde(default = "yes")]
    pub energy: bool,
    /// Gravity vector \[m/s2\].
    #[serde(default = "earth")]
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
    pub span_a: [f64; 2],
    pub span_b: [f64; 2],
    /// Influx velocity \[m/s\] and temperature \[K\] before `switch_time`.
    pub velocity: [f64; 3],
    #[serde(deserialize_with = "u::temperature")]
    pub temperature: f64,
    /// Time of the switch \[s\] (0.18 s in the seed).
    #[serde(deserialize_with = "u::time")]
    pub switch_time: f64,
    /// Influx after the switch (the background gas).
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

/// Drag closure for beta.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// Ergun (eps < 0.8) / Wen-Yu (eps >= 0.8), seed Eq. 4.
    #[default]
    ErgunWenYu,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Particle diameter \[m\] (monodisperse); see `size_distribution` for polydisperse beds.
    #[serde(deserialize_with = "u::length")]
    pub diameter: f64,
    /// Optional polydisperse mix: (diameter \[m\], number fraction).
    #[serde(default)]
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

impl Particles {
    /// k_t from the seed's relation: 2/7 k_n (pi^2 + ln^2 beta_0)/(pi^2 + ln^2 e_n), unless given.
    pub fn k_t(&self) -> f64 {
        self.k_t.unwrap_or_else(|| {
            let pi2 = std::f64::consts::PI.powi(2);
            2.0 / 7.0 * self.k_n * (pi2 + self.beta_0.ln().powi(2)) / (pi2 + self.e_n.ln().powi(2))
        })
    }
}

/// Initial particle arrangement.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Bed {
    /// Fill the box bottom to `height` with a jittered lattice and settle it under gravity
    /// (cached in the FMU's resources when exported).
    Fill {
        #[serde(deserialize_with = "u::length")]
        height: f64,
        /// Seed of the jitter.
        #[serde(default)]
        seed: u64,
        /// Settling time \[s\].
        #[serde(default = "settle_default", deserialize_with = "u::time")]
        settle_time: f64,
    },
    /// A primitive cubic array of `count` spheres with centre spacing `spacing`, starting at
    /// `origin` (the lower corner of the first sphere's cube).
    CubicLattice {
        count: [usize; 3],
        #[serde(deserialize_with = "u::length")]
        spacing: f64,
        origin: [f64; 3],
    },
    /// A bed saved earlier (`hotbed bed save`), relative to the scene file.
    File { path: String },
}

fn settle_default() -> f64 {
    0.3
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
    /// Iterative coupling: relaxation ("constant" or "aitken"), factor, tolerance, iteration limit.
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
        }
    }
}

impl Scene {
    /// Parse a scene from TOML text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Scene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        scene.validate(file)?;
        Ok(scene)
    }

    /// Read and validate a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            file: file.clone(),
            source,
        })?;
        Scene::from_toml(&text, &file)
    }

    /// The scene as TOML (what an FMU carries in its resources).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scene always serialises")
    }

    /// Checks that serde cannot express: signs, ranges, and that the grid fits the box.
    // `!(x > 0.0)` on purpose: it rejects NaN too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self, file: &str) -> Result<(), SceneError> {
        let bad = |key: &str, value: String, why: &str| {
            Err(SceneError::Invalid {
                file: file.to_string(),
                key: key.to_string(),
                value,
                why: why.to_string(),
            })
        };
        let positive = [
            ("time.t_end", self.time.t_end),
            ("time.dt_fluid", self.time.dt_fluid),
            ("domain.lx", self.domain.lx),
            ("domain.ly", self.domain.ly),
            ("domain.lz", self.domain.lz),
            ("gas.viscosity", self.gas.viscosity),
            ("gas.conductivity", self.gas.conductivity),
            ("gas.cp", self.gas.cp),
            ("gas.molar_mass", self.gas.molar_mass),
            ("gas.pressure", self.gas.pressure),
            ("gas.temperature", self.gas.temperature),
            ("particles.diameter", self.particles.diameter),
            ("particles.density", self.particles.density),
            ("particles.cp", self.particles.cp),
            ("particles.temperature", self.particles.temperature),
            ("particles.k_n", self.particles.k_n),
            ("particles.kernel_width", self.particles.kernel_width),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v.to_string(), "must be a positive number");
            }
        }
        if self.time.dem_substeps == 0 {
            return bad("time.dem_substeps", "0".into(), "must be at least 1");
        }
        for (a, n) in self.domain.cells.iter().enumerate() {
            if *n == 0 {
                return bad(
                    &format!("domain.cells[{a}]"),
                    "0".into(),
                    "a grid needs at least one cell along every axis",
                );
            }
        }
        let d_max = self.max_diameter();
        let dx = self.domain.grid().dx();
        let ls = [self.domain.lx, self.domain.ly, self.domain.lz];
        for a in 0..3 {
            if d_max > ls[a] {
                return bad(
                    &format!("domain.{}", ["lx", "ly", "lz"][a]),
                    ls[a].to_string(),
                    &format!("the box is narrower than a particle (d = {d_max} m)"),
                );
            }
        }
        // CFD-DEM volume averaging needs cells larger than a particle.
        for a in 0..3 {
            if dx[a] < d_max {
                return bad(
                    &format!("domain.cells[{a}]"),
                    self.domain.cells[a].to_string(),
                    &format!(
                        "the grid does not fit the box: cells of {:.4} m along {} are smaller than a particle (d = {d_max} m)",
                        dx[a],
                        ["x", "y", "z"][a]
                    ),
                );
            }
        }
        for (key, v) in [
            ("particles.e_n", self.particles.e_n),
            ("particles.beta_0", self.particles.beta_0),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return bad(
                    key,
                    v.to_string(),
                    "a restitution coefficient lies in (0, 1]",
                );
            }
        }
        if !(self.particles.friction >= 0.0) {
            return bad(
                "particles.friction",
                self.particles.friction.to_string(),
                "must be >= 0",
            );
        }
        for (n, [d, f]) in self.particles.size_distribution.iter().enumerate() {
            if !(*d > 0.0) {
                return bad(
                    &format!("particles.size_distribution[{n}][0]"),
                    d.to_string(),
                    "a diameter must be positive",
                );
            }
            if !(*f >= 0.0) {
                return bad(
                    &format!("particles.size_distribution[{n}][1]"),
                    f.to_string(),
                    "a number fraction must be >= 0",
                );
            }
        }
        if self.gas.model == FluidModel::ConstantDensity && self.gas.density.is_none() {
            return bad(
                "gas.density",
                "(missing)".into(),
                "a constant-density fluid needs its density",
            );
        }
        if let Some(h) = self.coupling.macro_step {
            let r = h / self.time.dt_fluid;
            if !(h > 0.0) || (r - r.round()).abs() > 1e-9 * r.max(1.0) || r.round() < 1.0 {
                return bad(
                    "coupling.macro_step",
                    h.to_string(),
                    &format!(
                        "must be a whole multiple of time.dt_fluid = {}",
                        self.time.dt_fluid
                    ),
                );
            }
        }
        for (n, noz) in self.gas.nozzles.iter().enumerate() {
            let faces = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];
            if let Some(f) = faces.iter().position(|f| *f == noz.face) {
                // Tangential axes of the face, in (a, b) order.
                let (ta, tb) = match f / 2 {
                    0 => (1, 2),
                    1 => (0, 2),
                    _ => (0, 1),
                };
                for (key, span, axis) in [("span_a", noz.span_a, ta), ("span_b", noz.span_b, tb)] {
                    if !(span[0] >= 0.0 && span[1] > span[0] && span[1] <= ls[axis] * (1.0 + 1e-12))
                    {
                        return bad(
                            &format!("gas.nozzles[{n}].{key}"),
                            format!("[{}, {}]", span[0], span[1]),
                            &format!("must be an interval inside [0, {}] m", ls[axis]),
                        );
                    }
                }
            }
            if !faces.contains(&noz.face.as_str()) {
                return bad(
                    &format!("gas.nozzles[{n}].face"),
                    format!("\"{}\"", noz.face),
                    "must be one of x_min, x_max, y_min, y_max, z_min, z_max",
                );
            }
        }
        Ok(())
    }

    /// Largest particle diameter \[m\].
    pub fn max_diameter(&self) -> f64 {
        self.particles
            .size_distribution
            .iter()
            .map(|p| p[0])
            .fold(self.particles.diameter, f64::max)
    }

    /// Macro (communication) step \[s\]: the scene's, or one fluid step.
    pub fn macro_step(&self) -> f64 {
        self.coupling.macro_step.unwrap_or(self.time.dt_fluid)
    }
}
