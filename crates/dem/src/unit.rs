//! `DemUnit`: the DEM as an FMI 2.0 co-simulation unit (`hotbed_dem`).
//!
//! * instantiate: reads `<resources>/scene.toml`; the bed is `<resources>/bed.dat`
//!   ([`super::BED_RESOURCE`]) when present, else it is built from the scene (a `Fill` bed is
//!   settled then, which may take long: the exporter ships a settled bed).
//! * Inputs (blocks, one value per cell, grid order): `u_gas_x/y/z` \[m/s\], `p_gas` \[Pa\],
//!   `T_gas` \[K\], `rho_gas` \[kg/m3\]; they start at `<resources>/start_inputs.bin` when the
//!   FMU ships it (the gas unit's initial fields, [`hotbed_model::start_values`]), else uniform at the
//!   scene's gas state.
//! * Outputs: the coupling blocks `porosity`, `beta`, `alpha_x/y/z`, `heat_source`, `heat_coeff`
//!   (see [`super::coupling`]) and the scalars `n_particles`, `kinetic_energy` \[J\],
//!   `mean_particle_temperature` \[K\], `particle_enthalpy` \[J\], `max_overlap_ratio` \[-\].
//!   They are computed from the initial bed at exit_initialization (for the scene's macro step,
//!   the DefaultExperiment stepSize) and after every step for the size of that step: the heat
//!   rates are exponential-exact for the step the master takes (see [`DemUnit`]'s `do_step`).
//! * Fixed parameters: gas `gas_viscosity`, `gas_conductivity`, `gas_cp`; contact `k_n`, `k_t`,
//!   `e_n`, `beta_0`, `friction`; `particle_cp`; `output_dir` (String; empty = no snapshots) and
//!   `vtk_interval` \[s\] (0 = none): legacy VTK particle snapshots `dem_NNNNN.vtk`.
//! * A bad input (NaN; a density or temperature <= 0), a step that is not a whole number of DEM
//!   steps, an overlap beyond 5 % of d or a particle leaving the box refuse the step with an error
//!   naming the field and cell or the particle and time; the state is restored from a copy.

use super::bed::{build_bed_resumable, load_bed, BED_RESOURCE};
use super::contact::ContactModel;
use super::coupling::{DemFields, GasFields};
use super::linear_spring::LinearSpringDashpot;
use super::solver::DemSolver;
use super::vtk::write_vtk;
use fmi2_shell::{Causality, Log, Unit, UnitResult, VarSpec, VarTable, VarType, Variability};
use hotbed_model::interface::{
    self, DemToGas, GasToDem, SharedProperty, Start, DEM_TO_GAS, GAS_TO_DEM,
};
use hotbed_model::scene::Scene;
use hotbed_stages::Stage;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

// The table's layout (declaration order): the coupling blocks of hotbed_model::interface
// (inputs GasToDem, outputs DemToGas), n_particles, the scalars, the parameters, output_dir,
// vtk_interval. [`Var`] names each entry; only `Var::of` and `Var::index` know the offsets.
const N_IN: usize = GAS_TO_DEM.len();
const OUT0: usize = N_IN;
const N_PARTICLES: usize = OUT0 + DEM_TO_GAS.len();
const SCALAR0: usize = N_PARTICLES + 1;
const PARAM0: usize = SCALAR0 + Scalar::ALL.len();
const OUTPUT_DIR: usize = PARAM0 + PARAM_NAMES.len();
const VTK_INTERVAL: usize = OUTPUT_DIR + 1;

/// The unit's scalar outputs, in table order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    KineticEnergy,
    MeanParticleTemperature,
    ParticleEnthalpy,
    MaxOverlapRatio,
}

impl Scalar {
    pub const ALL: [Scalar; 4] = [
        Scalar::KineticEnergy,
        Scalar::MeanParticleTemperature,
        Scalar::ParticleEnthalpy,
        Scalar::MaxOverlapRatio,
    ];
    /// Name, description, unit.
    const fn spec(self) -> (&'static str, &'static str, &'static str) {
        match self {
            Scalar::KineticEnergy => ("kinetic_energy", "Particle kinetic energy", "J"),
            Scalar::MeanParticleTemperature => (
                "mean_particle_temperature",
                "Mean particle temperature",
                "K",
            ),
            Scalar::ParticleEnthalpy => ("particle_enthalpy", "sum m_a Cp_p T_a", "J"),
            Scalar::MaxOverlapRatio => ("max_overlap_ratio", "Largest overlap / d", ""),
        }
    }
}

/// The fixed parameters, in `PARAM_NAMES` order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    GasViscosity,
    GasConductivity,
    GasCp,
    KN,
    KT,
    EN,
    Beta0,
    Friction,
    ParticleCp,
}

impl Parameter {
    pub const ALL: [Parameter; 9] = [
        Parameter::GasViscosity,
        Parameter::GasConductivity,
        Parameter::GasCp,
        Parameter::KN,
        Parameter::KT,
        Parameter::EN,
        Parameter::Beta0,
        Parameter::Friction,
        Parameter::ParticleCp,
    ];
}

/// A variable of the unit by what it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Var {
    Input(GasToDem),
    Output(DemToGas),
    NParticles,
    Scalar(Scalar),
    Param(Parameter),
    OutputDir,
    VtkInterval,
}

impl Var {
    /// The variable at table index `k`.
    fn of(k: usize) -> Option<Var> {
        Some(if k < OUT0 {
            Var::Input(GasToDem::from_index(k)?)
        } else if k < N_PARTICLES {
            Var::Output(DemToGas::from_index(k - OUT0)?)
        } else if k == N_PARTICLES {
            Var::NParticles
        } else if k < PARAM0 {
            Var::Scalar(Scalar::ALL[k - SCALAR0])
        } else if k < OUTPUT_DIR {
            Var::Param(Parameter::ALL[k - PARAM0])
        } else if k == OUTPUT_DIR {
            Var::OutputDir
        } else if k == VTK_INTERVAL {
            Var::VtkInterval
        } else {
            return None;
        })
    }
}

/// A fixed parameter and the range it must lie in.
struct Param {
    name: &'static str,
    description: &'static str,
    unit: &'static str,
    /// Lower bound (excluded unless `min_included`) and upper bound (included).
    min: f64,
    min_included: bool,
    max: f64,
}

const fn positive(name: &'static str, description: &'static str, unit: &'static str) -> Param {
    Param {
        name,
        description,
        unit,
        min: 0.0,
        min_included: false,
        max: f64::INFINITY,
    }
}

const fn shared(p: SharedProperty) -> Param {
    let s = p.spec();
    positive(s.name, s.description, s.unit)
}

/// Fixed parameters: the shared gas properties (named as in the gas unit), then the DEM's own,
/// each with its range (checked by name at initialisation, not by position).
const PARAM_NAMES: [Param; 9] = [
    shared(SharedProperty::Viscosity),
    shared(SharedProperty::Conductivity),
    shared(SharedProperty::HeatCapacity),
    positive("k_n", "Normal spring stiffness", "N/m"),
    positive("k_t", "Tangential spring stiffness", "N/m"),
    Param {
        max: 1.0,
        ..positive("e_n", "Normal restitution coefficient", "")
    },
    Param {
        max: 1.0,
        ..positive("beta_0", "Tangential restitution coefficient", "")
    },
    Param {
        min_included: true,
        ..positive("friction", "Coulomb friction coefficient", "")
    },
    positive("particle_cp", "Particle heat capacity Cp_p", "J/(kg.K)"),
];

impl Param {
    fn check(&self, v: f64) -> Result<(), String> {
        let above = v > self.min || (self.min_included && v == self.min);
        if v.is_finite() && above && v <= self.max {
            return Ok(());
        }
        Err(format!(
            "parameter {} = {v} is out of range: must lie in {}{}, {}]",
            self.name,
            if self.min_included { "[" } else { "(" },
            self.min,
            self.max
        ))
    }
}

/// Everything that changes while the unit runs: the FMU state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DemCore {
    pub solver: DemSolver,
    pub inputs: GasFields,
    pub outputs: DemFields,
    /// Parameter values in `PARAM_NAMES` order.
    pub params: [f64; 9],
    pub output_dir: String,
    pub vtk_interval: f64,
    pub time: f64,
    pub initialized: bool,
    pub next_vtk: f64,
    pub vtk_count: u32,
    /// The communication step the published heat fields (and the solver's heat rates) are
    /// exponential-exact for \[s\]: the scene's macro step until the first step, then the last
    /// step taken.
    pub outputs_dt: f64,
}

pub struct DemUnit {
    table: VarTable,
    scene: Scene,
    scene_text: String,
    core: DemCore,
    initial: DemCore,
    /// The coming step's noSetFMUStatePriorToCurrentPoint: when true no rollback copy of the
    /// state is taken (a full copy per step cost ~5 % of a coupled run).
    no_set_prior: bool,
    /// fmi2SetupExperiment's start and stop time (the VTK cadence is checked against them).
    start_time: f64,
    stop_time: Option<f64>,
}

/// The coupling inputs in table order.
pub const INPUT_FIELDS: [&str; N_IN] = interface::names(&GAS_TO_DEM);
/// The coupling output fields in table order.
pub const OUTPUT_FIELDS: [&str; 7] = interface::names(&DEM_TO_GAS);

/// The variable table. With `per_cell` the input blocks carry `start` element by element (the
/// gas's initial fields, see [`hotbed_model::start_values`]), else the uniform value of cell 0.
fn table(
    cells: usize,
    scene: &Scene,
    start: &GasFields,
    per_cell: bool,
    params: &[f64; 9],
) -> VarTable {
    use Causality::*;
    use Variability::*;
    let mut v = Vec::new();
    for (f, s) in start.blocks() {
        let s = if per_cell {
            Start::PerCell(s.clone())
        } else {
            Start::Uniform(s[0])
        };
        v.push(interface::var_spec(f.spec(), Input, s, cells));
    }
    for f in DemToGas::ALL {
        v.push(interface::var_spec(f.spec(), Output, Start::None, cells));
    }
    v.push(VarSpec {
        name: "n_particles".into(),
        description: "Number of particles".into(),
        causality: Output,
        variability: Discrete,
        ty: VarType::Integer { start: None },
        len: 1,
    });
    for (n, d, u) in Scalar::ALL.map(Scalar::spec) {
        v.push(VarSpec::real(n, d, Output, Continuous, None, u, 1));
    }
    for (k, p) in PARAM_NAMES.iter().enumerate() {
        v.push(VarSpec::real(
            p.name,
            p.description,
            Parameter,
            Fixed,
            Some(params[k]),
            p.unit,
            1,
        ));
    }
    v.push(VarSpec::string_parameter(
        "output_dir",
        "Folder for particle VTK snapshots (empty = none)",
        "",
    ));
    v.push(VarSpec::real(
        "vtk_interval",
        "Interval of particle snapshots (0 = none)",
        Parameter,
        Fixed,
        Some(scene.output.vtk_interval),
        "s",
        1,
    ));
    VarTable { vars: v }
}

/// Start gas fields from the scene.
fn start_inputs(scene: &Scene) -> GasFields {
    let g = &scene.gas;
    let rho = scene.gas_density(g.temperature);
    GasFields::uniform(
        scene.domain.grid().cells(),
        g.initial_velocity,
        g.pressure,
        g.temperature,
        rho,
        g.viscosity,
        g.conductivity,
        g.cp,
    )
    .with_properties(g.properties, g.temperature)
}

impl DemUnit {
    /// Build a unit from a scene and (optionally) a bed file; `resources` resolves `Bed::File`.
    pub fn from_scene(
        scene: Scene,
        scene_text: String,
        resources: Option<&Path>,
        log: &Log,
    ) -> UnitResult<DemUnit> {
        let bed_file = resources.map(|r| r.join(BED_RESOURCE));
        let particles = match &bed_file {
            Some(f) if f.exists() => {
                log.event(&format!("loading the bed {}", f.display()));
                load_bed(f).map_err(|e| e.to_string())?
            }
            _ => build_bed_resumable(&scene, resources, None, &|m| log.event(m))
                .map_err(|e| e.to_string())?,
        };
        let solver = DemSolver::new(&scene, particles).map_err(|e| e.to_string())?;
        for w in &solver.warnings {
            log.warning(w);
        }
        let cells = scene.domain.grid().cells();
        let mut inputs = start_inputs(&scene);
        let shipped = hotbed_model::start_values::load(resources, &INPUT_FIELDS, cells)?;
        let per_cell = shipped.is_some();
        if let Some(mut f) = shipped {
            for g in GasToDem::ALL {
                inputs[g] = std::mem::take(&mut f[g as usize]);
            }
            inputs
                .validate(&scene.domain.grid())
                .map_err(|e| format!("start values of the coupling inputs: {e}"))?;
        }
        let sp = &scene.particles;
        let params = [
            scene.gas.viscosity,
            scene.gas.conductivity,
            scene.gas.cp,
            sp.k_n,
            sp.k_t(),
            sp.e_n,
            sp.beta_0,
            sp.friction,
            sp.cp,
        ];
        let table = table(cells, &scene, &inputs, per_cell, &params);
        let mut core = DemCore {
            solver,
            inputs,
            outputs: DemFields::empty(cells),
            params,
            output_dir: String::new(),
            vtk_interval: scene.output.vtk_interval,
            time: 0.0,
            initialized: false,
            next_vtk: 0.0,
            vtk_count: 0,
            outputs_dt: scene.macro_step(),
        };
        core.outputs = core
            .solver
            .coupling_fields(&core.inputs, scene.macro_step());
        Ok(DemUnit {
            table,
            scene,
            scene_text,
            initial: core.clone(),
            core,
            no_set_prior: false,
            start_time: 0.0,
            stop_time: None,
        })
    }

    /// The solver (particles, lists) for inspection. In a decomposed run
    /// ([`crate::cluster`]) its particles may be behind the ranks': see
    /// [`DemUnit::solver_now`].
    pub fn solver(&self) -> &DemSolver {
        &self.core.solver
    }

    /// The solver brought up to the ranks of a decomposed run first.
    pub fn solver_now(&mut self) -> &DemSolver {
        crate::cluster::refresh(&mut self.core.solver);
        &self.core.solver
    }

    fn input_mut(&mut self, var: usize) -> Option<&mut Vec<f64>> {
        match Var::of(var)? {
            Var::Input(f) => Some(&mut self.core.inputs[f]),
            _ => None,
        }
    }

    fn block(&self, var: usize) -> Option<&[f64]> {
        match Var::of(var)? {
            Var::Input(f) => Some(&self.core.inputs[f]),
            Var::Output(f) => Some(&self.core.outputs[f]),
            _ => None,
        }
    }

    fn write_snapshots(&mut self) -> UnitResult {
        let c = &mut self.core;
        if c.output_dir.is_empty() || c.vtk_interval.is_nan() || c.vtk_interval <= 0.0 {
            return Ok(());
        }
        let dir = PathBuf::from(&c.output_dir);
        if c.time + 1e-12 >= c.next_vtk {
            // A cadence that cannot advance (1e-300 s) is refused, not looped over below.
            fmi2_shell::cadence::check_skip(
                "vtk_interval",
                c.vtk_interval,
                c.next_vtk,
                c.time + 1e-12,
            )?;
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let f = dir.join(format!("dem_{:05}.vtk", c.vtk_count));
            crate::cluster::refresh(&mut c.solver);
            write_vtk(&f, &c.solver.particles, c.time)?;
            c.vtk_count += 1;
            while c.next_vtk <= c.time + 1e-12 {
                c.next_vtk += c.vtk_interval;
            }
        }
        Ok(())
    }
}

impl Unit for DemUnit {
    const MODEL_IDENTIFIER: &'static str = "hotbed_dem";
    type State = DemCore;

    fn instantiate(resources: Option<&Path>, log: &Log) -> UnitResult<Self> {
        let res = resources.ok_or("the DEM unit needs its resources folder (scene.toml)")?;
        let path = res.join("scene.toml");
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let scene = Scene::load(&path).map_err(|e| e.to_string())?;
        DemUnit::from_scene(scene, text, Some(res), log)
    }

    fn variables(&self) -> &VarTable {
        &self.table
    }

    fn guid(&self) -> String {
        self.table.guid(&self.scene_text)
    }

    fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> UnitResult {
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(())
    }

    fn exit_initialization(&mut self, log: &Log) -> UnitResult {
        let c = &mut self.core;
        let [mu, k_f, cp, k_n, k_t, e_n, beta_0, friction, cp_p] = c.params;
        for (p, v) in PARAM_NAMES.iter().zip(c.params) {
            p.check(v)?;
        }
        // Snapshots are only written with an output_dir (an interval <= 0 or NaN: none).
        if !c.output_dir.is_empty() && c.vtk_interval > 0.0 {
            fmi2_shell::cadence::check_interval(
                "vtk_interval",
                c.vtk_interval,
                self.start_time,
                self.stop_time,
            )?;
        }
        c.inputs.mu = mu;
        c.inputs.k_f = k_f;
        c.inputs.cp = cp;
        let mut params = c.solver.params.clone();
        params.contact = ContactModel::new(
            self.scene.particles.tangential,
            LinearSpringDashpot::new(k_n, k_t, e_n, beta_0, friction)
                .with_wall_friction(self.scene.particles.wall_friction_for(friction)),
        );
        params.cp = cp_p;
        let kernel = c.solver.kernel.clone();
        let particles = c.solver.particles.clone();
        let mut solver =
            DemSolver::with_params(params, particles, kernel).map_err(|e| e.to_string())?;
        solver.skips = self.scene.particles.skips;
        for w in &solver.warnings {
            log.warning(w);
        }
        c.solver = solver;
        c.inputs
            .validate(&self.scene.domain.grid())
            .map_err(|e| e.to_string())?;
        c.outputs = c.solver.coupling_fields(&c.inputs, self.scene.macro_step());
        c.outputs_dt = self.scene.macro_step();
        c.initialized = true;
        c.next_vtk = c.time;
        self.write_snapshots()
    }

    fn get_real(&self, var: usize, start: usize, out: &mut [f64]) -> UnitResult {
        let c = &self.core;
        // From the ranks of a decomposed run while the particles are on them (the same bits).
        let sums = || crate::cluster::scalars(&c.solver);
        let scalar = match Var::of(var) {
            Some(Var::Scalar(Scalar::KineticEnergy)) => Some(sums()[0]),
            Some(Var::Scalar(Scalar::MeanParticleTemperature)) => Some(sums()[1]),
            Some(Var::Scalar(Scalar::ParticleEnthalpy)) => Some(sums()[2]),
            Some(Var::Scalar(Scalar::MaxOverlapRatio)) => Some(c.solver.max_overlap_ratio),
            Some(Var::VtkInterval) => Some(c.vtk_interval),
            Some(Var::Param(p)) => Some(c.params[p as usize]),
            _ => None,
        };
        if let Some(s) = scalar {
            if start != 0 || out.len() != 1 {
                return Err(format!("{} is a scalar", self.table.vars[var].name));
            }
            out[0] = s;
            return Ok(());
        }
        let b = self
            .block(var)
            .ok_or_else(|| format!("variable {var} is not a Real variable of this unit"))?;
        let src = b.get(start..start + out.len()).ok_or_else(|| {
            format!(
                "{}: elements {start}..{} outside 0..{}",
                self.table.vars[var].name,
                start + out.len(),
                b.len()
            )
        })?;
        out.copy_from_slice(src);
        Ok(())
    }

    fn set_real(&mut self, var: usize, start: usize, values: &[f64]) -> UnitResult {
        let initialized = self.core.initialized;
        let name = self
            .table
            .vars
            .get(var)
            .map(|v| v.name.clone())
            .unwrap_or_default();
        let var_is = Var::of(var);
        if let Some(Var::Param(_) | Var::VtkInterval) = var_is {
            if initialized {
                return Err(format!(
                    "{name} is a fixed parameter: set it before initialization"
                ));
            }
            if start != 0 || values.len() != 1 {
                return Err(format!("{name} is a scalar"));
            }
            match var_is {
                Some(Var::Param(p)) => self.core.params[p as usize] = values[0],
                _ => self.core.vtk_interval = values[0],
            }
            return Ok(());
        }
        let b = self
            .input_mut(var)
            .ok_or_else(|| format!("{name} is not an input of this unit"))?;
        let n = b.len();
        let dst = b.get_mut(start..start + values.len()).ok_or_else(|| {
            format!(
                "{name}: elements {start}..{} outside 0..{n}",
                start + values.len()
            )
        })?;
        dst.copy_from_slice(values);
        Ok(())
    }

    fn get_integer(&self, var: usize, start: usize, out: &mut [i32]) -> UnitResult {
        if Var::of(var) != Some(Var::NParticles) || start != 0 || out.len() != 1 {
            return Err(format!(
                "variable {var} is not an Integer scalar of this unit"
            ));
        }
        out[0] = self.core.solver.len() as i32;
        Ok(())
    }

    fn get_string(&self, var: usize) -> UnitResult<String> {
        if Var::of(var) != Some(Var::OutputDir) {
            return Err(format!(
                "variable {var} is not a String variable of this unit"
            ));
        }
        Ok(self.core.output_dir.clone())
    }

    fn set_string(&mut self, var: usize, value: &str) -> UnitResult {
        if Var::of(var) != Some(Var::OutputDir) {
            return Err(format!(
                "variable {var} is not a String variable of this unit"
            ));
        }
        if self.core.initialized {
            return Err("output_dir is a fixed parameter: set it before initialization".into());
        }
        self.core.output_dir = value.to_string();
        Ok(())
    }

    fn time(&self) -> f64 {
        self.core.time
    }

    fn internal_step(&self) -> Option<f64> {
        Some(self.core.solver.params.dt)
    }

    /// One communication step. The particle heat exchange over `h` uses the heat rates of the
    /// published `heat_source` / `heat_coeff` (the ones the gas was given), so the gas and the
    /// particles exchange the same energy whatever `h`. Those rates are exponential-exact for
    /// `outputs_dt`, the size of the previous step (the DefaultExperiment stepSize before the
    /// first): a master keeping its step size gets exact rates from its first (or second)
    /// step on; the first step after a change of size keeps the previous rates if they cannot
    /// overshoot, else it is refused with the reason. After the step the outputs are rebuilt
    /// for `h`.
    fn do_step(&mut self, t: f64, h: f64, _log: &Log) -> UnitResult {
        if !self.core.initialized {
            return Err("do_step before exit_initialization".into());
        }
        let grid = self.scene.domain.grid();
        self.core
            .inputs
            .validate(&grid)
            .map_err(|e| e.to_string())?;
        // The rollback copy, unless the master promised never to go back (then an error leaves
        // the particles part-way, which FMI 2.0 allows after fmi2Error).
        let backup = (!self.no_set_prior).then(|| {
            hotbed_stages::time(Stage::StateBackup, || {
                // A decomposed run's particles are on its ranks: the copy needs them.
                crate::cluster::refresh(&mut self.core.solver);
                self.core.clone()
            })
        });
        let c = &mut self.core;
        if (h - c.outputs_dt).abs() > 1e-9 * h {
            crate::cluster::refresh(&mut c.solver);
            // Rates built for outputs_dt used over h: the fraction of the particle-gas
            // temperature difference closed in one step must stay <= 1 (no overshoot).
            let p = &c.solver.particles;
            let cp = c.solver.params.cp;
            let worst = c
                .solver
                .heat_rate
                .iter()
                .zip(&p.mass)
                .map(|(r, m)| r * h / (m * cp))
                .fold(0.0, f64::max);
            if worst > 1.0 {
                return Err(format!(
                    "communication step {h} s: the published heat fields are built for steps \
                     of {} s; over {h} s the particles would overshoot the gas temperature \
                     (factor {worst:.3} > 1): change the step size gradually",
                    c.outputs_dt
                ));
            }
        }
        // SIGINT / SIGTERM while a long step runs: it ends part-way, restored below.
        let stop = || {
            fmi2_shell::stop::requested().map(|sig| {
                format!(
                    "interrupted by {}: the step {t} + {h} s stopped",
                    fmi2_shell::stop::name(sig)
                )
            })
        };
        // On the ranks of a decomposed run if this process installed them (the same bits).
        let mut r = crate::cluster::advance(&mut c.solver, h, Some(&c.inputs), &stop)
            .map_err(|e| e.to_string());
        if r.is_ok() {
            c.outputs = c.solver.coupling_fields(&c.inputs, h);
            c.outputs_dt = h;
            c.time = t + h;
            r = hotbed_stages::time(Stage::Snapshots, || self.write_snapshots());
        }
        if r.is_err() {
            if let Some(b) = backup {
                self.core = b;
            }
        }
        r
    }

    fn set_no_set_prior(&mut self, no_set_prior: bool) {
        self.no_set_prior = no_set_prior;
    }

    fn reset(&mut self, _log: &Log) -> UnitResult {
        self.core = self.initial.clone();
        self.start_time = 0.0;
        self.stop_time = None;
        Ok(())
    }

    fn save_state(&self) -> DemCore {
        let mut core = self.core.clone();
        // A decomposed run's particles come from its ranks (the threaded state's bytes).
        if let Some(s) = crate::cluster::collected(&self.core.solver) {
            core.solver = s;
        }
        core
    }

    fn restore_state(&mut self, state: &DemCore) -> UnitResult {
        if state.solver.len() != self.core.solver.len() {
            return Err("the saved state holds another number of particles".into());
        }
        self.core = state.clone();
        // Not in the serialized state: the scene's.
        let g = &self.scene.gas;
        self.core.inputs.properties = g.properties;
        self.core.inputs.t_ref = g.temperature;
        self.core.solver.skips = self.scene.particles.skips;
        Ok(())
    }
}
