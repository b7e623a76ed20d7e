//! Connections between units and the coupling schemes that drive them.
//!
//! A [`Link`] moves one field block from an output of one unit to an input of another with one
//! get call and one set call. A [`Scheme`] decides the order of transfers and steps within a
//! macro step; each scheme is one small type behind that trait, so a new one (IQN-ILS, say) is
//! one new file.

use super::unit::{real_blocks, CoSimUnit, SavedState};
use super::MasterError;
use modeldescription::Causality;

/// One block transfer: `from.name` (an output) -> `to.name` (an input).
pub struct Link {
    pub from: usize,
    pub to: usize,
    pub from_name: String,
    pub to_name: String,
    from_vrs: Vec<u32>,
    to_vrs: Vec<u32>,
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

/// What a scheme reports for one macro step.
#[derive(Clone, Debug, Default)]
pub struct StepReport {
    /// Coupling iterations used (1 for explicit schemes).
    pub iterations: usize,
    /// Final scaled residual of the interface values (0 for explicit schemes).
    pub residual: f64,
}

/// A coupled system: the units and their links.
pub struct System {
    pub units: Vec<Box<dyn CoSimUnit>>,
    pub links: Connections,
}

/// A coupling scheme: how one macro step `[t, t + h]` is taken.
pub trait Scheme: Send {
    fn name(&self) -> String;
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError>;
}

/// Step one unit, naming it in the error.
fn step(units: &mut [Box<dyn CoSimUnit>], u: usize, t: f64, h: f64) -> Result<(), MasterError> {
    units[u].do_step(t, h).map_err(|e| MasterError::Unit {
        unit: units[u].name().to_string(),
        time: t,
        source: Box::new(e),
    })
}

/// Jacobi: every unit steps from the last exchanged values, all units in parallel threads.
pub struct Jacobi {
    pub extrapolate: bool,
    scratch: Vec<f64>,
}

impl Jacobi {
    pub fn new(extrapolate: bool) -> Self {
        Jacobi {
            extrapolate,
            scratch: Vec::new(),
        }
    }
}

impl Scheme for Jacobi {
    fn name(&self) -> String {
        format!(
            "jacobi{}",
            if self.extrapolate {
                "+extrapolation"
            } else {
                ""
            }
        )
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        sys.links.read(&mut sys.units, None)?;
        sys.links
            .write(&mut sys.units, None, self.extrapolate, &mut self.scratch)?;
        let results: Vec<Result<(), MasterError>> = std::thread::scope(|s| {
            let handles: Vec<_> = sys
                .units
                .iter_mut()
                .map(|u| {
                    s.spawn(move || {
                        u.do_step(t, h).map_err(|e| MasterError::Unit {
                            unit: u.name().to_string(),
                            time: t,
                            source: Box::new(e),
                        })
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(MasterError::Connection("a unit thread panicked".into()))
                    })
                })
                .collect()
        });
        for r in results {
            r?;
        }
        Ok(StepReport {
            iterations: 1,
            residual: 0.0,
        })
    }
}

/// Gauss-Seidel: units step one after another in `order`, each from the newest outputs.
pub struct GaussSeidel {
    pub order: Vec<usize>,
    pub label: String,
    pub extrapolate: bool,
    scratch: Vec<f64>,
}

impl GaussSeidel {
    pub fn new(order: Vec<usize>, label: &str, extrapolate: bool) -> Self {
        GaussSeidel {
            order,
            label: label.into(),
            extrapolate,
            scratch: Vec::new(),
        }
    }
}

impl Scheme for GaussSeidel {
    fn name(&self) -> String {
        format!(
            "gauss_seidel_{}{}",
            self.label,
            if self.extrapolate {
                "+extrapolation"
            } else {
                ""
            }
        )
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        for (n, &u) in self.order.iter().enumerate() {
            sys.links.read(&mut sys.units, Some(u))?;
            // Only the first unit steps from values of the past; later ones get values at t + h.
            let extra = self.extrapolate && n == 0;
            sys.links
                .write(&mut sys.units, Some(u), extra, &mut self.scratch)?;
            step(&mut sys.units, u, t, h)?;
        }
        Ok(StepReport {
            iterations: 1,
            residual: 0.0,
        })
    }
}

/// Relaxation of the interface values in the iterative scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Relaxation {
    Constant(f64),
    /// Aitken's dynamic relaxation, starting from (and bounded by) the given factor.
    Aitken(f64),
}

/// Iterative (implicit) coupling: each macro step is repeated from saved states
/// (fmi2GetFMUstate / SetFMUstate) until the interface values at `t + h` stop changing.
pub struct Iterative {
    pub relaxation: Relaxation,
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Residual history of the last step (logged).
    pub history: Vec<f64>,
}

impl Iterative {
    pub fn new(relaxation: Relaxation, tolerance: f64, max_iterations: usize) -> Self {
        Iterative {
            relaxation,
            tolerance,
            max_iterations: max_iterations.max(1),
            history: Vec::new(),
        }
    }
}

/// Scale of a link's values, so that fields in Pa and in 1 can share one residual.
fn scale(v: &[f64]) -> f64 {
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    if rms > 0.0 {
        rms
    } else {
        1.0
    }
}

impl Scheme for Iterative {
    fn name(&self) -> String {
        match self.relaxation {
            Relaxation::Constant(w) => format!("iterative(constant {w})"),
            Relaxation::Aitken(w) => format!("iterative(aitken {w})"),
        }
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError> {
        let n = sys.units.len();
        let mut saved: Vec<SavedState> = Vec::with_capacity(n);
        for u in sys.units.iter_mut() {
            saved.push(u.save()?);
        }
        // x: the interface values held over the step; start from the current outputs.
        sys.links.read(&mut sys.units, None)?;
        let mut x: Vec<Vec<f64>> = sys.links.links.iter().map(|l| l.value.clone()).collect();
        let scales: Vec<f64> = x.iter().map(|v| scale(v)).collect();
        let mut r_prev: Option<Vec<Vec<f64>>> = None;
        let mut omega = match self.relaxation {
            Relaxation::Constant(w) | Relaxation::Aitken(w) => w,
        };
        self.history.clear();
        let mut report = StepReport::default();
        let result = (|| {
            for k in 0..self.max_iterations {
                if k > 0 {
                    for (u, s) in sys.units.iter_mut().zip(&saved) {
                        u.restore(s)?;
                    }
                }
                for (l, xv) in sys.links.links.iter_mut().zip(&x) {
                    l.value.copy_from_slice(xv);
                }
                let mut s = Vec::new();
                sys.links.write(&mut sys.units, None, false, &mut s)?;
                for u in 0..n {
                    step(&mut sys.units, u, t, h)?;
                }
                // y: the outputs at t + h that these inputs produced.
                let mut r: Vec<Vec<f64>> = Vec::with_capacity(x.len());
                let mut norm2 = 0.0;
                for (li, l) in sys.links.links.iter().enumerate() {
                    let mut y = vec![0.0; l.value.len()];
                    sys.units[l.from].get_real(&l.from_vrs, &mut y)?;
                    let rv: Vec<f64> = y
                        .iter()
                        .zip(&x[li])
                        .map(|(y, x)| (y - x) / scales[li])
                        .collect();
                    norm2 += rv.iter().map(|v| v * v).sum::<f64>() / rv.len().max(1) as f64;
                    r.push(rv);
                }
                let res = (norm2 / x.len().max(1) as f64).sqrt();
                self.history.push(res);
                report = StepReport {
                    iterations: k + 1,
                    residual: res,
                };
                if res <= self.tolerance || k + 1 == self.max_iterations {
                    break;
                }
                if let (Relaxation::Aitken(w0), Some(rp)) = (self.relaxation, &r_prev) {
                    let (mut num, mut den) = (0.0, 0.0);
                    for (a, b) in rp.iter().zip(&r) {
                        for (p, c) in a.iter().zip(b) {
                            num += p * (c - p);
                            den += (c - p) * (c - p);
                        }
                    }
                    if den > 0.0 {
                        omega = (-omega * num / den).clamp(-w0.abs().max(1.0), 1.0);
                        if omega.abs() < 1e-3 {
                            omega = w0;
                        }
                    }
                }
                for ((xv, rv), sc) in x.iter_mut().zip(&r).zip(&scales) {
                    for (xi, ri) in xv.iter_mut().zip(rv) {
                        *xi += omega * ri * sc;
                    }
                }
                r_prev = Some(r);
            }
            Ok::<(), MasterError>(())
        })();
        for (u, s) in sys.units.iter_mut().zip(saved) {
            u.free_state(s);
        }
        result?;
        log::debug!(
            "t = {t:.6} s: {} iterations, residuals {:?}",
            report.iterations,
            self.history
        );
        Ok(report)
    }
}

/// Build a scheme from its name (CLI flag or scene).
pub fn scheme_from_name(
    name: &str,
    units: &[Box<dyn CoSimUnit>],
    c: &crate::scene::Coupling,
) -> Result<Box<dyn Scheme>, MasterError> {
    let index = |n: &str| {
        units.iter().position(|u| u.name() == n).ok_or_else(|| {
            MasterError::Connection(format!("scheme `{name}` needs a unit named `{n}`"))
        })
    };
    Ok(match name {
        "jacobi" => Box::new(Jacobi::new(c.extrapolate)),
        "gauss_seidel_dem_first" => {
            Box::new(GaussSeidel::new(vec![index("dem")?, index("gas")?], "dem_first", c.extrapolate))
        }
        "gauss_seidel_gas_first" => {
            Box::new(GaussSeidel::new(vec![index("gas")?, index("dem")?], "gas_first", c.extrapolate))
        }
        "iterative" => {
            let relax = match c.relaxation.as_str() {
                "constant" => Relaxation::Constant(c.omega),
                "aitken" => Relaxation::Aitken(c.omega),
                other => {
                    return Err(MasterError::Connection(format!(
                        "coupling.relaxation = \"{other}\": use \"constant\" or \"aitken\""
                    )))
                }
            };
            Box::new(Iterative::new(relax, c.tolerance, c.max_iterations))
        }
        other => {
            return Err(MasterError::Connection(format!(
                "unknown coupling scheme `{other}`: use jacobi, gauss_seidel_dem_first, gauss_seidel_gas_first or iterative"
            )))
        }
    })
}
