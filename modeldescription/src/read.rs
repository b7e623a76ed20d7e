//! Reader: a hand-written event parser over `quick_xml::Reader` that knows the byte offset of every
//! element and attribute value, so each error names line, column and element.
//!
//! Validation happens while parsing (where the offending text position is known): fmiVersion,
//! one type element per ScalarVariable, value references unique per base type, Unknown and
//! derivative indices within the variable list, numbers that parse.

use crate::error::Error;
use crate::types::*;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::borrow::Cow;
use std::collections::HashMap;
use std::str::FromStr;

/// A start tag (`<X ...>` or `<X .../>`) with its position.
struct Elem<'a> {
    name: &'a str,
    /// Byte offset of `<`.
    offset: usize,
    /// `<X/>`: no children follow.
    empty: bool,
    /// (name, raw value, byte offset of value) in document order.
    attrs: Vec<(&'a str, &'a str, usize)>,
}

struct Parser<'a> {
    src: &'a str,
    reader: Reader<&'a [u8]>,
}

/// The sub-slice of `src` that `part` points into (quick-xml borrows from the input).
fn offset_in(src: &str, part: &[u8]) -> Option<usize> {
    let start = src.as_ptr() as usize;
    let p = part.as_ptr() as usize;
    (p >= start && p + part.len() <= start + src.len()).then(|| p - start)
}

impl<'a> Parser<'a> {
    fn new(src: &'a str) -> Parser<'a> {
        let mut reader = Reader::from_str(src);
        let cfg = reader.config_mut();
        cfg.check_end_names = true;
        cfg.trim_text(false);
        Parser { src, reader }
    }

    fn err(&self, offset: usize, element: &str, message: impl std::fmt::Display) -> Error {
        Error::at(self.src, offset, element, message)
    }

    /// The next event and the byte offset where it starts.
    fn next(&mut self, element: &str) -> Result<(usize, Event<'a>), Error> {
        let offset = self.reader.buffer_position() as usize;
        match self.reader.read_event() {
            Ok(ev) => Ok((offset, ev)),
            Err(e) => Err(self.err(self.reader.error_position() as usize, element, e)),
        }
    }

    fn elem(&self, start: &BytesStart<'a>, offset: usize, empty: bool) -> Result<Elem<'a>, Error> {
        let name_bytes = start.name().into_inner();
        let name = offset_in(self.src, name_bytes)
            .map(|o| &self.src[o..o + name_bytes.len()])
            .unwrap_or("?");
        let mut attrs = Vec::new();
        for a in start.attributes() {
            let a = a.map_err(|e| self.err(offset, name, e))?;
            let key = a.key.into_inner();
            let (Some(ko), Some(vo)) = (offset_in(self.src, key), offset_in(self.src, &a.value))
            else {
                return Err(self.err(offset, name, "attribute not borrowed from input"));
            };
            attrs.push((
                &self.src[ko..ko + key.len()],
                &self.src[vo..vo + a.value.len()],
                vo,
            ));
        }
        Ok(Elem {
            name,
            offset,
            empty,
            attrs,
        })
    }

    /// The next child element of `parent`, or `None` at its end tag.
    /// Whitespace, comments and processing instructions are skipped; other text is an error.
    fn next_child(&mut self, parent: &Elem<'a>) -> Result<Option<Elem<'a>>, Error> {
        if parent.empty {
            return Ok(None);
        }
        loop {
            let (offset, ev) = self.next(parent.name)?;
            match ev {
                Event::Start(s) => return self.elem(&s, offset, false).map(Some),
                Event::Empty(s) => return self.elem(&s, offset, true).map(Some),
                Event::End(_) => return Ok(None),
                Event::Text(t) => {
                    if !t.iter().all(u8::is_ascii_whitespace) {
                        let text = String::from_utf8_lossy(&t);
                        return Err(self.err(
                            offset,
                            parent.name,
                            format!("unexpected text {:?}", text.trim()),
                        ));
                    }
                }
                Event::CData(_) => {
                    return Err(self.err(offset, parent.name, "unexpected CDATA section"))
                }
                Event::Comment(_) | Event::PI(_) => {}
                Event::Decl(_) | Event::DocType(_) => {
                    return Err(self.err(offset, parent.name, "unexpected declaration"))
                }
                Event::Eof => {
                    return Err(self.err(
                        parent.offset,
                        parent.name,
                        format!("<{}> is not closed before the end of the file", parent.name),
                    ))
                }
            }
        }
    }

    /// Skip the content of `e` (for elements whose content is not interpreted), returning the
    /// inner XML verbatim.
    fn raw_content(&mut self, e: &Elem<'a>) -> Result<&'a str, Error> {
        if e.empty {
            return Ok("");
        }
        let name = quick_xml::name::QName(e.name.as_bytes());
        match self.reader.read_to_end(name) {
            Ok(span) => Ok(&self.src[span.start as usize..span.end as usize]),
            Err(err) => {
                let pos = self.reader.error_position() as usize;
                // Running off the end means this element was never closed: point at its start.
                let pos = if pos >= self.src.len() { e.offset } else { pos };
                Err(self.err(pos, e.name, err))
            }
        }
    }

    /// An element that must have no children.
    fn no_children(&mut self, e: &Elem<'a>) -> Result<(), Error> {
        if let Some(c) = self.next_child(e)? {
            return Err(unexpected(self, &c, e.name));
        }
        Ok(())
    }
}

fn unexpected(p: &Parser, c: &Elem, parent: &str) -> Error {
    p.err(
        c.offset,
        parent,
        format!("unexpected element <{}> in <{}>", c.name, parent),
    )
}

/// Attribute access with positioned errors.
impl<'a> Elem<'a> {
    fn raw(&self, key: &str) -> Option<(&'a str, usize)> {
        self.attrs
            .iter()
            .find(|(k, _, _)| *k == key)
            .map(|&(_, v, o)| (v, o))
    }

    fn opt_str(&self, p: &Parser, key: &str) -> Result<Option<String>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => match quick_xml::escape::unescape(v) {
                Ok(s) => Ok(Some(s.into_owned())),
                Err(e) => Err(p.err(o, self.name, format!("attribute {key}: {e}"))),
            },
        }
    }

    fn req_str(&self, p: &Parser, key: &str) -> Result<String, Error> {
        self.opt_str(p, key)?
            .ok_or_else(|| p.err(self.offset, self.name, format!("missing attribute {key}")))
    }

    /// Parse an attribute with `parse`, naming `what` (e.g. "an integer") when it fails.
    fn opt_parse<T>(
        &self,
        p: &Parser,
        key: &str,
        what: &str,
        parse: impl Fn(&str) -> Option<T>,
    ) -> Result<Option<T>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => {
                let text: Cow<str> = quick_xml::escape::unescape(v).unwrap_or(Cow::Borrowed(v));
                parse(text.trim()).map(Some).ok_or_else(|| {
                    p.err(
                        o,
                        self.name,
                        format!("attribute {key}=\"{text}\" is not {what}"),
                    )
                })
            }
        }
    }

    fn opt_num<T: FromStr>(&self, p: &Parser, key: &str, what: &str) -> Result<Option<T>, Error> {
        self.opt_parse(p, key, what, |s| s.parse().ok())
    }

    fn opt_f64(&self, p: &Parser, key: &str) -> Result<Option<f64>, Error> {
        // Rust's parser accepts xs:double's INF, -INF and NaN as well.
        self.opt_num(p, key, "a number")
    }

    fn opt_i32(&self, p: &Parser, key: &str) -> Result<Option<i32>, Error> {
        self.opt_num(p, key, "an integer")
    }

    fn opt_u32(&self, p: &Parser, key: &str) -> Result<Option<u32>, Error> {
        self.opt_num(p, key, "an unsigned integer")
    }

    fn req_u32(&self, p: &Parser, key: &str) -> Result<u32, Error> {
        self.opt_u32(p, key)?
            .ok_or_else(|| p.err(self.offset, self.name, format!("missing attribute {key}")))
    }

    fn opt_bool(&self, p: &Parser, key: &str) -> Result<Option<bool>, Error> {
        self.opt_parse(p, key, "a boolean (true/false)", |s| match s {
            "true" | "1" => Some(true),
            "false" | "0" => Some(false),
            _ => None,
        })
    }

    fn flag(&self, p: &Parser, key: &str) -> Result<bool, Error> {
        Ok(self.opt_bool(p, key)?.unwrap_or(false))
    }

    /// An enumerated attribute: `values` maps the XML spelling to the value.
    fn opt_enum<T: Copy>(
        &self,
        p: &Parser,
        key: &str,
        values: &[(&str, T)],
    ) -> Result<Option<T>, Error> {
        match self.raw(key) {
            None => Ok(None),
            Some((v, o)) => values
                .iter()
                .find(|(s, _)| *s == v)
                .map(|&(_, t)| Some(t))
                .ok_or_else(|| {
                    let allowed: Vec<&str> = values.iter().map(|(s, _)| *s).collect();
                    p.err(
                        o,
                        self.name,
                        format!(
                            "attribute {key}=\"{v}\" is not one of {}",
                            allowed.join(", ")
                        ),
                    )
                }),
        }
    }
}

const CAUSALITIES: &[(&str, Causality)] = &[
    ("parameter", Causality::Parameter),
    ("calculatedParameter", Causality::CalculatedParameter),
    ("input", Causality::Input),
    ("output", Causality::Output),
    ("local", Causality::Local),
    ("independent", Causality::Independent),
];
const VARIABILITIES: &[(&str, Variability)] = &[
    ("constant", Variability::Constant),
    ("fixed", Variability::Fixed),
    ("tunable", Variability::Tunable),
    ("discrete", Variability::Discrete),
    ("continuous", Variability::Continuous),
];
const INITIALS: &[(&str, Initial)] = &[
    ("exact", Initial::Exact),
    ("approx", Initial::Approx),
    ("calculated", Initial::Calculated),
];
const NAMING: &[(&str, VariableNamingConvention)] = &[
    ("flat", VariableNamingConvention::Flat),
    ("structured", VariableNamingConvention::Structured),
];
const DEPENDENCY_KINDS: &[(&str, DependencyKind)] = &[
    ("dependent", DependencyKind::Dependent),
    ("constant", DependencyKind::Constant),
    ("fixed", DependencyKind::Fixed),
    ("tunable", DependencyKind::Tunable),
    ("discrete", DependencyKind::Discrete),
];

fn parse_source_files<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<Vec<String>, Error> {
    let mut files = Vec::new();
    while let Some(c) = p.next_child(e)? {
        if c.name != "File" {
            return Err(unexpected(p, &c, e.name));
        }
        files.push(c.req_str(p, "name")?);
        p.no_children(&c)?;
    }
    Ok(files)
}

fn parse_model_exchange<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<ModelExchange, Error> {
    let mut me = ModelExchange {
        model_identifier: e.req_str(p, "modelIdentifier")?,
        needs_execution_tool: e.flag(p, "needsExecutionTool")?,
        completed_integrator_step_not_needed: e.flag(p, "completedIntegratorStepNotNeeded")?,
        can_be_instantiated_only_once_per_process: e
            .flag(p, "canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: e.flag(p, "canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: e.flag(p, "canGetAndSetFMUstate")?,
        can_serialize_fmu_state: e.flag(p, "canSerializeFMUstate")?,
        provides_directional_derivative: e.flag(p, "providesDirectionalDerivative")?,
        source_files: Vec::new(),
    };
    while let Some(c) = p.next_child(e)? {
        match c.name {
            "SourceFiles" => me.source_files = parse_source_files(p, &c)?,
            _ => return Err(unexpected(p, &c, e.name)),
        }
    }
    Ok(me)
}

fn parse_co_simulation<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<CoSimulation, Error> {
    let mut cs = CoSimulation {
        model_identifier: e.req_str(p, "modelIdentifier")?,
        needs_execution_tool: e.flag(p, "needsExecutionTool")?,
        can_handle_variable_communication_step_size: e
            .flag(p, "canHandleVariableCommunicationStepSize")?,
        can_interpolate_inputs: e.flag(p, "canInterpolateInputs")?,
        max_output_derivative_order: e.opt_u32(p, "maxOutputDerivativeOrder")?.unwrap_or(0),
        can_run_asynchronuously: e.flag(p, "canRunAsynchronuously")?,
        can_be_instantiated_only_once_per_process: e
            .flag(p, "canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: e.flag(p, "canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: e.flag(p, "canGetAndSetFMUstate")?,
        can_serialize_fmu_state: e.flag(p, "canSerializeFMUstate")?,
        provides_directional_derivative: e.flag(p, "providesDirectionalDerivative")?,
        source_files: Vec::new(),
    };
    while let Some(c) = p.next_child(e)? {
        match c.name {
            "SourceFiles" => cs.source_files = parse_source_files(p, &c)?,
            _ => return Err(unexpected(p, &c, e.name)),
        }
    }
    Ok(cs)
}

fn parse_unit_definitions<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<Vec<Unit>, Error> {
    let mut units = Vec::new();
    while let Some(u) = p.next_child(e)? {
        if u.name != "Unit" {
            return Err(unexpected(p, &u, e.name));
        }
        let mut unit = Unit {
            name: u.req_str(p, "name")?,
            base_unit: None,
            display_units: Vec::new(),
        };
        while let Some(c) = p.next_child(&u)? {
            match c.name {
                "BaseUnit" => {
                    let exp = |key| Ok::<i32, Error>(c.opt_i32(p, key)?.unwrap_or(0));
                    unit.base_unit = Some(BaseUnit {
                        kg: exp("kg")?,
                        m: exp("m")?,
                        s: exp("s")?,
                        a: exp("A")?,
                        k: exp("K")?,
                        mol: exp("mol")?,
                        cd: exp("cd")?,
                        rad: exp("rad")?,
                        factor: c.opt_f64(p, "factor")?.unwrap_or(1.0),
                        offset: c.opt_f64(p, "offset")?.unwrap_or(0.0),
                    });
                }
                "DisplayUnit" => unit.display_units.push(DisplayUnit {
                    name: c.req_str(p, "name")?,
                    factor: c.opt_f64(p, "factor")?.unwrap_or(1.0),
                    offset: c.opt_f64(p, "offset")?.unwrap_or(0.0),
                }),
                _ => return Err(unexpected(p, &c, u.name)),
            }
            p.no_children(&c)?;
        }
        units.push(unit);
    }
    Ok(units)
}

/// A type element (`Real`, `Integer`, ...); `None` if `e` is not one.
/// Enumeration `Item`s are allowed only in a SimpleType.
fn parse_kind<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
    in_simple_type: bool,
) -> Result<Option<VariableKind>, Error> {
    let declared_type = e.opt_str(p, "declaredType")?;
    let kind = match e.name {
        "Real" => VariableKind::Real(RealAttributes {
            declared_type,
            quantity: e.opt_str(p, "quantity")?,
            unit: e.opt_str(p, "unit")?,
            display_unit: e.opt_str(p, "displayUnit")?,
            relative_quantity: e.flag(p, "relativeQuantity")?,
            min: e.opt_f64(p, "min")?,
            max: e.opt_f64(p, "max")?,
            nominal: e.opt_f64(p, "nominal")?,
            unbounded: e.flag(p, "unbounded")?,
            start: e.opt_f64(p, "start")?,
            derivative: e.opt_u32(p, "derivative")?,
            reinit: e.flag(p, "reinit")?,
        }),
        "Integer" => VariableKind::Integer(IntegerAttributes {
            declared_type,
            quantity: e.opt_str(p, "quantity")?,
            min: e.opt_i32(p, "min")?,
            max: e.opt_i32(p, "max")?,
            start: e.opt_i32(p, "start")?,
        }),
        "Boolean" => VariableKind::Boolean(BooleanAttributes {
            declared_type,
            start: e.opt_bool(p, "start")?,
        }),
        "String" => VariableKind::String(StringAttributes {
            declared_type,
            start: e.opt_str(p, "start")?,
        }),
        "Enumeration" => {
            if !in_simple_type && declared_type.is_none() {
                return Err(p.err(e.offset, e.name, "missing attribute declaredType"));
            }
            let mut en = EnumerationAttributes {
                declared_type,
                quantity: e.opt_str(p, "quantity")?,
                min: e.opt_i32(p, "min")?,
                max: e.opt_i32(p, "max")?,
                start: e.opt_i32(p, "start")?,
                items: Vec::new(),
            };
            while let Some(c) = p.next_child(e)? {
                if !(in_simple_type && c.name == "Item") {
                    return Err(unexpected(p, &c, e.name));
                }
                let value = c
                    .opt_i32(p, "value")?
                    .ok_or_else(|| p.err(c.offset, c.name, "missing attribute value"))?;
                en.items.push(EnumerationItem {
                    name: c.req_str(p, "name")?,
                    value,
                    description: c.opt_str(p, "description")?,
                });
                p.no_children(&c)?;
            }
            return Ok(Some(VariableKind::Enumeration(en)));
        }
        _ => return Ok(None),
    };
    p.no_children(e)?;
    Ok(Some(kind))
}

fn parse_type_definitions<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<Vec<SimpleType>, Error> {
    let mut types = Vec::new();
    while let Some(t) = p.next_child(e)? {
        if t.name != "SimpleType" {
            return Err(unexpected(p, &t, e.name));
        }
        let name = t.req_str(p, "name")?;
        let description = t.opt_str(p, "description")?;
        let mut kind = None;
        while let Some(c) = p.next_child(&t)? {
            match parse_kind(p, &c, true)? {
                Some(_) if kind.is_some() => {
                    return Err(p.err(
                        c.offset,
                        t.name,
                        format!(
                            "second type element <{}>: a SimpleType has exactly one",
                            c.name
                        ),
                    ))
                }
                Some(k) => kind = Some(k),
                None => return Err(unexpected(p, &c, t.name)),
            }
        }
        let kind = kind.ok_or_else(|| {
            p.err(
                t.offset,
                t.name,
                "missing type element (Real, Integer, Boolean, String or Enumeration)",
            )
        })?;
        types.push(SimpleType {
            name,
            description,
            kind,
        });
    }
    Ok(types)
}

fn parse_tools<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<Vec<Tool>, Error> {
    let mut tools = Vec::new();
    while let Some(t) = p.next_child(e)? {
        if t.name != "Tool" {
            return Err(unexpected(p, &t, e.name));
        }
        let name = t.req_str(p, "name")?;
        let content = p.raw_content(&t)?.to_string();
        tools.push(Tool { name, content });
    }
    Ok(tools)
}

/// ModelVariables; also checks value references are unique per base type (Enumeration shares
/// Integer's), and that `derivative` indices exist.
fn parse_model_variables<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<Vec<ScalarVariable>, Error> {
    let mut vars: Vec<ScalarVariable> = Vec::new();
    // Per base type: value reference -> index of the first variable using it.
    let mut seen: [HashMap<u32, usize>; 4] = Default::default();
    let mut derivative_offsets = Vec::new();
    while let Some(v) = p.next_child(e)? {
        if v.name != "ScalarVariable" {
            return Err(unexpected(p, &v, e.name));
        }
        let name = v.req_str(p, "name")?;
        let value_reference = v.req_u32(p, "valueReference")?;
        let description = v.opt_str(p, "description")?;
        let causality = v.opt_enum(p, "causality", CAUSALITIES)?.unwrap_or_default();
        let variability = v
            .opt_enum(p, "variability", VARIABILITIES)?
            .unwrap_or_default();
        let initial = v.opt_enum(p, "initial", INITIALS)?;
        let can_handle = v.opt_bool(p, "canHandleMultipleSetPerTimeInstant")?;
        let mut kind = None;
        let mut annotations = Vec::new();
        while let Some(c) = p.next_child(&v)? {
            if c.name == "Annotations" {
                annotations = parse_tools(p, &c)?;
                continue;
            }
            let deriv = c.raw("derivative").map(|(_, o)| o);
            match parse_kind(p, &c, false)? {
                Some(_) if kind.is_some() => {
                    return Err(p.err(
                        c.offset,
                        v.name,
                        format!(
                            "second type element <{}> in variable '{name}': a ScalarVariable has \
                             exactly one of Real, Integer, Boolean, String, Enumeration",
                            c.name
                        ),
                    ))
                }
                Some(k) => {
                    if let (Some(o), VariableKind::Real(r)) = (deriv, &k) {
                        derivative_offsets.push((vars.len(), r.derivative.unwrap_or(0), o));
                    }
                    kind = Some(k)
                }
                None => return Err(unexpected(p, &c, v.name)),
            }
        }
        let kind = kind.ok_or_else(|| {
            p.err(
                v.offset,
                v.name,
                format!(
                    "variable '{name}' has no type element (Real, Integer, Boolean, String or \
                     Enumeration)"
                ),
            )
        })?;
        let bt = kind.base_type();
        if let Some(&first) = seen[bt as usize].get(&value_reference) {
            let off = v.raw("valueReference").map_or(v.offset, |(_, o)| o);
            return Err(p.err(
                off,
                v.name,
                format!(
                    "duplicate valueReference {value_reference}: {bt:?} variables '{}' and \
                     '{name}' share it",
                    vars[first].name
                ),
            ));
        }
        seen[bt as usize].insert(value_reference, vars.len());
        vars.push(ScalarVariable {
            name,
            value_reference,
            description,
            causality,
            variability,
            initial,
            can_handle_multiple_set_per_time_instant: can_handle,
            kind,
            annotations,
        });
    }
    let n = vars.len();
    for (i, d, o) in derivative_offsets {
        if d == 0 || d as usize > n {
            return Err(p.err(
                o,
                "Real",
                format!(
                    "derivative=\"{d}\" of variable '{}' is not an index in 1..={n}",
                    vars[i].name
                ),
            ));
        }
    }
    Ok(vars)
}

fn parse_unknowns<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
    n_vars: usize,
) -> Result<Vec<Unknown>, Error> {
    let mut unknowns = Vec::new();
    while let Some(u) = p.next_child(e)? {
        if u.name != "Unknown" {
            return Err(unexpected(p, &u, e.name));
        }
        let index = u.req_u32(p, "index")?;
        if index == 0 || index as usize > n_vars {
            let off = u.raw("index").map_or(u.offset, |(_, o)| o);
            return Err(p.err(
                off,
                u.name,
                format!("index=\"{index}\" is not a ScalarVariable index in 1..={n_vars}"),
            ));
        }
        // "" parses to Some(empty): depends on nothing; absent stays None: depends on everything.
        let dependencies = u.opt_parse(p, "dependencies", "a list of indices", |s| {
            s.split_ascii_whitespace()
                .map(|x| {
                    x.parse::<u32>()
                        .ok()
                        .filter(|&i| i >= 1 && i as usize <= n_vars)
                })
                .collect::<Option<Vec<u32>>>()
        });
        let dependencies = dependencies.map_err(|err| match err {
            Error::Parse {
                line,
                column,
                element,
                message,
            } => Error::Parse {
                line,
                column,
                element,
                message: format!("{message} in 1..={n_vars}"),
            },
            other => other,
        })?;
        let kinds = u.opt_parse(p, "dependenciesKind", "a list of dependency kinds", |s| {
            s.split_ascii_whitespace()
                .map(|x| {
                    DEPENDENCY_KINDS
                        .iter()
                        .find(|(k, _)| *k == x)
                        .map(|&(_, k)| k)
                })
                .collect::<Option<Vec<_>>>()
        })?;
        if let Some(k) = &kinds {
            let n_deps = dependencies.as_ref().map(Vec::len);
            if n_deps != Some(k.len()) {
                let off = u.raw("dependenciesKind").map_or(u.offset, |(_, o)| o);
                return Err(p.err(
                    off,
                    u.name,
                    format!(
                        "dependenciesKind has {} entries but dependencies has {}",
                        k.len(),
                        n_deps.map_or("none (attribute absent)".to_string(), |n| n.to_string())
                    ),
                ));
            }
        }
        p.no_children(&u)?;
        unknowns.push(Unknown {
            index,
            dependencies,
            dependencies_kind: kinds,
        });
    }
    Ok(unknowns)
}

fn parse_model_structure<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
    n_vars: usize,
) -> Result<ModelStructure, Error> {
    let mut ms = ModelStructure::default();
    while let Some(c) = p.next_child(e)? {
        match c.name {
            "Outputs" => ms.outputs = parse_unknowns(p, &c, n_vars)?,
            "Derivatives" => ms.derivatives = parse_unknowns(p, &c, n_vars)?,
            "InitialUnknowns" => ms.initial_unknowns = parse_unknowns(p, &c, n_vars)?,
            _ => return Err(unexpected(p, &c, e.name)),
        }
    }
    Ok(ms)
}

fn parse_root<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<ModelDescription, Error> {
    let fmi_version = e.req_str(p, "fmiVersion")?;
    if fmi_version != "2.0" {
        let off = e.raw("fmiVersion").map_or(e.offset, |(_, o)| o);
        return Err(p.err(
            off,
            e.name,
            format!("fmiVersion=\"{fmi_version}\" is not supported (only \"2.0\")"),
        ));
    }
    let mut md = ModelDescription {
        fmi_version,
        model_name: e.req_str(p, "modelName")?,
        guid: e.req_str(p, "guid")?,
        description: e.opt_str(p, "description")?,
        author: e.opt_str(p, "author")?,
        version: e.opt_str(p, "version")?,
        copyright: e.opt_str(p, "copyright")?,
        license: e.opt_str(p, "license")?,
        generation_tool: e.opt_str(p, "generationTool")?,
        generation_date_and_time: e.opt_str(p, "generationDateAndTime")?,
        variable_naming_convention: e
            .opt_enum(p, "variableNamingConvention", NAMING)?
            .unwrap_or_default(),
        number_of_event_indicators: e.opt_u32(p, "numberOfEventIndicators")?,
        ..ModelDescription::default()
    };
    let mut have_variables = false;
    let mut have_structure = false;
    while let Some(c) = p.next_child(e)? {
        match c.name {
            "ModelExchange" => md.model_exchange = Some(parse_model_exchange(p, &c)?),
            "CoSimulation" => md.co_simulation = Some(parse_co_simulation(p, &c)?),
            "UnitDefinitions" => md.unit_definitions = parse_unit_definitions(p, &c)?,
            "TypeDefinitions" => md.type_definitions = parse_type_definitions(p, &c)?,
            "LogCategories" => {
                while let Some(cat) = p.next_child(&c)? {
                    if cat.name != "Category" {
                        return Err(unexpected(p, &cat, c.name));
                    }
                    md.log_categories.push(Category {
                        name: cat.req_str(p, "name")?,
                        description: cat.opt_str(p, "description")?,
                    });
                    p.no_children(&cat)?;
                }
            }
            "DefaultExperiment" => {
                md.default_experiment = Some(DefaultExperiment {
                    start_time: c.opt_f64(p, "startTime")?,
                    stop_time: c.opt_f64(p, "stopTime")?,
                    tolerance: c.opt_f64(p, "tolerance")?,
                    step_size: c.opt_f64(p, "stepSize")?,
                });
                p.no_children(&c)?;
            }
            "VendorAnnotations" => md.vendor_annotations = parse_tools(p, &c)?,
            "ModelVariables" if !have_variables => {
                md.model_variables = parse_model_variables(p, &c)?;
                have_variables = true;
            }
            "ModelStructure" if !have_structure => {
                if !have_variables {
                    return Err(p.err(
                        c.offset,
                        e.name,
                        "<ModelStructure> must come after <ModelVariables>",
                    ));
                }
                md.model_structure = parse_model_structure(p, &c, md.model_variables.len())?;
                have_structure = true;
            }
            "ModelVariables" | "ModelStructure" => {
                return Err(p.err(c.offset, e.name, format!("second <{}>", c.name)))
            }
            _ => return Err(unexpected(p, &c, e.name)),
        }
    }
    for (have, what) in [
        (have_variables, "ModelVariables"),
        (have_structure, "ModelStructure"),
    ] {
        if !have {
            return Err(p.err(e.offset, e.name, format!("missing element <{what}>")));
        }
    }
    Ok(md)
}

/// Parse a whole document.
pub(crate) fn parse(src: &str) -> Result<ModelDescription, Error> {
    let mut p = Parser::new(src);
    let mut md = None;
    loop {
        let (offset, ev) = p.next("")?;
        let (start, empty) = match ev {
            Event::Start(s) => (s, false),
            Event::Empty(s) => (s, true),
            Event::Eof => break,
            Event::Text(t) if t.iter().all(u8::is_ascii_whitespace) => continue,
            Event::Decl(_) | Event::Comment(_) | Event::PI(_) | Event::DocType(_) => continue,
            _ => return Err(p.err(offset, "", "unexpected content outside the root element")),
        };
        let e = p.elem(&start, offset, empty)?;
        if md.is_some() {
            return Err(p.err(offset, "", format!("second root element <{}>", e.name)));
        }
        if e.name != "fmiModelDescription" {
            return Err(p.err(
                offset,
                "",
                format!(
                    "root element is <{}>, expected <fmiModelDescription>",
                    e.name
                ),
            ));
        }
        md = Some(parse_root(&mut p, &e)?);
    }
    md.ok_or_else(|| p.err(src.len(), "", "no <fmiModelDescription> element"))
}
