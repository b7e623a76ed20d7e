//! The scene checks that serde cannot express: ranges, counts, memory, and the limits that
//! keep a run from hanging; each error names the file, the key and the value.

use super::*;
use crate::units as u;

/// Porosity assumed when choosing how many particles fill a height (random close-ish packing).
pub const FILL_POROSITY: f64 = 0.4;

/// Most neighbour-list bins the DEM allocates: the scene checks its box against the diameter
/// with this bound, and the DEM widens its bins beyond it.
pub const MAX_BINS: usize = 1 << 26;

/// Coupling schemes the master knows (see `hotbed::schemes::scheme_from_name`).
pub const SCHEMES: [&str; 5] = [
    "jacobi",
    "gauss_seidel",
    "gauss_seidel_dem_first",
    "gauss_seidel_gas_first",
    "iterative",
];
/// Relaxations of the iterative scheme.
pub const RELAXATIONS: [&str; 3] = ["constant", "aitken", "iqn_ils"];

/// Most DEM steps per fluid step (the seed uses 10): more makes one communication step run
/// for ever.
pub const MAX_DEM_SUBSTEPS: usize = 100_000;
/// Most macro steps of a run, and most DEM steps of a bed settling: beyond these a run does
/// not end in any useful time on any machine.
pub const MAX_MACRO_STEPS: f64 = 1e9;
pub const MAX_SETTLE_STEPS: f64 = 1e8;
/// Memory a run needs, for the estimate checked before anything is allocated \[bytes\]:
/// per gas cell (solver fields, ICCG factors, the unit's variable table and model
/// description), and per particle (solver arrays, neighbour list, states and backups).
pub const BYTES_PER_CELL: f64 = 4096.0;
pub const BYTES_PER_PARTICLE: f64 = 2048.0;

/// Physical memory of this machine \[bytes\] (None where /proc/meminfo is not readable).
pub fn machine_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Plausible ranges of the physical quantities of a scene, in SI units: far wider than any
/// fluidised bed, narrow enough that a slip of units or exponents (a pressure of 1e-300 Pa, a
/// 1e300 m box) is refused naming its key rather than run. Viscosity and conductivity go down to
/// 1e-15: the gas solver's own tests switch a term off with 1e-9 Pa s or 1e-12 W/(m K).
pub const LENGTH_RANGE: (f64, f64) = (1e-6, 1e3);
pub const DIAMETER_RANGE: (f64, f64) = (1e-7, 1.0);
pub const DT_RANGE: (f64, f64) = (1e-12, 1e3);
pub const PRESSURE_RANGE: (f64, f64) = (1.0, 1e9);
pub const TEMPERATURE_RANGE: (f64, f64) = (1.0, 1e5);
pub const VISCOSITY_RANGE: (f64, f64) = (1e-15, 1e3);
pub const CONDUCTIVITY_RANGE: (f64, f64) = (1e-15, 1e4);
pub const HEAT_CAPACITY_RANGE: (f64, f64) = (1.0, 1e9);
pub const MOLAR_MASS_RANGE: (f64, f64) = (1e-4, 10.0);
pub const FLUID_DENSITY_RANGE: (f64, f64) = (1e-6, 1e5);
pub const SOLID_DENSITY_RANGE: (f64, f64) = (1.0, 1e5);
pub const STIFFNESS_RANGE: (f64, f64) = (1e-6, 1e12);
/// Largest velocity component \[m/s\] and gravity component \[m/s2\]; largest friction.
pub const VELOCITY_LIMIT: f64 = 1e4;
pub const GRAVITY_LIMIT: f64 = 1e4;
pub const FRICTION_LIMIT: f64 = 100.0;

/// The largest particle diameter and the key it comes from.
fn largest_diameter(s: &Scene) -> (f64, String) {
    let p = &s.particles;
    p.size_distribution.iter().enumerate().fold(
        (p.diameter, "particles.diameter".to_string()),
        |m, (n, x)| {
            if x[0] > m.0 {
                (x[0], format!("particles.size_distribution[{n}][0]"))
            } else {
                m
            }
        },
    )
}

/// A range bound for messages: `0.001`, `1e9`.
fn sci(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The coupling options of a system file (`hotbed cosim`), checked as a scene's
/// `[coupling]` is, keys named as at a system file's top level (`omega`, `max_iterations`).
pub fn check_coupling_options(c: &Coupling, file: &str) -> Result<(), SceneError> {
    Check {
        file: &u::quote(file),
    }
    .coupling_options(c, "")
}

/// A number as a person would write it back (`1e300`, `NaN`, `-0.002`), for messages.
fn num(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 16 {
        plain
    } else {
        format!("{v:?}")
    }
}

/// The scene checks, one method per table.
pub(super) struct Check<'a> {
    pub(super) file: &'a str,
}

type R = Result<(), SceneError>;

// `!(x > 0.0)` on purpose throughout: it rejects NaN too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
impl Check<'_> {
    fn bad(&self, key: &str, value: impl std::fmt::Display, why: &str) -> R {
        Err(SceneError::Invalid {
            file: self.file.to_string(),
            key: u::quote(key),
            value: u::quote(&value.to_string()),
            why: u::bounded(why),
        })
    }
    fn finite(&self, key: &str, v: f64) -> R {
        if !v.is_finite() {
            return self.bad(key, num(v), "must be a finite number");
        }
        Ok(())
    }
    fn finite3(&self, key: &str, v: [f64; 3]) -> R {
        for (a, x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{a}]"), *x)?;
        }
        Ok(())
    }
    fn positive(&self, key: &str, v: f64) -> R {
        if !(v.is_finite() && v > 0.0) {
            return self.bad(key, num(v), "must be a positive finite number");
        }
        Ok(())
    }
    fn non_negative(&self, key: &str, v: f64) -> R {
        if !(v.is_finite() && v >= 0.0) {
            return self.bad(key, num(v), "must be a finite number >= 0");
        }
        Ok(())
    }
    fn temperature(&self, key: &str, v: f64) -> R {
        if !(v.is_finite() && v > 0.0) {
            return self.bad(key, num(v), "a temperature must be finite and above 0 K");
        }
        self.plausible(key, v, TEMPERATURE_RANGE, "K")
    }
    /// A physical quantity: positive, finite and within its plausible range (SI `unit`).
    fn quantity(&self, key: &str, v: f64, range: (f64, f64), unit: &str) -> R {
        self.positive(key, v)?;
        self.plausible(key, v, range, unit)
    }
    fn plausible(&self, key: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> R {
        if !(v >= lo && v <= hi) {
            return self.bad(
                key,
                num(v),
                &format!(
                    "outside the plausible range [{}, {}] {unit} (a typo or a unit slip?)",
                    sci(lo),
                    sci(hi)
                ),
            );
        }
        Ok(())
    }
    /// A vector whose components are finite and at most `limit` in magnitude.
    fn vector(&self, key: &str, v: [f64; 3], limit: f64, unit: &str) -> R {
        self.finite3(key, v)?;
        for (a, x) in v.iter().enumerate() {
            if x.abs() > limit {
                self.bad(
                    &format!("{key}[{a}]"),
                    num(*x),
                    &format!(
                        "outside the plausible range [-{0}, {0}] {unit} (a typo or a unit slip?)",
                        sci(limit)
                    ),
                )?;
            }
        }
        Ok(())
    }
    fn in_range(&self, key: &str, v: f64, lo: f64, hi: f64, why: &str) -> R {
        if !(v > lo && v <= hi) {
            return self.bad(key, num(v), why);
        }
        Ok(())
    }

    pub(super) fn scene(&self, s: &Scene) -> R {
        if s.name.trim().is_empty() {
            return self.bad("name", "\"\"", "a scene needs a name");
        }
        self.time(s)?;
        // The diameters first: the domain's checks derive from them.
        self.diameters(s)?;
        let cells = self.domain(s)?;
        self.gas(s)?;
        let particles = self.particles(s)?;
        self.coupling(s)?;
        self.output(s)?;
        self.preparation(s)?;
        self.memory(s, cells, particles)?;
        self.bins(s)
    }

    fn time(&self, s: &Scene) -> R {
        let t = &s.time;
        self.positive("time.t_end", t.t_end)?;
        self.quantity("time.dt_fluid", t.dt_fluid, DT_RANGE, "s")?;
        if t.dem_substeps == 0 || t.dem_substeps > MAX_DEM_SUBSTEPS {
            return self.bad(
                "time.dem_substeps",
                t.dem_substeps,
                &format!("must be between 1 and {MAX_DEM_SUBSTEPS} (the seed uses 10)"),
            );
        }
        if t.t_end > t.dt_fluid * MAX_MACRO_STEPS {
            return self.bad(
                "time.t_end",
                num(t.t_end),
                &format!(
                    "{:.3e} fluid steps of {} s: more than {MAX_MACRO_STEPS:e}, the run would not end",
                    t.t_end / t.dt_fluid,
                    t.dt_fluid
                ),
            );
        }
        Ok(())
    }

    /// Returns the number of gas cells.
    fn domain(&self, s: &Scene) -> Result<usize, SceneError> {
        let d = &s.domain;
        self.quantity("domain.lx", d.lx, LENGTH_RANGE, "m")?;
        self.quantity("domain.ly", d.ly, LENGTH_RANGE, "m")?;
        self.quantity("domain.lz", d.lz, LENGTH_RANGE, "m")?;
        let mut cells: usize = 1;
        for (a, n) in d.cells.iter().enumerate() {
            if *n == 0 {
                self.bad(
                    &format!("domain.cells[{a}]"),
                    0,
                    "a grid needs at least one cell along every axis",
                )?;
            }
            // With the two ghost layers the solver adds along each axis.
            match cells.checked_mul(n.saturating_add(2)) {
                Some(c) => cells = c,
                None => {
                    return self
                        .bad(
                            "domain.cells",
                            format!("{:?}", d.cells),
                            "the cell count overflows",
                        )
                        .map(|_| 0)
                }
            }
        }
        let (d_max, d_key) = largest_diameter(s);
        let ls = [d.lx, d.ly, d.lz];
        let dx = d.grid().dx();
        for a in 0..3 {
            if d_max > ls[a] {
                self.bad(
                    &format!("domain.{}", ["lx", "ly", "lz"][a]),
                    num(ls[a]),
                    &format!("the box is narrower than a particle ({d_key} = {d_max} m)"),
                )?;
            }
        }
        // CFD-DEM volume averaging needs cells larger than a particle.
        for a in 0..3 {
            if dx[a] < d_max {
                self.bad(
                    &format!("domain.cells[{a}]"),
                    d.cells[a],
                    &format!(
                        "the grid does not fit the box: cells of {:.4} m along {} are smaller than a particle ({d_key} = {d_max} m)",
                        dx[a],
                        ["x", "y", "z"][a]
                    ),
                )?;
            }
        }
        Ok(cells)
    }

    fn gas(&self, s: &Scene) -> R {
        let g = &s.gas;
        self.quantity("gas.viscosity", g.viscosity, VISCOSITY_RANGE, "Pa s")?;
        self.quantity(
            "gas.conductivity",
            g.conductivity,
            CONDUCTIVITY_RANGE,
            "W/(m K)",
        )?;
        self.quantity("gas.cp", g.cp, HEAT_CAPACITY_RANGE, "J/(kg K)")?;
        self.quantity("gas.molar_mass", g.molar_mass, MOLAR_MASS_RANGE, "kg/mol")?;
        self.quantity("gas.pressure", g.pressure, PRESSURE_RANGE, "Pa")?;
        self.temperature("gas.temperature", g.temperature)?;
        if let Some(rho) = g.density {
            self.quantity("gas.density", rho, FLUID_DENSITY_RANGE, "kg/m3")?;
        }
        if g.model == FluidModel::ConstantDensity && g.density.is_none() {
            self.bad(
                "gas.density",
                "(missing)",
                "a constant-density fluid needs its density",
            )?;
        }
        self.vector(
            "gas.initial_velocity",
            g.initial_velocity,
            VELOCITY_LIMIT,
            "m/s",
        )?;
        self.vector("gas.gravity", g.gravity, GRAVITY_LIMIT, "m/s2")?;
        self.in_range(
            "gas.tolerance",
            g.tolerance,
            0.0,
            0.1,
            "the pressure-loop tolerance lies in (0, 0.1]",
        )?;
        let names = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];
        let faces = g.boundaries.faces();
        for (f, b) in faces.iter().enumerate() {
            let key = format!("gas.boundaries.{}", names[f]);
            match b {
                Boundary::NoSlip { thermal } | Boundary::FreeSlip { thermal } => {
                    if let Thermal::Fixed { temperature } = thermal {
                        self.temperature(&format!("{key}.thermal.temperature"), *temperature)?;
                    }
                }
                Boundary::Inflow {
                    velocity,
                    temperature,
                } => {
                    self.vector(&format!("{key}.velocity"), *velocity, VELOCITY_LIMIT, "m/s")?;
                    self.temperature(&format!("{key}.temperature"), *temperature)?;
                }
                Boundary::PressureOutlet { pressure } => {
                    self.quantity(&format!("{key}.pressure"), *pressure, PRESSURE_RANGE, "Pa")?;
                }
                Boundary::Periodic => {
                    let other = faces[f ^ 1];
                    if !matches!(other, Boundary::Periodic) {
                        self.bad(
                            &format!("{key}.kind"),
                            "\"periodic\"",
                            &format!("the opposite face {} must be periodic too", names[f ^ 1]),
                        )?;
                    }
                }
            }
        }
        let ls = [s.domain.lx, s.domain.ly, s.domain.lz];
        for (n, noz) in g.nozzles.iter().enumerate() {
            let key = format!("gas.nozzles[{n}]");
            let Some(f) = names.iter().position(|f| *f == noz.face) else {
                return self.bad(
                    &format!("{key}.face"),
                    format!("\"{}\"", noz.face),
                    "must be one of x_min, x_max, y_min, y_max, z_min, z_max",
                );
            };
            // Tangential axes of the face, in (a, b) order.
            let (ta, tb) = match f / 2 {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            for (k, span, axis) in [("span_a", noz.span_a, ta), ("span_b", noz.span_b, tb)] {
                if !(span[0] >= 0.0 && span[1] > span[0] && span[1] <= ls[axis] * (1.0 + 1e-12)) {
                    self.bad(
                        &format!("{key}.{k}"),
                        format!("[{}, {}]", span[0], span[1]),
                        &format!("must be an interval inside [0, {}] m", ls[axis]),
                    )?;
                }
            }
            self.vector(
                &format!("{key}.velocity"),
                noz.velocity,
                VELOCITY_LIMIT,
                "m/s",
            )?;
            self.temperature(&format!("{key}.temperature"), noz.temperature)?;
            self.non_negative(&format!("{key}.switch_time"), noz.switch_time)?;
            self.vector(
                &format!("{key}.velocity_after"),
                noz.velocity_after,
                VELOCITY_LIMIT,
                "m/s",
            )?;
            self.temperature(&format!("{key}.temperature_after"), noz.temperature_after)?;
        }
        Ok(())
    }

    /// The particle diameters (before the domain's checks, which derive from them).
    fn diameters(&self, s: &Scene) -> R {
        let p = &s.particles;
        self.quantity("particles.diameter", p.diameter, DIAMETER_RANGE, "m")?;
        let mut total = 0.0;
        for (n, [d, f]) in p.size_distribution.iter().enumerate() {
            self.quantity(
                &format!("particles.size_distribution[{n}][0]"),
                *d,
                DIAMETER_RANGE,
                "m",
            )?;
            self.non_negative(&format!("particles.size_distribution[{n}][1]"), *f)?;
            total += f;
        }
        if !p.size_distribution.is_empty() && !(total > 0.0) {
            self.bad(
                "particles.size_distribution",
                "(all fractions 0)",
                "the number fractions must not all be 0",
            )?;
        }
        Ok(())
    }

    /// The DEM neighbour search's bins (at least d_max + skin wide) must fit in memory: a
    /// vast box of small particles is refused naming the box length and the diameter.
    fn bins(&self, s: &Scene) -> R {
        let (d_max, d_key) = largest_diameter(s);
        let d_min = s
            .particles
            .size_distribution
            .iter()
            .map(|x| x[0])
            .fold(s.particles.diameter, f64::min);
        let bin = d_max + s.particles.skin * d_min;
        let ls = [s.domain.lx, s.domain.ly, s.domain.lz];
        let per: Vec<f64> = ls.iter().map(|l| (l / bin).floor().max(1.0)).collect();
        let bins: f64 = per.iter().product();
        if !(bins <= MAX_BINS as f64) {
            let a = (0..3).fold(0, |m, a| if per[a] > per[m] { a } else { m });
            self.bad(
                &format!("domain.{}", ["lx", "ly", "lz"][a]),
                num(ls[a]),
                &format!(
                    "the particles' neighbour search would need {bins:.3e} bins of {bin:.3e} m \
                     ({d_key} = {d_max} m plus the skin), more than {}: the box is too large \
                     for particles this small",
                    MAX_BINS
                ),
            )?;
        }
        Ok(())
    }

    /// Returns an estimate of the particle count (for the memory check).
    fn particles(&self, s: &Scene) -> Result<f64, SceneError> {
        let p = &s.particles;
        self.quantity("particles.density", p.density, SOLID_DENSITY_RANGE, "kg/m3")?;
        self.quantity("particles.cp", p.cp, HEAT_CAPACITY_RANGE, "J/(kg K)")?;
        self.temperature("particles.temperature", p.temperature)?;
        for (key, v) in [("particles.e_n", p.e_n), ("particles.beta_0", p.beta_0)] {
            self.in_range(key, v, 0.0, 1.0, "a restitution coefficient lies in (0, 1]")?;
        }
        self.non_negative("particles.friction", p.friction)?;
        self.plausible("particles.friction", p.friction, (0.0, FRICTION_LIMIT), "")?;
        if let Some(mu) = p.wall_friction {
            self.non_negative("particles.wall_friction", mu)?;
            self.plausible("particles.wall_friction", mu, (0.0, FRICTION_LIMIT), "")?;
        }
        self.quantity("particles.k_n", p.k_n, STIFFNESS_RANGE, "N/m")?;
        if let Some(kt) = p.k_t {
            self.quantity("particles.k_t", kt, STIFFNESS_RANGE, "N/m")?;
        }
        self.in_range(
            "particles.skin",
            p.skin,
            0.0,
            10.0,
            "the Verlet skin is a fraction of d in (0, 10]",
        )?;
        self.in_range(
            "particles.kernel_width",
            p.kernel_width,
            0.0,
            16.0,
            "the kernel half-width is a number of cells in (0, 16]",
        )?;
        let d_min = p
            .size_distribution
            .iter()
            .map(|x| x[0])
            .fold(p.diameter, f64::min);
        let v_min = std::f64::consts::PI / 6.0 * d_min.powi(3);
        match &p.bed {
            Bed::Fill {
                height,
                settle_time,
                ..
            } => {
                self.in_range(
                    "particles.bed.height",
                    *height,
                    0.0,
                    s.domain.lz,
                    &format!("the fill height lies in (0, lz = {}] m", s.domain.lz),
                )?;
                self.positive("particles.bed.settle_time", *settle_time)?;
                // The settling step is t_c / 10 for the lightest particle pair (see dem::bed).
                let m_eff = 0.5 * p.density * v_min;
                let ln_e = p.e_n.ln();
                let t_c = (m_eff * (std::f64::consts::PI.powi(2) + ln_e * ln_e) / p.k_n).sqrt();
                let steps = settle_time / (t_c / 10.0);
                if !(steps <= MAX_SETTLE_STEPS) {
                    self.bad(
                        "particles.bed.settle_time",
                        num(*settle_time),
                        &format!(
                            "settling would take {steps:.3e} DEM steps of {:.3e} s (more than {MAX_SETTLE_STEPS:e}): it would not end",
                            t_c / 10.0
                        ),
                    )?;
                }
                let area = s.domain.lx * s.domain.ly;
                Ok((1.0 - FILL_POROSITY) * area * height / v_min)
            }
            Bed::CubicLattice {
                count,
                spacing,
                origin,
            } => {
                self.quantity("particles.bed.spacing", *spacing, LENGTH_RANGE, "m")?;
                self.finite3("particles.bed.origin", *origin)?;
                let mut n: usize = 1;
                let ls = [s.domain.lx, s.domain.ly, s.domain.lz];
                for a in 0..3 {
                    if count[a] == 0 {
                        self.bad(
                            &format!("particles.bed.count[{a}]"),
                            0,
                            "a lattice needs at least one sphere along every axis",
                        )?;
                    }
                    n = match n.checked_mul(count[a]) {
                        Some(n) => n,
                        None => {
                            return self
                                .bad(
                                    "particles.bed.count",
                                    format!("{count:?}"),
                                    "the particle count overflows",
                                )
                                .map(|_| 0.0)
                        }
                    };
                    let top = origin[a] + count[a] as f64 * spacing;
                    if origin[a] < 0.0 || top > ls[a] * (1.0 + 1e-9) {
                        self.bad(
                            &format!("particles.bed.count[{a}]"),
                            count[a],
                            &format!(
                                "the lattice spans [{}, {top}] m along {}, outside the box [0, {}] m",
                                origin[a],
                                ["x", "y", "z"][a],
                                ls[a]
                            ),
                        )?;
                    }
                }
                Ok(n as f64)
            }
            Bed::File { path } => {
                if path.trim().is_empty() {
                    self.bad("particles.bed.path", "\"\"", "a bed file needs a path")?;
                }
                // The count is in the file; its own reader checks it.
                Ok(0.0)
            }
        }
    }

    /// The coupling options a scene's `[coupling]` and a system file share; keys `prefix` +
    /// name (`coupling.omega`, or `omega` at a system file's top level).
    fn coupling_options(&self, c: &Coupling, prefix: &str) -> R {
        if !SCHEMES.contains(&c.scheme.as_str()) {
            self.bad(
                &format!("{prefix}scheme"),
                format!("\"{}\"", c.scheme),
                &format!("use one of {}", SCHEMES.join(", ")),
            )?;
        }
        if !RELAXATIONS.contains(&c.relaxation.as_str()) {
            self.bad(
                &format!("{prefix}relaxation"),
                format!("\"{}\"", c.relaxation),
                &format!("use one of {}", RELAXATIONS.join(", ")),
            )?;
        }
        self.in_range(
            &format!("{prefix}omega"),
            c.omega,
            0.0,
            1.0,
            "the relaxation factor lies in (0, 1]",
        )?;
        // 0: iterate to max_iterations every step.
        self.non_negative(&format!("{prefix}tolerance"), c.tolerance)?;
        if c.reuse > 1000 {
            self.bad(
                &format!("{prefix}reuse"),
                c.reuse,
                "reuse at most 1000 past macro steps",
            )?;
        }
        if c.max_iterations == 0 || c.max_iterations > 10_000 {
            self.bad(
                &format!("{prefix}max_iterations"),
                c.max_iterations,
                "must be between 1 and 10000",
            )?;
        }
        Ok(())
    }

    fn coupling(&self, s: &Scene) -> R {
        let c = &s.coupling;
        self.coupling_options(c, "coupling.")?;
        if let Some(h) = c.macro_step {
            let r = h / s.time.dt_fluid;
            if !(h.is_finite() && h > 0.0)
                || (r - r.round()).abs() > 1e-9 * r.max(1.0)
                || r.round() < 1.0
            {
                self.bad(
                    "coupling.macro_step",
                    num(h),
                    &format!(
                        "must be a whole multiple of time.dt_fluid = {}",
                        s.time.dt_fluid
                    ),
                )?;
            }
            if h > s.time.t_end * (1.0 + 1e-12) {
                self.bad(
                    "coupling.macro_step",
                    num(h),
                    &format!("is longer than the run (time.t_end = {})", s.time.t_end),
                )?;
            }
        }
        Ok(())
    }

    fn output(&self, s: &Scene) -> R {
        let o = &s.output;
        if o.dir.trim().is_empty() {
            self.bad("output.dir", "\"\"", "an output folder needs a name")?;
        }
        self.non_negative("output.vtk_interval", o.vtk_interval)?;
        self.positive("output.series_interval", o.series_interval)?;
        for (key, dt) in [
            ("output.series_interval", o.series_interval),
            ("output.vtk_interval", o.vtk_interval),
        ] {
            if dt > 0.0 && s.time.t_end / dt > MAX_MACRO_STEPS {
                self.bad(
                    key,
                    num(dt),
                    &format!(
                        "{:.3e} outputs over time.t_end = {} s: more than {MAX_MACRO_STEPS:e}",
                        s.time.t_end / dt,
                        s.time.t_end
                    ),
                )?;
            }
        }
        self.non_negative("output.checkpoint_interval", o.checkpoint_interval)?;
        for (n, t) in o.snapshot_times.iter().enumerate() {
            self.non_negative(&format!("output.snapshot_times[{n}]"), *t)?;
        }
        Ok(())
    }

    fn preparation(&self, s: &Scene) -> R {
        let Some(p) = &s.preparation else {
            return Ok(());
        };
        self.positive("preparation.max_time", p.max_time)?;
        self.non_negative("preparation.min_time", p.min_time)?;
        self.positive("preparation.window", p.window)?;
        self.positive("preparation.sample", p.sample)?;
        if let Some(dt) = p.dt_fluid {
            self.positive("preparation.dt_fluid", dt)?;
            if dt > p.sample {
                self.bad(
                    "preparation.dt_fluid",
                    num(dt),
                    "must not exceed preparation.sample",
                )?;
            }
        }
        self.in_range(
            "preparation.tolerance",
            p.tolerance,
            0.0,
            1.0,
            "a relative tolerance lies in (0, 1]",
        )?;
        if p.fluidize && !matches!(s.particles.bed, Bed::Fill { .. }) {
            self.bad(
                "preparation.fluidize",
                "true",
                "only a `fill` bed is prepared (a lattice or a bed file is used as it is)",
            )?;
        }
        if p.min_time > p.max_time || p.window > p.max_time {
            self.bad(
                "preparation.max_time",
                num(p.max_time),
                "must be at least preparation.min_time and preparation.window",
            )?;
        }
        if p.max_time > s.time.dt_fluid * MAX_MACRO_STEPS {
            self.bad(
                "preparation.max_time",
                num(p.max_time),
                "more fluid steps than a run may take",
            )?;
        }
        Ok(())
    }

    fn memory(&self, s: &Scene, cells: usize, particles: f64) -> R {
        let need = cells as f64 * BYTES_PER_CELL + particles * BYTES_PER_PARTICLE;
        if let Some(have) = machine_memory() {
            if need > have {
                let key = if cells as f64 * BYTES_PER_CELL > particles * BYTES_PER_PARTICLE {
                    "domain.cells"
                } else {
                    // The key the particle count derives from.
                    match &s.particles.bed {
                        Bed::Fill { .. } => "particles.bed.height",
                        Bed::CubicLattice { .. } => "particles.bed.count",
                        Bed::File { .. } => "particles.bed.path",
                    }
                };
                let value = if key == "domain.cells" {
                    format!("{:?}", s.domain.cells)
                } else {
                    format!("(about {particles:.3e} particles)")
                };
                self.bad(
                    key,
                    value,
                    &format!(
                        "the run needs about {:.1} GiB ({cells} cells x {BYTES_PER_CELL} B + {particles:.3e} particles x {BYTES_PER_PARTICLE} B), this machine has {:.1} GiB",
                        need / 1073741824.0,
                        have / 1073741824.0
                    ),
                )?;
            }
        }
        Ok(())
    }
}
