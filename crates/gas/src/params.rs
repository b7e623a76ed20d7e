//! The gas unit's parameters: one table entry per scene value (properties, boundary conditions,
//! nozzles, dt), built per scene so that the table follows the scene's structure. Each entry
//! reads and writes its value in a [`Scene`]; the unit applies a change by rebuilding the solver
//! from the modified scene (parameters are fixed after the first step).

use hotbed_model::interface::SHARED;
use hotbed_model::scene::{Boundaries, Boundary, Scene, Thermal};

/// Which values a parameter accepts (always finite).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// > 0 (temperatures, pressures, properties, dt).
    Positive,
    /// >= 0 (switch times, intervals).
    NonNegative,
    /// Any finite value (velocity components).
    Any,
}

type Getter = Box<dyn Fn(&Scene) -> f64 + Send + Sync>;
type Setter = Box<dyn Fn(&mut Scene, f64) + Send + Sync>;

/// One parameter: FMI name, description, unit, accepted range and its place in the scene.
pub struct Param {
    pub name: String,
    pub description: String,
    pub unit: &'static str,
    pub range: Range,
    /// Whether a change needs the solver rebuilt (false for output-only settings).
    pub rebuild: bool,
    pub get: Getter,
    pub set: Setter,
}

impl Param {
    fn new(
        name: impl Into<String>,
        description: impl Into<String>,
        unit: &'static str,
        range: Range,
        get: impl Fn(&Scene) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut Scene, f64) + Send + Sync + 'static,
    ) -> Param {
        Param {
            name: name.into(),
            description: description.into(),
            unit,
            range,
            rebuild: true,
            get: Box::new(get),
            set: Box::new(set),
        }
    }

    /// Check a value; the error names the parameter.
    pub fn check(&self, v: f64) -> Result<(), String> {
        let ok = v.is_finite()
            && match self.range {
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::Any => true,
            };
        if ok {
            Ok(())
        } else {
            let want = match self.range {
                Range::Positive => "a positive number",
                Range::NonNegative => "a number >= 0",
                Range::Any => "a finite number",
            };
            Err(format!("parameter `{}` = {v}: must be {want}", self.name))
        }
    }
}

/// Face names in the order of [`Boundaries::faces`].
pub const FACES: [&str; 6] = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];

fn face_mut(b: &mut Boundaries, f: usize) -> &mut Boundary {
    match f {
        0 => &mut b.x_min,
        1 => &mut b.x_max,
        2 => &mut b.y_min,
        3 => &mut b.y_max,
        4 => &mut b.z_min,
        _ => &mut b.z_max,
    }
}

fn face(s: &Scene, f: usize) -> &Boundary {
    s.gas.boundaries.faces()[f]
}

fn wall_thermal_mut(b: &mut Boundary) -> Option<&mut f64> {
    match b {
        Boundary::NoSlip {
            thermal: Thermal::Fixed { temperature },
        }
        | Boundary::FreeSlip {
            thermal: Thermal::Fixed { temperature },
        } => Some(temperature),
        _ => None,
    }
}

fn wall_temperature(b: &Boundary) -> Option<f64> {
    match b {
        Boundary::NoSlip {
            thermal: Thermal::Fixed { temperature },
        }
        | Boundary::FreeSlip {
            thermal: Thermal::Fixed { temperature },
        } => Some(*temperature),
        _ => None,
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The parameter table of `scene`.
pub fn table(scene: &Scene) -> Vec<Param> {
    use Range::*;
    let mut p = vec![
        // The gas properties the DEM shares (same names in both units, hotbed_model::interface).
        Param::new(
            SHARED[0].name,
            SHARED[0].description,
            SHARED[0].unit,
            Positive,
            |s| s.gas.viscosity,
            |s, v| s.gas.viscosity = v,
        ),
        Param::new(
            SHARED[1].name,
            SHARED[1].description,
            SHARED[1].unit,
            Positive,
            |s| s.gas.conductivity,
            |s, v| s.gas.conductivity = v,
        ),
        Param::new(
            SHARED[2].name,
            SHARED[2].description,
            SHARED[2].unit,
            Positive,
            |s| s.gas.cp,
            |s, v| s.gas.cp = v,
        ),
        Param::new(
            "dt_fluid",
            "fluid time step",
            "s",
            Positive,
            |s| s.time.dt_fluid,
            |s, v| s.time.dt_fluid = v,
        ),
        Param::new(
            "outlet_pressure",
            "reference pressure, also set on every pressure outlet",
            "Pa",
            Positive,
            |s| s.gas.pressure,
            |s, v| {
                s.gas.pressure = v;
                for f in 0..6 {
                    if let Boundary::PressureOutlet { pressure } =
                        face_mut(&mut s.gas.boundaries, f)
                    {
                        *pressure = v;
                    }
                }
            },
        ),
        Param::new(
            "initial_temperature",
            "initial gas temperature",
            "K",
            Positive,
            |s| s.gas.temperature,
            |s, v| s.gas.temperature = v,
        ),
        Param {
            rebuild: false,
            ..Param::new(
                "vtk_interval",
                "interval of VTK snapshots into output_dir (0 = none)",
                "s",
                NonNegative,
                |s| s.output.vtk_interval,
                |s, v| s.output.vtk_interval = v,
            )
        },
    ];
    for (f, &fname) in FACES.iter().enumerate() {
        match face(scene, f) {
            Boundary::Inflow { .. } => {
                for a in 0..3 {
                    p.push(Param::new(
                        format!("{fname}_inflow_velocity_{}", AXES[a]),
                        format!(
                            "superficial inflow velocity on {fname}, {} component",
                            AXES[a]
                        ),
                        "m/s",
                        Any,
                        move |s| match face(s, f) {
                            Boundary::Inflow { velocity, .. } => velocity[a],
                            _ => f64::NAN,
                        },
                        move |s, v| {
                            if let Boundary::Inflow { velocity, .. } =
                                face_mut(&mut s.gas.boundaries, f)
                            {
                                velocity[a] = v;
                            }
                        },
                    ));
                }
                p.push(Param::new(
                    format!("{fname}_inflow_temperature"),
                    format!("inflow temperature on {fname}"),
                    "K",
                    Positive,
                    move |s| match face(s, f) {
                        Boundary::Inflow { temperature, .. } => *temperature,
                        _ => f64::NAN,
                    },
                    move |s, v| {
                        if let Boundary::Inflow { temperature, .. } =
                            face_mut(&mut s.gas.boundaries, f)
                        {
                            *temperature = v;
                        }
                    },
                ));
            }
            Boundary::PressureOutlet { .. } => p.push(Param::new(
                format!("{fname}_outlet_pressure"),
                format!("pressure on the outlet {fname}"),
                "Pa",
                Positive,
                move |s| match face(s, f) {
                    Boundary::PressureOutlet { pressure } => *pressure,
                    _ => f64::NAN,
                },
                move |s, v| {
                    if let Boundary::PressureOutlet { pressure } =
                        face_mut(&mut s.gas.boundaries, f)
                    {
                        *pressure = v;
                    }
                },
            )),
            b if wall_temperature(b).is_some() => p.push(Param::new(
                format!("{fname}_wall_temperature"),
                format!("fixed temperature of the wall {fname}"),
                "K",
                Positive,
                move |s| wall_temperature(face(s, f)).unwrap_or(f64::NAN),
                move |s, v| {
                    if let Some(t) = wall_thermal_mut(face_mut(&mut s.gas.boundaries, f)) {
                        *t = v;
                    }
                },
            )),
            _ => {}
        }
    }
    for n in 0..scene.gas.nozzles.len() {
        let noz = format!("nozzle{n}");
        for a in 0..3 {
            p.push(Param::new(
                format!("{noz}_velocity_{}", AXES[a]),
                format!(
                    "superficial jet velocity of nozzle {n} before the switch, {} component",
                    AXES[a]
                ),
                "m/s",
                Any,
                move |s| s.gas.nozzles[n].velocity[a],
                move |s, v| s.gas.nozzles[n].velocity[a] = v,
            ));
        }
        p.push(Param::new(
            format!("{noz}_temperature"),
            format!("jet temperature of nozzle {n} before the switch"),
            "K",
            Positive,
            move |s| s.gas.nozzles[n].temperature,
            move |s, v| s.gas.nozzles[n].temperature = v,
        ));
        p.push(Param::new(
            format!("{noz}_switch_time"),
            format!("time at which nozzle {n} switches to its after-values"),
            "s",
            NonNegative,
            move |s| s.gas.nozzles[n].switch_time,
            move |s, v| s.gas.nozzles[n].switch_time = v,
        ));
        for a in 0..3 {
            p.push(Param::new(
                format!("{noz}_velocity_after_{}", AXES[a]),
                format!(
                    "superficial velocity of nozzle {n} after the switch, {} component",
                    AXES[a]
                ),
                "m/s",
                Any,
                move |s| s.gas.nozzles[n].velocity_after[a],
                move |s, v| s.gas.nozzles[n].velocity_after[a] = v,
            ));
        }
        p.push(Param::new(
            format!("{noz}_temperature_after"),
            format!("temperature of nozzle {n} after the switch"),
            "K",
            Positive,
            move |s| s.gas.nozzles[n].temperature_after,
            move |s, v| s.gas.nozzles[n].temperature_after = v,
        ));
    }
    p
}
