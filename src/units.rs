//! Physical quantities in scene files.
//!
//! A quantity is written either as a plain number in SI units (`diameter = 0.002`) or as a string
//! with a unit (`diameter = "2 mm"`). A unit of the wrong dimension (`diameter = "2 kg"`) is an
//! error that names the value and the units the key accepts; [`crate::scene`] adds the key.

use serde::{de, Deserializer};
use std::fmt;

/// One physical dimension and the units accepted for it, with their factor to SI.
#[derive(Clone, Copy, Debug)]
pub struct Dim {
    pub name: &'static str,
    pub si: &'static str,
    pub units: &'static [(&'static str, f64)],
}

macro_rules! dims {
    ($($id:ident = $name:literal, $si:literal, [$(($u:literal, $f:expr)),* $(,)?]);* $(;)?) => {
        $(pub const $id: Dim = Dim { name: $name, si: $si, units: &[$(($u, $f)),*] };)*
    };
}

dims! {
    LENGTH = "length", "m", [("m", 1.0), ("cm", 1e-2), ("mm", 1e-3), ("um", 1e-6)];
    TIME = "time", "s", [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0), ("h", 3600.0)];
    VELOCITY = "velocity", "m/s", [("m/s", 1.0), ("cm/s", 1e-2), ("mm/s", 1e-3)];
    DENSITY = "density", "kg/m3", [("kg/m3", 1.0), ("g/cm3", 1e3)];
    TEMPERATURE = "temperature", "K", [("K", 1.0)];
    PRESSURE = "pressure", "Pa", [("Pa", 1.0), ("kPa", 1e3), ("bar", 1e5)];
    VISCOSITY = "dynamic viscosity", "Pa s", [("Pa s", 1.0), ("mPa s", 1e-3)];
    CONDUCTIVITY = "thermal conductivity", "W/(m K)", [("W/(m K)", 1.0), ("W/m K", 1.0), ("W/mK", 1.0)];
    HEAT_CAPACITY = "specific heat capacity", "J/(kg K)", [("J/(kg K)", 1.0), ("J/kg K", 1.0), ("J/kgK", 1.0), ("kJ/(kg K)", 1e3)];
    STIFFNESS = "spring stiffness", "N/m", [("N/m", 1.0), ("kN/m", 1e3)];
    MASS_FLUX = "mass flux", "kg/(m2 s)", [("kg/(m2 s)", 1.0), ("kg/m2 s", 1.0)];
    MOLAR_MASS = "molar mass", "kg/mol", [("kg/mol", 1.0), ("g/mol", 1e-3)];
    ACCELERATION = "acceleration", "m/s2", [("m/s2", 1.0)];
}

/// Parse `"2 mm"` (or `"2mm"`) as a quantity of dimension `dim`, in SI.
pub fn parse(text: &str, dim: &Dim) -> Result<f64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    // "1e-3 m": 'e' belongs to the number only when followed by a digit or sign.
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number with a unit"))?;
    let unit = unit.trim();
    if unit.is_empty() {
        return Ok(value);
    }
    dim.units
        .iter()
        .find(|(u, _)| *u == unit)
        .map(|(_, f)| value * f)
        .ok_or_else(|| {
            let ok: Vec<&str> = dim.units.iter().map(|(u, _)| *u).collect();
            format!(
                "`{text}`: unit `{unit}` is not a {} (use one of: {})",
                dim.name,
                ok.join(", ")
            )
        })
}

struct QVisitor(&'static Dim);

impl de::Visitor<'_> for QVisitor {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a {} as a number in {} or a string like \"1 {}\"",
            self.0.name, self.0.si, self.0.si
        )
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        parse(v, self.0).map_err(E::custom)
    }
}

macro_rules! deserializers {
    ($($f:ident => $d:ident),* $(,)?) => {
        $(
            #[doc = concat!("serde `deserialize_with` for a ", stringify!($d), " quantity.")]
            pub fn $f<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
                d.deserialize_any(QVisitor(&$d))
            }
        )*
    };
}

deserializers! {
    length => LENGTH, time => TIME, velocity => VELOCITY, density => DENSITY,
    temperature => TEMPERATURE, pressure => PRESSURE, viscosity => VISCOSITY,
    conductivity => CONDUCTIVITY, heat_capacity => HEAT_CAPACITY, stiffness => STIFFNESS,
    mass_flux => MASS_FLUX, molar_mass => MOLAR_MASS,
}

/// `deserialize_with` for an optional quantity.
pub mod opt {
    use super::*;
    macro_rules! opt_deserializers {
        ($($f:ident => $d:ident),* $(,)?) => {
            $(
                pub fn $f<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
                    d.deserialize_any(QVisitor(&$d)).map(Some)
                }
            )*
        };
    }
    opt_deserializers! { length => LENGTH, time => TIME, stiffness => STIFFNESS, temperature => TEMPERATURE, density => DENSITY }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn parses_units() {
        assert_eq!(parse("2 mm", &LENGTH).unwrap(), 0.002);
        assert_eq!(parse("2mm", &LENGTH).unwrap(), 0.002);
        assert_eq!(parse("1e-3 m", &LENGTH).unwrap(), 1e-3);
        assert_eq!(parse("0.5", &LENGTH).unwrap(), 0.5);
        let e = parse("2 kg", &LENGTH).unwrap_err();
        assert!(e.contains("kg") && e.contains("length"), "{e}");
    }
}
