//! The variable table: one list that generates `modelDescription.xml` *and* the value references
//! the unit code uses, so the two cannot drift.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// Type and start value of a variable (the start applies to every element of a block).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VarType {
    Real {
        start: Option<f64>,
        /// Start values element by element (a block whose cells start at different values,
        /// e.g. a field at its initial state): `len` entries that override `start`.
        /// Not serialized when absent, so a table without it hashes (GUID) as before.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        starts: Option<Vec<f64>>,
        /// Unit, e.g. "m/s" (declared in UnitDefinitions).
        unit: Option<String>,
        min: Option<f64>,
        max: Option<f64>,
        nominal: Option<f64>,
    },
    Integer {
        start: Option<i32>,
    },
    Boolean {
        start: Option<bool>,
    },
    String {
        start: Option<String>,
    },
}

/// One scalar variable (`len == 1`) or one field block of `len` consecutive value references.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarSpec {
    /// Base name, e.g. "porosity"; block elements are named by the shell's naming convention.
    pub name: String,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    pub ty: VarType,
    pub len: usize,
}

impl VarSpec {
    /// A Real scalar or block with a start value and unit.
    pub fn real(
        name: &str,
        description: &str,
        causality: Causality,
        variability: Variability,
        start: Option<f64>,
        unit: &str,
        len: usize,
    ) -> VarSpec {
        VarSpec {
            name: name.into(),
            description: description.into(),
            causality,
            variability,
            ty: VarType::Real {
                start,
                starts: None,
                unit: (!unit.is_empty()).then(|| unit.to_string()),
                min: None,
                max: None,
                nominal: None,
            },
            len,
        }
    }

    /// A Real block of `starts.len()` elements, element `k` starting at `starts[k]`.
    pub fn real_block(
        name: &str,
        description: &str,
        causality: Causality,
        variability: Variability,
        starts: Vec<f64>,
        unit: &str,
    ) -> VarSpec {
        let len = starts.len();
        let mut v = VarSpec::real(name, description, causality, variability, None, unit, len);
        if let VarType::Real { starts: s, .. } = &mut v.ty {
            *s = Some(starts);
        }
        v
    }

    /// The start value of element `k`, if any (Real only; see [`VarType::Real`]'s `starts`).
    pub fn real_start(&self, k: usize) -> Option<f64> {
        match &self.ty {
            VarType::Real { start, starts, .. } => {
                starts.as_ref().and_then(|s| s.get(k).copied()).or(*start)
            }
            _ => None,
        }
    }
}

/// The table of a unit's variables, in declaration order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VarTable {
    pub vars: Vec<VarSpec>,
}

/// The FMI base type of a variable. Value references are numbered per base type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BaseType {
    Real,
    Integer,
    Boolean,
    String,
}

impl BaseType {
    /// All four, in the order value-reference spaces are kept.
    pub const ALL: [BaseType; 4] = [
        BaseType::Real,
        BaseType::Integer,
        BaseType::Boolean,
        BaseType::String,
    ];
    fn index(self) -> usize {
        match self {
            BaseType::Real => 0,
            BaseType::Integer => 1,
            BaseType::Boolean => 2,
            BaseType::String => 3,
        }
    }
}

impl VarType {
    /// The FMI base type.
    pub fn base(&self) -> BaseType {
        match self {
            VarType::Real { .. } => BaseType::Real,
            VarType::Integer { .. } => BaseType::Integer,
            VarType::Boolean { .. } => BaseType::Boolean,
            VarType::String { .. } => BaseType::String,
        }
    }
    /// Whether a start value is given.
    pub fn has_start(&self) -> bool {
        match self {
            VarType::Real { start, starts, .. } => start.is_some() || starts.is_some(),
            VarType::Integer { start } => start.is_some(),
            VarType::Boolean { start } => start.is_some(),
            VarType::String { start } => start.is_some(),
        }
    }
}

impl VarSpec {
    /// A scalar String parameter (fixed) with a start value.
    pub fn string_parameter(name: &str, description: &str, start: &str) -> VarSpec {
        VarSpec {
            name: name.into(),
            description: description.into(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            ty: VarType::String {
                start: Some(start.into()),
            },
            len: 1,
        }
    }
}

/// How the elements of a block are named in modelDescription.xml. A variable with `len == 1`
/// is a scalar and keeps its base name under both conventions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum NamingConvention {
    /// `name[k]`, `k` the 0-based flat cell index; `variableNamingConvention="flat"`.
    #[default]
    Flat,
    /// `name[k]` with the 1-based index FMI structured names use (`name[k+1]` for cell k);
    /// `variableNamingConvention="structured"`.
    Structured,
}

impl NamingConvention {
    /// The convention the shell uses unless told otherwise.
    pub const DEFAULT: NamingConvention = NamingConvention::Flat;

    /// Name of element `k` (0-based) of a variable `base` of `len` elements.
    pub fn element_name(self, base: &str, len: usize, k: usize) -> String {
        if len == 1 {
            return base.to_string();
        }
        match self {
            NamingConvention::Flat => format!("{base}[{k}]"),
            NamingConvention::Structured => format!("{base}[{}]", k + 1),
        }
    }
    /// Inverse of [`NamingConvention::element_name`]: `(base, k)` of a name, `k` 0-based;
    /// `None` for a name without an index (a scalar).
    pub fn parse_element(self, name: &str) -> Option<(&str, usize)> {
        let open = name.rfind('[')?;
        let idx: usize = name.strip_suffix(']')?[open + 1..].parse().ok()?;
        let k = match self {
            NamingConvention::Flat => idx,
            NamingConvention::Structured => idx.checked_sub(1)?,
        };
        Some((&name[..open], k))
    }
    /// Value of the `variableNamingConvention` attribute.
    pub fn attribute(self) -> &'static str {
        match self {
            NamingConvention::Flat => "flat",
            NamingConvention::Structured => "structured",
        }
    }
}

/// One variable's range of value references.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VrBlock {
    /// First value reference.
    pub first: u32,
    /// Number of elements (consecutive value references).
    pub len: u32,
    /// Index of the variable in the table.
    pub var: usize,
}

/// Value reference -> (variable, element) lookup, one sorted list per base type
/// (binary search; built once per instance).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct VrMap {
    blocks: [Vec<VrBlock>; 4],
}

impl VrMap {
    /// The block containing `vr` of base type `base`.
    pub fn block(&self, base: BaseType, vr: u32) -> Option<&VrBlock> {
        let blocks = &self.blocks[base.index()];
        // Blocks are sorted and contiguous: the last block with first <= vr.
        let i = blocks.partition_point(|b| b.first <= vr);
        let b = blocks.get(i.checked_sub(1)?)?;
        (vr - b.first < b.len).then_some(b)
    }
    /// `(variable index, element)` of value reference `vr` of base type `base`.
    pub fn lookup(&self, base: BaseType, vr: u32) -> Option<(usize, usize)> {
        self.block(base, vr)
            .map(|b| (b.var, (vr - b.first) as usize))
    }
    /// Number of value references of base type `base` (they are `0 .. count`).
    pub fn count(&self, base: BaseType) -> u32 {
        self.blocks[base.index()]
            .last()
            .map_or(0, |b| b.first + b.len)
    }
    /// The blocks of one base type, in value-reference order.
    pub fn blocks(&self, base: BaseType) -> &[VrBlock] {
        &self.blocks[base.index()]
    }
}

impl VarTable {
    /// A table of `vars`.
    pub fn new(vars: Vec<VarSpec>) -> VarTable {
        VarTable { vars }
    }

    /// Index of the variable named `name` (base name).
    pub fn find(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v.name == name)
    }

    /// Value references: per base type, consecutive from 0 in table order, a block of `len`
    /// elements taking `len` consecutive references. Assumes a [`VarTable::validate`]d table
    /// (counts that overflow u32 saturate).
    pub fn vr_map(&self) -> VrMap {
        let mut map = VrMap::default();
        let mut next = [0u32; 4];
        for (var, v) in self.vars.iter().enumerate() {
            let t = v.ty.base().index();
            let len = u32::try_from(v.len).unwrap_or(u32::MAX);
            map.blocks[t].push(VrBlock {
                first: next[t],
                len,
                var,
            });
            next[t] = next[t].saturating_add(len);
        }
        map
    }

    /// First value reference of variable `var` (element `k` has `value_reference(var) + k`).
    pub fn value_reference(&self, var: usize) -> u32 {
        let t = self.vars[var].ty.base();
        self.vars[..var]
            .iter()
            .filter(|v| v.ty.base() == t)
            .fold(0u32, |n, v| {
                n.saturating_add(u32::try_from(v.len).unwrap_or(u32::MAX))
            })
    }

    /// Name of element `k` of variable `var` under `naming`.
    pub fn element_name(&self, var: usize, k: usize, naming: NamingConvention) -> String {
        let v = &self.vars[var];
        naming.element_name(&v.name, v.len, k)
    }

    /// `(variable, element)` of a scalar-variable name under `naming` (e.g. `"porosity[12]"`).
    pub fn find_element(&self, name: &str, naming: NamingConvention) -> Option<(usize, usize)> {
        if let Some(i) = self.find(name) {
            if self.vars[i].len == 1 {
                return Some((i, 0));
            }
        }
        let (base, k) = naming.parse_element(name)?;
        let i = self.find(base)?;
        (self.vars[i].len > 1 && k < self.vars[i].len).then_some((i, k))
    }

    /// Check the table against the FMI 2.0 rules the shell and the model description rely on.
    /// The error names the variable.
    pub fn validate(&self) -> Result<(), String> {
        let mut names = std::collections::HashSet::new();
        let mut counts = [0u64; 4];
        for v in &self.vars {
            let n = &v.name;
            if n.is_empty() || n.contains(['[', ']', '"', '<', '>', '&']) {
                return Err(format!(
                    "variable name {n:?} is empty or has a reserved character"
                ));
            }
            if !names.insert(n.as_str()) {
                return Err(format!("variable {n:?} is declared twice"));
            }
            if v.len == 0 {
                return Err(format!("variable {n:?} has len 0"));
            }
            let base = v.ty.base();
            if base == BaseType::String && v.len != 1 {
                return Err(format!("String variable {n:?} must be a scalar (len 1)"));
            }
            counts[base.index()] += v.len as u64;
            if counts[base.index()] > u64::from(u32::MAX) {
                return Err(format!("too many value references at variable {n:?}"));
            }
            if v.variability == Variability::Continuous && base != BaseType::Real {
                return Err(format!(
                    "variable {n:?}: only Real variables can be continuous"
                ));
            }
            use Causality as C;
            use Variability as V;
            let ok = match v.causality {
                C::Parameter | C::CalculatedParameter => {
                    matches!(v.variability, V::Fixed | V::Tunable)
                }
                C::Input => matches!(v.variability, V::Discrete | V::Continuous),
                C::Output | C::Local => true,
            };
            if !ok {
                return Err(format!(
                    "variable {n:?}: causality {:?} with variability {:?} is not allowed",
                    v.causality, v.variability
                ));
            }
            let needs_start =
                matches!(v.causality, C::Parameter | C::Input) || v.variability == V::Constant;
            if needs_start && !v.ty.has_start() {
                return Err(format!(
                    "variable {n:?} ({:?}, {:?}) needs a start value",
                    v.causality, v.variability
                ));
            }
            if let VarType::Real {
                starts: Some(s), ..
            } = &v.ty
            {
                if s.len() != v.len {
                    return Err(format!(
                        "variable {n:?}: {} start values for {} elements",
                        s.len(),
                        v.len
                    ));
                }
                if let Some(k) = s.iter().position(|x| !x.is_finite()) {
                    return Err(format!(
                        "variable {n:?}: start of element {k} is not finite"
                    ));
                }
            }
            if v.causality == C::CalculatedParameter && v.ty.has_start() {
                return Err(format!(
                    "calculated parameter {n:?} must not have a start value (initial=calculated)"
                ));
            }
        }
        Ok(())
    }

    /// A GUID that is a deterministic function of the table and `extra` (a unit passes its
    /// scene text): FNV-1a 128 over the bincode encoding of the table, a 0 byte and `extra`,
    /// formatted as `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
    pub fn guid(&self, extra: &str) -> String {
        let mut h = crate::hash::Fnv128::default();
        // bincode 1.3 (fixed-width integers, little endian) is deterministic for this data.
        h.write(&bincode::serialize(&self.vars).unwrap_or_default());
        h.write(&[0]);
        h.write(extra.as_bytes());
        h.uuid()
    }
}
