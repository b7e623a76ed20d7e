//! Connections between units: a [`Link`] moves one field block from an output of one unit to
//! an input of another with one get call and one set call. The schemes that order transfers and
//! steps are in [`super::schemes`].

use super::unit::{real_blocks, CoSimUnit};
use super::MasterError;
use modeldescription::Causality;

/// One block transfer: `from.name` (an output) -> `to.name` (an input).
pub struct Link {
    pub from: usize,
    pub to: usize,
    pub from_name: String,
    pub to_name: String,
    pub(crate) from_vrs: Vec<u32>,
    pub(crate) to_vrs: Vec<u32>,
    /// The value last set on the input.
    pub value: Vec<f64>,
    /// The value set before that (for extrapolation).
    pub previous: Vec<f64>,
    /// Whether `previous` holds a value yet.
    has_previous: bool,
}

/// All links of a coupled system.
pub struct Connections {
    pub links: Vec<Link>,
}

impl Connections {
    /// Match every output block of one unit to the input block of the same name (and length)
    /// of another.
    pub fn by_name(units: &[Box<dyn CoSimUnit>]) -> Result<Connections, MasterError> {
        let mut pairs = Vec::new();
        for (a, ua) in units.iter().enumerate() {
            for (name, out) in real_blocks(ua.description()) {
                if out.causality != Causality::Output {
                    continue;
                }
                for (b, ub) in units.iter().enumerate() {
                    if a == b {
                        continue;
                    }
                    if let Some(inp) = real_blocks(ub.description()).get(&name) {
                        if inp.causality == Causality::Input {
                            pairs.push((a, name.clone(), b, name.clone()));
                        }
                    }
                }
            }
        }
        Connections::from_pairs(units, &pairs)
    }

    /// Explicit links `(from unit, output block, to unit, input block)`.
    pub fn from_pairs(
        units: &[Box<dyn CoSimUnit>],
        pairs: &[(usize, String, usize, String)],
    ) -> Result<Connections, MasterError> {
        let mut links = Vec::new();
        for (a, out_name, b, in_name) in pairs {
            let find = |u: usize, n: &str, want: Causality| {
                let blocks = real_blocks(units[u].description());
                match blocks.get(n) {
                    Some(bl) if bl.causality == want => Ok(bl.clone()),
                    Some(bl) => Err(MasterError::Connection(format!(
                        "{}: `{n}` is {:?}, not {:?}",
                        units[u].name(),
                        bl.causality,
                        want
                    ))),
                    None => Err(MasterError::Connection(format!(
                        "{}: no Real variable or block named `{n}`",
                        units[u].name()
                    ))),
                }
            };
            let o = find(*a, out_name, Causality::Output)?;
            let i = find(*b, in_name, Causality::Input)?;
            if o.len != i.len {
                return Err(MasterError::Connection(format!(
                    "{}.{out_name} has {} elements but {}.{in_name} has {}",
                    units[*a].name(),
                    o.len,
                    units[*b].name(),
                    i.len
                )));
            }
            links.push(Link {
                from: *a,
                to: *b,
                from_name: out_name.clone(),
                to_name: in_name.clone(),
                from_vrs: (o.first_vr..o.first_vr + o.len as u32).collect(),
                to_vrs: (i.first_vr..i.first_vr + i.len as u32).collect(),
                value: vec![0.0; o.len],
                previous: vec![0.0; o.len],
                has_previous: false,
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
            std::mem::swap(&mut l.previous, &mut l.value);
            l.has_previous = true;
            units[l.from].get_real(&l.from_vrs, &mut l.value)?;
        }
        Ok(())
    }

    /// Set the link buffers on the inputs of unit `to` (or all). With `extrapolate`, set
    /// `2 value - previous` (linear extrapolation to the end of the macro step).
    pub fn write(
        &self,
        units: &mut [Box<dyn CoSimUnit>],
        to: Option<usize>,
        extrapolate: bool,
        scratch: &mut Vec<f64>,
    ) -> Result<(), MasterError> {
        for l in self.links.iter().filter(|l| to.is_none_or(|t| l.to == t)) {
            if extrapolate && l.has_previous {
                scratch.clear();
                scratch.extend(l.value.iter().zip(&l.previous).map(|(v, p)| 2.0 * v - p));
                units[l.to].set_real(&l.to_vrs, scratch)?;
            } else {
                units[l.to].set_real(&l.to_vrs, &l.value)?;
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
