//! Writer: one pass into a `String` buffer (O(n) in the number of variables).
//!
//! Attributes equal to their schema default are omitted, so what is written reads back equal.

use crate::types::*;
use std::fmt::Write;

/// Escape an attribute value; control whitespace is written as character references so the
/// reader gets it back verbatim (a literal newline would survive, but a tab could be normalized).
fn escape_into(out: &mut String, s: &str) {
    let mut last = 0;
    for (i, b) in s.bytes().enumerate() {
        let rep = match b {
            b'&' => "&amp;",
            b'<' => "&lt;",
            b'>' => "&gt;",
            b'"' => "&quot;",
            b'\n' => "&#10;",
            b'\r' => "&#13;",
            b'\t' => "&#9;",
            _ => continue,
        };
        out.push_str(&s[last..i]);
        out.push_str(rep);
        last = i + 1;
    }
    out.push_str(&s[last..]);
}

/// xs:double text that parses back to the same f64: shortest round-trip digits, exponent form
/// outside [1e-5, 1e16) so 1e-300 does not become 300 zeros.
pub(crate) fn format_f64(out: &mut String, v: f64) {
    if v.is_nan() {
        out.push_str("NaN");
    } else if v.is_infinite() {
        out.push_str(if v > 0.0 { "INF" } else { "-INF" });
    } else if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// Builder for one start tag.
struct Tag<'a> {
    out: &'a mut String,
}

impl<'a> Tag<'a> {
    fn open(out: &'a mut String, indent: usize, name: &str) -> Tag<'a> {
        for _ in 0..indent {
            out.push_str("  ");
        }
        out.push('<');
        out.push_str(name);
        Tag { out }
    }
    fn str(self, name: &str, v: &str) -> Self {
        self.out.push(' ');
        self.out.push_str(name);
        self.out.push_str("=\"");
        escape_into(self.out, v);
        self.out.push('"');
        self
    }
    fn opt_str(self, name: &str, v: &Option<String>) -> Self {
        match v {
            Some(v) => self.str(name, v),
            None => self,
        }
    }
    fn raw(self, name: &str, f: impl FnOnce(&mut String)) -> Self {
        self.out.push(' ');
        self.out.push_str(name);
        self.out.push_str("=\"");
        f(self.out);
        self.out.push('"');
        self
    }
    fn f64(self, name: &str, v: f64) -> Self {
        self.raw(name, |o| format_f64(o, v))
    }
    fn opt_f64(self, name: &str, v: Option<f64>) -> Self {
        match v {
            Some(v) => self.f64(name, v),
            None => self,
        }
    }
    fn f64_unless(self, name: &str, v: f64, default: f64) -> Self {
        if v == default {
            self
        } else {
            self.f64(name, v)
        }
    }
    fn int<T: std::fmt::Display>(self, name: &str, v: T) -> Self {
        self.raw(name, |o| {
            let _ = write!(o, "{v}");
        })
    }
    fn opt_int<T: std::fmt::Display>(self, name: &str, v: Option<T>) -> Self {
        match v {
            Some(v) => self.int(name, v),
            None => self,
        }
    }
    fn int_unless(self, name: &str, v: i32, default: i32) -> Self {
        if v == default {
            self
        } else {
            self.int(name, v)
        }
    }
    fn flag(self, name: &str, v: bool) -> Self {
        if v {
            self.str(name, "true")
        } else {
            self
        }
    }
    fn opt_bool(self, name: &str, v: Option<bool>) -> Self {
        match v {
            Some(v) => self.str(name, if v { "true" } else { "false" }),
            None => self,
        }
    }
    /// `/>` and newline.
    fn empty(self) {
        self.out.push_str("/>\n");
    }
    /// `>` and newline: children follow, closed by [`close`].
    fn start(self) {
        self.out.push_str(">\n");
    }
}

fn close(out: &mut String, indent: usize, name: &str) {
    for _ in 0..indent {
        out.push_str("  ");
    }
    out.push_str("</");
    out.push_str(name);
    out.push_str(">\n");
}

pub(crate) fn causality_str(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

pub(crate) fn variability_str(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

pub(crate) fn initial_str(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

pub(crate) fn dependency_kind_str(k: DependencyKind) -> &'static str {
    match k {
        DependencyKind::Dependent => "dependent",
        DependencyKind::Constant => "constant",
        DependencyKind::Fixed => "fixed",
        DependencyKind::Tunable => "tunable",
        DependencyKind::Discrete => "discrete",
    }
}

fn write_source_files(out: &mut String, indent: usize, files: &[String]) {
    if files.is_empty() {
        return;
    }
    Tag::open(out, indent, "SourceFiles").start();
    for f in files {
        Tag::open(out, indent + 1, "File").str("name", f).empty();
    }
    close(out, indent, "SourceFiles");
}

fn write_tools(out: &mut String, indent: usize, wrapper: &str, tools: &[Tool]) {
    if tools.is_empty() {
        return;
    }
    Tag::open(out, indent, wrapper).start();
    for t in tools {
        let tag = Tag::open(out, indent + 1, "Tool").str("name", &t.name);
        if t.content.is_empty() {
            tag.empty();
        } else {
            // Inner XML verbatim, so foreign content round-trips byte for byte.
            tag.out.push('>');
            tag.out.push_str(&t.content);
            tag.out.push_str("</Tool>\n");
        }
    }
    close(out, indent, wrapper);
}

/// The type child; `items` written only for an enumeration SimpleType.
fn write_kind(out: &mut String, indent: usize, kind: &VariableKind) {
    match kind {
        VariableKind::Real(r) => Tag::open(out, indent, "Real")
            .opt_str("declaredType", &r.declared_type)
            .opt_str("quantity", &r.quantity)
            .opt_str("unit", &r.unit)
            .opt_str("displayUnit", &r.display_unit)
            .flag("relativeQuantity", r.relative_quantity)
            .opt_f64("min", r.min)
            .opt_f64("max", r.max)
            .opt_f64("nominal", r.nominal)
            .flag("unbounded", r.unbounded)
            .opt_f64("start", r.start)
            .opt_int("derivative", r.derivative)
            .flag("reinit", r.reinit)
            .empty(),
        VariableKind::Integer(i) => Tag::open(out, indent, "Integer")
            .opt_str("declaredType", &i.declared_type)
            .opt_str("quantity", &i.quantity)
            .opt_int("min", i.min)
            .opt_int("max", i.max)
            .opt_int("start", i.start)
            .empty(),
        VariableKind::Boolean(b) => Tag::open(out, indent, "Boolean")
            .opt_str("declaredType", &b.declared_type)
            .opt_bool("start", b.start)
            .empty(),
        VariableKind::String(s) => Tag::open(out, indent, "String")
            .opt_str("declaredType", &s.declared_type)
            .opt_str("start", &s.start)
            .empty(),
        VariableKind::Enumeration(e) => {
            let tag = Tag::open(out, indent, "Enumeration")
                .opt_str("declaredType", &e.declared_type)
                .opt_str("quantity", &e.quantity)
                .opt_int("min", e.min)
                .opt_int("max", e.max)
                .opt_int("start", e.start);
            if e.items.is_empty() {
                tag.empty();
            } else {
                tag.start();
                for it in &e.items {
                    Tag::open(out, indent + 1, "Item")
                        .str("name", &it.name)
                        .int("value", it.value)
                        .opt_str("description", &it.description)
                        .empty();
                }
                close(out, indent, "Enumeration");
            }
        }
    }
}

fn write_index_list<T: Copy>(out: &mut String, v: &[T], f: impl Fn(&mut String, T)) {
    for (n, &x) in v.iter().enumerate() {
        if n > 0 {
            out.push(' ');
        }
        f(out, x);
    }
}

fn write_unknowns(out: &mut String, indent: usize, wrapper: &str, unknowns: &[Unknown]) {
    if unknowns.is_empty() {
        return;
    }
    Tag::open(out, indent, wrapper).start();
    for u in unknowns {
        let mut tag = Tag::open(out, indent + 1, "Unknown").int("index", u.index);
        if let Some(d) = &u.dependencies {
            // Some(empty) writes dependencies="" (depends on nothing), None omits it.
            tag = tag.raw("dependencies", |o| {
                write_index_list(o, d, |o, x| {
                    let _ = write!(o, "{x}");
                })
            });
        }
        if let Some(k) = &u.dependencies_kind {
            tag = tag.raw("dependenciesKind", |o| {
                write_index_list(o, k, |o, x| o.push_str(dependency_kind_str(x)))
            });
        }
        tag.empty();
    }
    close(out, indent, wrapper);
}

impl ModelDescription {
    /// The XML text, with the `<?xml version="1.0" encoding="UTF-8"?>` declaration.
    pub fn to_xml(&self) -> String {
        // ~200 bytes per variable; reserving avoids repeated regrowth on 10^5 variables.
        let mut out = String::with_capacity(4096 + 220 * self.model_variables.len());
        out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let mut tag = Tag::open(&mut out, 0, "fmiModelDescription")
            .str("fmiVersion", &self.fmi_version)
            .str("modelName", &self.model_name)
            .str("guid", &self.guid)
            .opt_str("description", &self.description)
            .opt_str("author", &self.author)
            .opt_str("version", &self.version)
            .opt_str("copyright", &self.copyright)
            .opt_str("license", &self.license)
            .opt_str("generationTool", &self.generation_tool)
            .opt_str("generationDateAndTime", &self.generation_date_and_time);
        if self.variable_naming_convention == VariableNamingConvention::Structured {
            tag = tag.str("variableNamingConvention", "structured");
        }
        tag.opt_int("numberOfEventIndicators", self.number_of_event_indicators)
            .start();

        if let Some(me) = &self.model_exchange {
            let tag = Tag::open(&mut out, 1, "ModelExchange")
                .str("modelIdentifier", &me.model_identifier)
                .flag("needsExecutionTool", me.needs_execution_tool)
                .flag(
                    "completedIntegratorStepNotNeeded",
                    me.completed_integrator_step_not_needed,
                )
                .flag(
                    "canBeInstantiatedOnlyOncePerProcess",
                    me.can_be_instantiated_only_once_per_process,
                )
                .flag(
                    "canNotUseMemoryManagementFunctions",
                    me.can_not_use_memory_management_functions,
                )
                .flag("canGetAndSetFMUstate", me.can_get_and_set_fmu_state)
                .flag("canSerializeFMUstate", me.can_serialize_fmu_state)
                .flag(
                    "providesDirectionalDerivative",
                    me.provides_directional_derivative,
                );
            if me.source_files.is_empty() {
                tag.empty();
            } else {
                tag.start();
                write_source_files(&mut out, 2, &me.source_files);
                close(&mut out, 1, "ModelExchange");
            }
        }
        if let Some(cs) = &self.co_simulation {
            let tag = Tag::open(&mut out, 1, "CoSimulation")
                .str("modelIdentifier", &cs.model_identifier)
                .flag("needsExecutionTool", cs.needs_execution_tool)
                .flag(
                    "canHandleVariableCommunicationStepSize",
                    cs.can_handle_variable_communication_step_size,
                )
                .flag("canInterpolateInputs", cs.can_interpolate_inputs);
            let tag = if cs.max_output_derivative_order != 0 {
                tag.int("maxOutputDerivativeOrder", cs.max_output_derivative_order)
            } else {
                tag
            };
            let tag = tag
                .flag("canRunAsynchronuously", cs.can_run_asynchronuously)
                .flag(
                    "canBeInstantiatedOnlyOncePerProcess",
                    cs.can_be_instantiated_only_once_per_process,
                )
                .flag(
                    "canNotUseMemoryManagementFunctions",
                    cs.can_not_use_memory_management_functions,
                )
                .flag("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state)
                .flag("canSerializeFMUstate", cs.can_serialize_fmu_state)
                .flag(
                    "providesDirectionalDerivative",
                    cs.provides_directional_derivative,
                );
            if cs.source_files.is_empty() {
                tag.empty();
            } else {
                tag.start();
                write_source_files(&mut out, 2, &cs.source_files);
                close(&mut out, 1, "CoSimulation");
            }
        }

        if !self.unit_definitions.is_empty() {
            Tag::open(&mut out, 1, "UnitDefinitions").start();
            for u in &self.unit_definitions {
                let tag = Tag::open(&mut out, 2, "Unit").str("name", &u.name);
                if u.base_unit.is_none() && u.display_units.is_empty() {
                    tag.empty();
                    continue;
                }
                tag.start();
                if let Some(b) = &u.base_unit {
                    Tag::open(&mut out, 3, "BaseUnit")
                        .int_unless("kg", b.kg, 0)
                        .int_unless("m", b.m, 0)
                        .int_unless("s", b.s, 0)
                        .int_unless("A", b.a, 0)
                        .int_unless("K", b.k, 0)
                        .int_unless("mol", b.mol, 0)
                        .int_unless("cd", b.cd, 0)
                        .int_unless("rad", b.rad, 0)
                        .f64_unless("factor", b.factor, 1.0)
                        .f64_unless("offset", b.offset, 0.0)
                        .empty();
                }
                for d in &u.display_units {
                    Tag::open(&mut out, 3, "DisplayUnit")
                        .str("name", &d.name)
                        .f64_unless("factor", d.factor, 1.0)
                        .f64_unless("offset", d.offset, 0.0)
                        .empty();
                }
                close(&mut out, 2, "Unit");
            }
            close(&mut out, 1, "UnitDefinitions");
        }

        if !self.type_definitions.is_empty() {
            Tag::open(&mut out, 1, "TypeDefinitions").start();
            for t in &self.type_definitions {
                Tag::open(&mut out, 2, "SimpleType")
                    .str("name", &t.name)
                    .opt_str("description", &t.description)
                    .start();
                write_kind(&mut out, 3, &t.kind);
                close(&mut out, 2, "SimpleType");
            }
            close(&mut out, 1, "TypeDefinitions");
        }

        if !self.log_categories.is_empty() {
            Tag::open(&mut out, 1, "LogCategories").start();
            for c in &self.log_categories {
                Tag::open(&mut out, 2, "Category")
                    .str("name", &c.name)
                    .opt_str("description", &c.description)
                    .empty();
            }
            close(&mut out, 1, "LogCategories");
        }

        if let Some(d) = &self.default_experiment {
            Tag::open(&mut out, 1, "DefaultExperiment")
                .opt_f64("startTime", d.start_time)
                .opt_f64("stopTime", d.stop_time)
                .opt_f64("tolerance", d.tolerance)
                .opt_f64("stepSize", d.step_size)
                .empty();
        }

        write_tools(&mut out, 1, "VendorAnnotations", &self.vendor_annotations);

        if self.model_variables.is_empty() {
            Tag::open(&mut out, 1, "ModelVariables").empty();
        } else {
            Tag::open(&mut out, 1, "ModelVariables").start();
            for v in &self.model_variables {
                let mut tag = Tag::open(&mut out, 2, "ScalarVariable")
                    .str("name", &v.name)
                    .int("valueReference", v.value_reference)
                    .opt_str("description", &v.description);
                if v.causality != Causality::Local {
                    tag = tag.str("causality", causality_str(v.causality));
                }
                if v.variability != Variability::Continuous {
                    tag = tag.str("variability", variability_str(v.variability));
                }
                if let Some(i) = v.initial {
                    tag = tag.str("initial", initial_str(i));
                }
                tag.opt_bool(
                    "canHandleMultipleSetPerTimeInstant",
                    v.can_handle_multiple_set_per_time_instant,
                )
                .start();
                write_kind(&mut out, 3, &v.kind);
                write_tools(&mut out, 3, "Annotations", &v.annotations);
                close(&mut out, 2, "ScalarVariable");
            }
            close(&mut out, 1, "ModelVariables");
        }

        let ms = &self.model_structure;
        if ms.outputs.is_empty() && ms.derivatives.is_empty() && ms.initial_unknowns.is_empty() {
            Tag::open(&mut out, 1, "ModelStructure").empty();
        } else {
            Tag::open(&mut out, 1, "ModelStructure").start();
            write_unknowns(&mut out, 2, "Outputs", &ms.outputs);
            write_unknowns(&mut out, 2, "Derivatives", &ms.derivatives);
            write_unknowns(&mut out, 2, "InitialUnknowns", &ms.initial_unknowns);
            close(&mut out, 1, "ModelStructure");
        }
        close(&mut out, 0, "fmiModelDescription");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_stay_short() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1 + 0.2,
            1e-300,
            -1.7976931348623157e308,
            f64::MIN_POSITIVE,
            5e-324,
            123456.789,
            1e16,
            1e-5,
            9.999e-6,
        ] {
            let mut s = String::new();
            format_f64(&mut s, v);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} -> {s}");
            assert!(s.len() <= 24, "{v} written as {s}");
        }
        let mut s = String::new();
        format_f64(&mut s, f64::NEG_INFINITY);
        assert_eq!(s, "-INF");
    }

    #[test]
    fn escaping_covers_markup_and_control_whitespace() {
        let mut s = String::new();
        escape_into(&mut s, "a<b>&\"c\"\n\td");
        assert_eq!(s, "a&lt;b&gt;&amp;&quot;c&quot;&#10;&#9;d");
        assert_eq!(quick_xml::escape::unescape(&s).unwrap(), "a<b>&\"c\"\n\td");
    }
}
