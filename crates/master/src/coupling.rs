//! Connections between units: a [`Link`] moves one block (a field, a scalar, or one element
//! such as `y[2]`) from an output of one unit to an input of another with one get call and one
//! set call, for any base type (Real, Integer and Enumeration, Boolean, String). The schemes
//! that order transfers and steps are in [`super::schemes`].

use super::unit::{blocks, resolve, Block, CoSimUnit};
use super::MasterError;
use modeldescription::{BaseType, Causality, ModelDescription};

/// The values a non-Real link carries.
#[derive(Clone, Debug, PartialEq)]
pub enum Discrete {
    /// A Real link (its values are in [`Link::value`]).
    None,
    Integer(Vec<i32>),
    Boolean(Vec<bool>),
    String(Vec<String>),
}

/// One block transfer: `from.name` (an output) -> `to.name` (an input).
pub struct Link {
    pub from: usize,
    pub to: usize,
    pub from_name: String,
    pub to_name: String,
    /// The base type of both ends.
    pub ty: BaseType,
    pub(crate) from_vrs: Vec<u32>,
    pub(crate) to_vrs: Vec<u32>,
    /// The Real value last set on the input (empty for other types).
    pub value: Vec<f64>,
    /// The Real value set before that (for extrapolation).
    pub previous: Vec<f64>,
    /// Whether `previous` holds a value yet.
    pub has_previous: bool,
    /// Whether `value` holds one read from the output (not the zeros it starts with).
    pub has_value: bool,
    /// The value of an Integer, Boolean or String link.
    pub discrete: Discrete,
    /// Per element of a Real link, the receiving input's declared `[min, max]` (empty when it
    /// declares none): values the master makes up (extrapolated, relaxed, quasi-Newton) are
    /// kept within them, as the unit would refuse anything outside.
    pub bounds: Vec<(f64, f64)>,
}

impl Link {
    /// Clamp `v` (this link's values) to the receiving input's declared range.
    pub fn keep_in_bounds(&self, v: &mut [f64]) {
        for (x, &(lo, hi)) in v.iter_mut().zip(&self.bounds) {
            *x = x.clamp(lo, hi);
        }
    }
}

/// The declared `[min, max]` of each of `vrs` (Real variables of `md`); empty if none is bounded.
fn declared_bounds(md: &ModelDescription, vrs: &[u32]) -> Vec<(f64, f64)> {
    let declared: std::collections::HashMap<u32, (f64, f64)> = md
        .model_variables
        .iter()
        .filter_map(|v| {
            let a = v.real().filter(|a| a.min.is_some() || a.max.is_some())?;
            let lo = a.min.unwrap_or(f64::NEG_INFINITY);
            Some((v.value_reference, (lo, a.max.unwrap_or(f64::INFINITY))))
        })
        .collect();
    if !vrs.iter().any(|vr| declared.contains_key(vr)) {
        return Vec::new();
    }
    vrs.iter()
        .map(|vr| {
            declared
                .get(vr)
                .copied()
                .unwrap_or((f64::NEG_INFINITY, f64::INFINITY))
        })
        .collect()
}

/// All links of a coupled system.
pub struct Connections {
    pub links: Vec<Link>,
}

impl Connections {
    /// Match every output block of one unit to the input block of the same name, base type and
    /// length of another.
    pub fn by_name(units: &[Box<dyn CoSimUnit>]) -> Result<Connections, MasterError> {
        let mut pairs = Vec::new();
        let all: Vec<_> = units.iter().map(|u| blocks(u.description())).collect();
        for (a, ba) in all.iter().enumerate() {
            for (name, out) in ba {
                if out.causality != Causality::Output {
                    continue;
                }
                for (b, bb) in all.iter().enumerate() {
                    if a == b {
                        continue;
                    }
                    if let Some(inp) = bb.get(name) {
                        if inp.causality == Causality::Input && inp.ty == out.ty {
                            pairs.push((a, name.clone(), b, name.clone()));
                        }
                    }
                }
            }
        }
        Connections::from_pairs(units, &pairs)
    }

    /// Explicit links `(from unit, output, to unit, input)`; an output or input is a variable
    /// name (`x`, or an element `y[2]`) or the base name of a block (`porosity`).
    pub fn from_pairs(
        units: &[Box<dyn CoSimUnit>],
        pairs: &[(usize, String, usize, String)],
    ) -> Result<Connections, MasterError> {
        let mut links = Vec::new();
        for (a, out_name, b, in_name) in pairs {
            let find = |u: usize, n: &str, want: Causality| -> Result<Block, MasterError> {
                match resolve(units[u].description(), n) {
                    Some(bl) if bl.causality == want => Ok(bl),
                    Some(bl) => Err(MasterError::Connection(format!(
                        "{}: `{n}` is {:?}, not {:?}",
                        units[u].name(),
                        bl.causality,
                        want
                    ))),
                    None => Err(MasterError::Connection(format!(
                        "{}: no variable or block named `{n}`",
                        units[u].name()
                    ))),
                }
            };
            let o = find(*a, out_name, Causality::Output)?;
            let i = find(*b, in_name, Causality::Input)?;
            if o.ty != i.ty {
                return Err(MasterError::Connection(format!(
                    "{}.{out_name} is {:?} but {}.{in_name} is {:?}",
                    units[*a].name(),
                    o.ty,
                    units[*b].name(),
                    i.ty
                )));
            }
            if o.len != i.len {
                return Err(MasterError::Connection(format!(
                    "{}.{out_name} has {} elements but {}.{in_name} has {}",
                    units[*a].name(),
                    o.len,
                    units[*b].name(),
                    i.len
                )));
            }
            let n = o.len;
            let (value, discrete) = match o.ty {
                BaseType::Real => (vec![0.0; n], Discrete::None),
                BaseType::Integer => (Vec::new(), Discrete::Integer(vec![0; n])),
                BaseType::Boolean => (Vec::new(), Discrete::Boolean(vec![false; n])),
                BaseType::String => (Vec::new(), Discrete::String(vec![String::new(); n])),
            };
            let bounds = if o.ty == BaseType::Real {
                declared_bounds(units[*b].description(), &i.vrs())
            } else {
                Vec::new()
            };
            links.push(Link {
                bounds,
                from: *a,
                to: *b,
                from_name: out_name.clone(),
                to_name: in_name.clone(),
                ty: o.ty,
                from_vrs: o.vrs(),
                to_vrs: i.vrs(),
                previous: value.clone(),
                value,
                has_previous: false,
                has_value: false,
                discrete,
            });
        }
        Ok(Connections { links })
    }

    /// Read the current outputs feeding unit `to` (or all, with `None`) into the link buffers.
    pub fn read(
        &mut self,
        units: &mut [Box<dyn CoSimUnit>],
        to: Option<usize>,
    ) -> Result<(), MasterError> {
        for l in self
            .links
            .iter_mut()
            .filter(|l| to.is_none_or(|t| l.to == t))
        {
            let u = &mut units[l.from];
            match &mut l.discrete {
                Discrete::None => {
                    // The first read has no previous value: extrapolating from the initial
                    // zeros would send 2 v (a porosity of 1.2 at t = 0).
                    std::mem::swap(&mut l.previous, &mut l.value);
                    l.has_previous = l.has_value;
                    u.get_real(&l.from_vrs, &mut l.value)?;
                    l.has_value = true;
                }
                Discrete::Integer(v) => u.get_integer(&l.from_vrs, v)?,
                Discrete::Boolean(v) => u.get_boolean(&l.from_vrs, v)?,
                Discrete::String(v) => *v = u.get_strings(&l.from_vrs)?,
            }
        }
        Ok(())
    }

    /// Set the link buffers on the inputs of unit `to` (or all). With `extrapolate`, Real links
    /// set `2 value - previous` (linear extrapolation to the end of the macro step); other
    /// types are piecewise constant.
    pub fn write(
        &self,
        units: &mut [Box<dyn CoSimUnit>],
        to: Option<usize>,
        extrapolate: bool,
        scratch: &mut Vec<f64>,
    ) -> Result<(), MasterError> {
        for l in self.links.iter().filter(|l| to.is_none_or(|t| l.to == t)) {
            let u = &mut units[l.to];
            match &l.discrete {
                Discrete::None if extrapolate && l.has_previous => {
                    scratch.clear();
                    scratch.extend(l.value.iter().zip(&l.previous).map(|(v, p)| 2.0 * v - p));
                    // A porosity of 0.99 rising by 0.02 extrapolates past 1.
                    l.keep_in_bounds(scratch);
                    u.set_real(&l.to_vrs, scratch)?;
                }
                Discrete::None => u.set_real(&l.to_vrs, &l.value)?,
                Discrete::Integer(v) => u.set_integer(&l.to_vrs, v)?,
                Discrete::Boolean(v) => u.set_boolean(&l.to_vrs, v)?,
                Discrete::String(v) => {
                    for (vr, s) in l.to_vrs.iter().zip(v) {
                        u.set_string(*vr, s)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Read then write (a plain transfer) for the inputs of `to` (or all).
    pub fn transfer(
        &mut self,
        units: &mut [Box<dyn CoSimUnit>],
        to: Option<usize>,
    ) -> Result<(), MasterError> {
        self.read(units, to)?;
        let mut s = Vec::new();
        self.write(units, to, false, &mut s)
    }
}

/// A coupled system: the units and their links.
pub struct System {
    pub units: Vec<Box<dyn CoSimUnit>>,
    pub links: Connections,
}
