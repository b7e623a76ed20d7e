//! Reader: a hand-written event parser over `quick_xml::Reader` that knows the byte offset of every
//! element and attribute value, so each error names line, column and element.
//!
//! Validation happens while parsing (where the offending text position is known): fmiVersion,
//! one type element per ScalarVariable, value references unique per base type, Unknown and
//! derivative indices within the variable list, numbers that parse.
//!
//! Files: `xml` (the positioned reader, attribute access), `sections` (ModelExchange,
//! CoSimulation, UnitDefinitions, TypeDefinitions, vendor annotations), `variables`
//! (ModelVariables, ModelStructure); this one reads the document and its root element.

mod sections;
mod variables;
mod xml;

use crate::error::Error;
use crate::types::*;
use quick_xml::events::Event;
use sections::{
    parse_co_simulation, parse_model_exchange, parse_tools, parse_type_definitions,
    parse_unit_definitions,
};
use variables::{parse_model_structure, parse_model_variables};
use xml::{unexpected, Elem, Parser};

const NAMING: &[(&str, VariableNamingConvention)] = &[
    ("flat", VariableNamingConvention::Flat),
    ("structured", VariableNamingConvention::Structured),
];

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
