//! The gas's transport properties as functions of its temperature: viscosity mu(T) and
//! conductivity k_f(T), the scene's `gas.properties`. Both units use the same law: the gas
//! solver for its viscous stresses and its conduction (seed Eq. 21, `eps k_eff`), the DEM for
//! the drag closures (beta, Re) and Gunn's Nu (Re, Pr) at each particle, with the gas
//! temperature interpolated to the particle. Cp stays constant.
//!
//! A law is anchored at the scene's values: `gas.viscosity` and `gas.conductivity` are mu and
//! k_f at the reference temperature `gas.temperature` (the initial gas temperature, 300 K in
//! the seed's scenes), so a gas at that temperature has the scene's values, bit for bit.
//! A new law is one new variant of [`PropertyLaw`] and [`GasProperties`].

use serde::{Deserialize, Deserializer, Serialize};

/// Sutherland's constant of air's viscosity \[K\]: White, Viscous Fluid Flow (Table 1-2,
/// Sutherland's law for gases), S = 110.4 K for air, the U.S. Standard Atmosphere (1976)
/// value (rounded to 111 K, mu at 900 K moves by 0.1 %).
/// Universal gas constant \[J/(mol K)\].
pub const R_GAS: f64 = 8.314_462_618;

pub const AIR_SUTHERLAND_MU: f64 = 110.4;
/// Sutherland's constant of air's thermal conductivity \[K\]: White, Viscous Fluid Flow
/// (Table 1-3, Sutherland's law for the conductivity of gases), S = 194 K for air.
pub const AIR_SUTHERLAND_K: f64 = 194.0;

/// The scene's choice (`gas.properties`). An unknown name is refused naming the key, the
/// value and the names known.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PropertyLaw {
    /// mu and k_f constant: the scene's values at every temperature (the seed's model).
    #[default]
    Constant,
    /// Air after Sutherland's law, mu and k_f each `x_ref (T/T_ref)^1.5 (T_ref + S)/(T + S)`
    /// with S = [`AIR_SUTHERLAND_MU`] for mu and [`AIR_SUTHERLAND_K`] for k_f.
    Sutherland,
}

impl PropertyLaw {
    /// Every law with its scene name.
    pub const ALL: [(PropertyLaw, &'static str); 2] = [
        (PropertyLaw::Constant, "constant"),
        (PropertyLaw::Sutherland, "sutherland"),
    ];

    /// The law of a scene name.
    pub fn from_name(name: &str) -> Option<PropertyLaw> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(l, _)| *l)
    }

    pub fn is_constant(&self) -> bool {
        *self == PropertyLaw::Constant
    }

    /// The law anchored at viscosity `mu_ref` and conductivity `k_ref` at `t_ref`.
    pub fn anchored(self, mu_ref: f64, k_ref: f64, t_ref: f64) -> GasProperties {
        match self {
            PropertyLaw::Constant => GasProperties::Constant {
                mu: mu_ref,
                k: k_ref,
            },
            PropertyLaw::Sutherland => GasProperties::Sutherland {
                mu_ref,
                k_ref,
                t_ref,
            },
        }
    }
}

impl<'de> Deserialize<'de> for PropertyLaw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<PropertyLaw, D::Error> {
        let name = String::deserialize(d)?;
        PropertyLaw::from_name(&name).ok_or_else(|| {
            let known: Vec<&str> = PropertyLaw::ALL.iter().map(|(_, n)| *n).collect();
            serde::de::Error::custom(format!(
                "key `gas.properties` = \"{name}\": unknown law, use one of {}",
                known.join(", ")
            ))
        })
    }
}

/// mu(T) and k_f(T) of one gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GasProperties {
    /// The same values at every temperature.
    Constant { mu: f64, k: f64 },
    /// Sutherland's law for air through (`t_ref`, `mu_ref`) and (`t_ref`, `k_ref`).
    Sutherland { mu_ref: f64, k_ref: f64, t_ref: f64 },
}

/// Sutherland's factor `(t/t_ref)^1.5 (t_ref + s)/(t + s)`: exactly 1 at `t == t_ref`.
#[inline]
pub fn sutherland(t: f64, t_ref: f64, s: f64) -> f64 {
    let r = t / t_ref;
    r * r.sqrt() * ((t_ref + s) / (t + s))
}

impl GasProperties {
    /// Whether mu and k_f are the same at every temperature.
    #[inline]
    pub fn is_constant(&self) -> bool {
        matches!(self, GasProperties::Constant { .. })
    }

    /// Dynamic viscosity \[Pa s\] at temperature `t` \[K\].
    #[inline]
    pub fn viscosity(&self, t: f64) -> f64 {
        match *self {
            GasProperties::Constant { mu, .. } => mu,
            GasProperties::Sutherland { mu_ref, t_ref, .. } => {
                mu_ref * sutherland(t, t_ref, AIR_SUTHERLAND_MU)
            }
        }
    }

    /// Thermal conductivity \[W/(m K)\] at temperature `t` \[K\].
    #[inline]
    pub fn conductivity(&self, t: f64) -> f64 {
        match *self {
            GasProperties::Constant { k, .. } => k,
            GasProperties::Sutherland { k_ref, t_ref, .. } => {
                k_ref * sutherland(t, t_ref, AIR_SUTHERLAND_K)
            }
        }
    }
}
