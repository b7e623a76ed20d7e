//! The gas solver as an FMI 2.0 co-simulation unit (`hotbed_gas`).
//!
//! Inputs (blocks of one value per interior cell, grid order): porosity, beta, alpha_x/y/z,
//! heat_source, heat_coeff; they start at `<resources>/start_inputs.bin` when the FMU ships it
//! (the DEM's initial fields, [`hotbed_model::start_values`]), else at porosity 1, no drag, no heat.
//! Outputs: u_gas_x/y/z (cell-centred interstitial velocity, the mean of
//! the cell's two faces), p_gas, T_gas, rho_gas, and scalars. The scene comes from
//! `<resources>/scene.toml`. A communication step must be a whole multiple of `dt_fluid`; inputs
//! are validated before stepping and a failed step leaves the state as it was.

use super::params::{self, Param};
use super::solver::{steps_in, DemFields, GasSolver, GasState, StepStats};
use super::vtk;
use fmi2_shell::{Causality, Log, Unit, UnitResult, VarSpec, VarTable, Variability};
use hotbed_model::interface::{self, DemToGas, GasToDem, Start, DEM_TO_GAS, GAS_TO_DEM};
use hotbed_model::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const N_INPUTS: usize = DEM_TO_GAS.len();
const OUT_FIELDS: [&str; 6] = interface::names(&GAS_TO_DEM);
const OUT_SCALARS: [(&str, &str, &str); 9] = [
    ("gas_mass", "total gas mass in the box", "kg"),
    ("gas_enthalpy", "total gas enthalpy sum cp eps rho T V", "J"),
    (
        "pressure_drop",
        "mean pressure of the bottom cell layer minus the top layer",
        "Pa",
    ),
    (
        "energy_iterations",
        "ICCG iterations of the last energy solve",
        "",
    ),
    (
        "momentum_iterations",
        "ICCG iterations of the last u*, v*, w* solves (sum)",
        "",
    ),
    (
        "pressure_iterations",
        "ICCG iterations of the last velocity-pressure loop (sum)",
        "",
    ),
    (
        "pressure_loops",
        "velocity-pressure iterations of the last fluid step",
        "",
    ),
    (
        "boundary_enthalpy_in",
        "net enthalpy into the gas through the box faces since t = 0",
        "J",
    ),
    (
        "boundary_heat_turnover",
        "heat carried through the box faces since t = 0, in or out, above the initial temperature",
        "J",
    ),
];
const V_OUT: usize = N_INPUTS;
const V_SCALAR: usize = V_OUT + OUT_FIELDS.len();
const V_PARAM: usize = V_SCALAR + OUT_SCALARS.len();

/// The unit's scalar outputs, in `OUT_SCALARS` order (value references after the fields).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    GasMass,
    GasEnthalpy,
    PressureDrop,
    EnergyIterations,
    MomentumIterations,
    PressureIterations,
    PressureLoops,
    BoundaryEnthalpyIn,
    BoundaryHeatTurnover,
}

impl Scalar {
    pub const ALL: [Scalar; 9] = [
        Scalar::GasMass,
        Scalar::GasEnthalpy,
        Scalar::PressureDrop,
        Scalar::EnergyIterations,
        Scalar::MomentumIterations,
        Scalar::PressureIterations,
        Scalar::PressureLoops,
        Scalar::BoundaryEnthalpyIn,
        Scalar::BoundaryHeatTurnover,
    ];
    /// The FMI name.
    pub const fn name(self) -> &'static str {
        OUT_SCALARS[self as usize].0
    }
}

/// A variable of the unit by what it is: the table's layout in one place, read by every
/// get and set (no offset arithmetic elsewhere).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Var {
    Input(DemToGas),
    Output(GasToDem),
    Scalar(Scalar),
    /// Row of the scene's parameter table.
    Param(usize),
    OutputDir,
}

/// The saved state of the unit: the solver state, the inputs and the output bookkeeping.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GasUnitState {
    pub gas: GasState,
    pub input: DemFields,
    pub last: StepStats,
    pub next_vtk: f64,
    pub vtk_index: usize,
}

pub struct GasUnit {
    scene: Scene,
    vars: VarTable,
    /// Parameter table of this scene (value references from `V_PARAM` on, then `output_dir`).
    params: Vec<Param>,
    gas: GasSolver,
    input: DemFields,
    /// The inputs' start values (fmi2Reset returns to them).
    start_input: DemFields,
    last: StepStats,
    vtk_interval: f64,
    output_dir: String,
    next_vtk: f64,
    vtk_index: usize,
    backup: Option<GasState>,
    /// fmi2SetupExperiment's start and stop time (the VTK cadence is checked against them).
    start_time: f64,
    stop_time: Option<f64>,
}

/// The coupling inputs in table order (value references of the input blocks).
pub const INPUT_FIELDS: [&str; N_INPUTS] = interface::names(&DEM_TO_GAS);
/// The output fields in table order.
pub const OUTPUT_FIELDS: [&str; 6] = OUT_FIELDS;

/// The variable table; `start` (the DEM's initial fields, see [`hotbed_model::start_values`]) gives
/// the input blocks per-element start values, else they start uniform (no particles). The
/// coupling blocks come from [`hotbed_model::interface`].
fn table(cells: usize, scene: &Scene, params: &[Param], start: Option<&DemFields>) -> VarTable {
    let mut vars = Vec::new();
    let empty = DemFields::empty(1);
    for f in DemToGas::ALL {
        let s = match start {
            Some(c) => Start::PerCell(c[f].clone()),
            None => Start::Uniform(empty[f][0]),
        };
        vars.push(interface::var_spec(f.spec(), Causality::Input, s, cells));
    }
    for f in &GAS_TO_DEM {
        vars.push(interface::var_spec(
            f,
            Causality::Output,
            Start::None,
            cells,
        ));
    }
    for (n, d, u) in OUT_SCALARS {
        vars.push(VarSpec::real(
            n,
            d,
            Causality::Output,
            Variability::Continuous,
            None,
            u,
            1,
        ));
    }
    for p in params {
        vars.push(VarSpec::real(
            &p.name,
            &p.description,
            Causality::Parameter,
            Variability::Fixed,
            Some((p.get)(scene)),
            p.unit,
            1,
        ));
    }
    vars.push(VarSpec {
        name: "output_dir".into(),
        description: "folder of the VTK snapshots (empty = none)".into(),
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        ty: fmi2_shell::VarType::String {
            start: Some(String::new()),
        },
        len: 1,
    });
    VarTable { vars }
}

impl GasUnit {
    /// Build from a scene (the in-process path; `instantiate` reads it from the resources).
    pub fn from_scene(scene: Scene) -> UnitResult<GasUnit> {
        GasUnit::with_start(scene, None)
    }

    /// Build from a scene with the coupling inputs starting at `start` (checked; the DEM's
    /// initial fields, see [`hotbed_model::start_values`]); `None`: no particles.
    pub fn with_start(scene: Scene, start: Option<DemFields>) -> UnitResult<GasUnit> {
        let gas = GasSolver::new(&scene).map_err(|e| e.to_string())?;
        let cells = gas.grid().cells();
        if let Some(c) = &start {
            c.validate(gas.grid())
                .map_err(|e| format!("start values of the coupling inputs: {e}"))?;
        }
        let params = params::table(&scene);
        Ok(GasUnit {
            vars: table(cells, &scene, &params, start.as_ref()),
            params,
            start_input: start.clone().unwrap_or_else(|| DemFields::empty(cells)),
            input: start.unwrap_or_else(|| DemFields::empty(cells)),
            vtk_interval: scene.output.vtk_interval,
            scene,
            gas,
            last: StepStats::default(),
            output_dir: String::new(),
            next_vtk: 0.0,
            vtk_index: 0,
            backup: None,
            start_time: 0.0,
            stop_time: None,
        })
    }
    /// The solver (read-only).
    pub fn solver(&self) -> &GasSolver {
        &self.gas
    }

    /// Value reference of `output_dir` (after the parameters).
    fn v_dir(&self) -> usize {
        V_PARAM + self.params.len()
    }

    /// What variable `var` of the table is.
    fn var(&self, var: usize) -> Option<Var> {
        Some(if var < V_OUT {
            Var::Input(DemToGas::from_index(var)?)
        } else if var < V_SCALAR {
            Var::Output(GasToDem::from_index(var - V_OUT)?)
        } else if var < V_PARAM {
            Var::Scalar(*Scalar::ALL.get(var - V_SCALAR)?)
        } else if var < self.v_dir() {
            Var::Param(var - V_PARAM)
        } else if var == self.v_dir() {
            Var::OutputDir
        } else {
            return None;
        })
    }

    fn set_parameter(&mut self, p: usize, v: f64) -> UnitResult {
        let par = &self.params[p];
        if self.gas.state().steps > 0 {
            return Err(format!(
                "parameter `{}` is fixed after the first step",
                par.name
            ));
        }
        par.check(v)?;
        let mut s = self.scene.clone();
        (par.set)(&mut s, v);
        if par.rebuild {
            self.gas =
                GasSolver::new(&s).map_err(|e| format!("parameter `{}` = {v}: {e}", par.name))?;
        }
        self.vtk_interval = s.output.vtk_interval;
        self.next_vtk = 0.0;
        self.scene = s;
        Ok(())
    }

    fn scalar(&self, k: Scalar) -> f64 {
        let st = &self.last;
        match k {
            Scalar::GasMass => self.gas.total_mass(),
            Scalar::GasEnthalpy => self.gas.total_enthalpy(),
            Scalar::PressureDrop => {
                let g = self.gas.grid();
                let p = self.gas.pressure();
                let layer = g.n[0] * g.n[1];
                let top = p[p.len() - layer..].iter().sum::<f64>();
                (p[..layer].iter().sum::<f64>() - top) / layer as f64
            }
            Scalar::EnergyIterations => st.energy.map_or(0, |e| e.iterations) as f64,
            Scalar::MomentumIterations => st
                .momentum
                .iter()
                .flatten()
                .map(|m| m.iterations)
                .sum::<usize>() as f64,
            Scalar::PressureIterations => st.pressure.iterations as f64,
            Scalar::PressureLoops => st.pressure_loops as f64,
            Scalar::BoundaryEnthalpyIn => self.gas.state().boundary_enthalpy,
            Scalar::BoundaryHeatTurnover => self.gas.state().boundary_turnover,
        }
    }

    fn write_vtk(&mut self, log: &Log) -> UnitResult {
        if self.vtk_interval <= 0.0 || self.output_dir.is_empty() {
            return Ok(());
        }
        let t = self.gas.time();
        let slack = 1e-9 * self.vtk_interval;
        if t + slack >= self.next_vtk {
            // A cadence that cannot advance (1e-300 s) is refused, not looped over below.
            fmi2_shell::cadence::check_skip(
                "vtk_interval",
                self.vtk_interval,
                self.next_vtk,
                t + slack,
            )?;
            let dir = PathBuf::from(&self.output_dir);
            let path = vtk::write_snapshot(&self.gas, &dir, "gas", self.vtk_index)
                .map_err(|e| format!("writing a VTK snapshot into `{}`: {e}", dir.display()))?;
            log.event(&format!("wrote {}", path.display()));
            self.vtk_index += 1;
            while self.next_vtk <= t + slack {
                self.next_vtk += self.vtk_interval;
            }
        }
        Ok(())
    }
}

impl Unit for GasUnit {
    const MODEL_IDENTIFIER: &'static str = "hotbed_gas";
    type State = GasUnitState;

    fn instantiate(resources: Option<&Path>, _log: &Log) -> UnitResult<Self> {
        let dir = resources.ok_or("the gas unit needs its resources folder with scene.toml")?;
        let scene = Scene::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
        let cells = scene.domain.grid().cells();
        let start = hotbed_model::start_values::load(Some(dir), &INPUT_FIELDS, cells)?
            .map(|f| {
                let n = f.len();
                f.try_into().map(DemFields::from_blocks).map_err(|_| {
                    format!(
                        "start values: {n} blocks for {} input fields",
                        INPUT_FIELDS.len()
                    )
                })
            })
            .transpose()?;
        GasUnit::with_start(scene, start)
    }

    fn variables(&self) -> &VarTable {
        &self.vars
    }

    fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> UnitResult {
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(())
    }

    fn exit_initialization(&mut self, _log: &Log) -> UnitResult {
        // Snapshots are only written with an output_dir; the cadence is checked whenever
        // they would be (again at each snapshot, as parameters may change until the first
        // step).
        if self.output_dir.is_empty() {
            return Ok(());
        }
        fmi2_shell::cadence::check_interval(
            "vtk_interval",
            self.vtk_interval,
            self.start_time,
            self.stop_time,
        )
    }

    fn get_real(&self, var: usize, start: usize, out: &mut [f64]) -> UnitResult {
        let len = self
            .vars
            .vars
            .get(var)
            .map(|v| v.len)
            .ok_or(format!("no Real variable {var}"))?;
        if start + out.len() > len {
            return Err(format!(
                "elements {start}..{} of `{}` (length {len})",
                start + out.len(),
                self.vars.vars[var].name
            ));
        }
        match self.var(var) {
            Some(Var::Input(f)) => out.copy_from_slice(&self.input[f][start..start + out.len()]),
            // straight into `out`: no per-call allocation
            Some(Var::Output(f)) => self.gas.output_into(f, start, out),
            Some(Var::Scalar(k)) => out[0] = self.scalar(k),
            Some(Var::Param(p)) => out[0] = (self.params[p].get)(&self.scene),
            Some(Var::OutputDir) | None => return Err(format!("variable {var} is not a Real")),
        }
        Ok(())
    }

    fn set_real(&mut self, var: usize, start: usize, values: &[f64]) -> UnitResult {
        if let Some(Var::Input(f)) = self.var(var) {
            let v = &mut self.input[f];
            if start + values.len() > v.len() {
                return Err(format!(
                    "input block {var}: elements {start}..{} of {}",
                    start + values.len(),
                    v.len()
                ));
            }
            v[start..start + values.len()].copy_from_slice(values);
            Ok(())
        } else if let Some(Var::Param(p)) = self.var(var) {
            self.set_parameter(p, values[0])
        } else {
            Err(format!(
                "`{}` cannot be set",
                self.vars.vars.get(var).map_or("?", |v| v.name.as_str())
            ))
        }
    }

    fn get_string(&self, var: usize) -> UnitResult<String> {
        if self.var(var) == Some(Var::OutputDir) {
            Ok(self.output_dir.clone())
        } else {
            Err(format!("variable {var} is not a String"))
        }
    }

    fn set_string(&mut self, var: usize, value: &str) -> UnitResult {
        if self.var(var) == Some(Var::OutputDir) {
            self.output_dir = value.to_string();
            Ok(())
        } else {
            Err(format!("variable {var} is not a String"))
        }
    }

    fn time(&self) -> f64 {
        self.gas.time()
    }

    fn internal_step(&self) -> Option<f64> {
        Some(self.gas.dt_fluid())
    }

    fn do_step(&mut self, _t: f64, h: f64, log: &Log) -> UnitResult {
        let dt = self.gas.dt_fluid();
        let n = steps_in(h, dt).map_err(|_| {
            format!("communication step {h} s is not a whole multiple of dt_fluid = {dt} s")
        })?;
        // validate before touching the state
        self.gas
            .set_coupling(&self.input)
            .map_err(|e| e.to_string())?;
        // With several fluid steps per communication step, the interphase heat
        // h (heat_source - heat_coeff T) is taken as one implicit lump in the last fluid step
        // (sources scaled by h / dt, none before): the gas then receives exactly what the DEM
        // gives the particles over h with the temperature it is sent at the end, so gas +
        // particle enthalpy is conserved for any communication step (one fluid step: as before).
        let lump = (n > 1).then(|| {
            let mut first = self.input.clone();
            first.heat_source.fill(0.0);
            first.heat_coeff.fill(0.0);
            let mut last = self.input.clone();
            let scale = h / dt;
            last.heat_source.iter_mut().for_each(|x| *x *= scale);
            last.heat_coeff.iter_mut().for_each(|x| *x *= scale);
            (first, last)
        });
        if let Some((first, _)) = &lump {
            self.gas.set_coupling(first).map_err(|e| e.to_string())?;
        }
        let mut backup = self
            .backup
            .take()
            .unwrap_or_else(|| self.gas.state().clone());
        backup.clone_from(self.gas.state());
        let last = self.last;
        let t0 = self.gas.time();
        for k in 0..n {
            // SIGINT / SIGTERM while a long step runs: undo it and say so (fmi2Error).
            if let Err(e) = fmi2_shell::stop::check(|| {
                format!(
                    "the step {t0} + {h} s stopped after {k} of {n} fluid steps; the unit is \
                     back at t = {t0} s"
                )
            }) {
                let _ = self.gas.set_state(&backup);
                self.last = last;
                self.backup = Some(backup);
                return Err(e);
            }
            if k + 1 == n {
                if let Some((_, lumped)) = &lump {
                    // Validated with the inputs above (a positive scale keeps heat_coeff >= 0).
                    let _ = self.gas.set_coupling(lumped);
                }
            }
            // the unit's backup covers the whole communication step
            match hotbed_stages::time(hotbed_stages::Stage::GasStep, || {
                self.gas.step_unguarded(dt)
            }) {
                Ok(st) => self.last = st,
                Err(e) => {
                    let _ = self.gas.set_state(&backup);
                    self.last = last;
                    self.backup = Some(backup);
                    return Err(format!("gas step at t = {} s: {e}", self.gas.time()));
                }
            }
        }
        // A failed snapshot write fails the step: back to the state (and time) before it.
        let r = self.write_vtk(log);
        if r.is_err() {
            let _ = self.gas.set_state(&backup);
            self.last = last;
        }
        self.backup = Some(backup);
        r
    }

    fn reset(&mut self, _log: &Log) -> UnitResult {
        self.gas = GasSolver::new(&self.scene).map_err(|e| e.to_string())?;
        self.input.clone_from(&self.start_input);
        self.last = StepStats::default();
        self.next_vtk = 0.0;
        self.vtk_index = 0;
        self.start_time = 0.0;
        self.stop_time = None;
        Ok(())
    }

    fn save_state(&self) -> GasUnitState {
        GasUnitState {
            gas: self.gas.state().clone(),
            input: self.input.clone(),
            last: self.last,
            next_vtk: self.next_vtk,
            vtk_index: self.vtk_index,
        }
    }

    fn restore_state(&mut self, s: &GasUnitState) -> UnitResult {
        self.gas.set_state(&s.gas).map_err(|e| e.to_string())?;
        self.gas.set_coupling(&s.input).map_err(|e| e.to_string())?;
        self.input.clone_from(&s.input);
        self.last = s.last;
        self.next_vtk = s.next_vtk;
        self.vtk_index = s.vtk_index;
        Ok(())
    }
}
