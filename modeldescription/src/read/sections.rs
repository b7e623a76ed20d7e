//! The sections of a description before its variables: ModelExchange and CoSimulation (with
//! their source files), UnitDefinitions, TypeDefinitions with the type elements (`Real`,
//! `Integer`, ... also those of a ScalarVariable) and the vendor annotations (Tool).

use super::xml::{unexpected, Elem, Parser};
use crate::error::Error;
use crate::types::*;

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

pub(super) fn parse_model_exchange<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<ModelExchange, Error> {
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

pub(super) fn parse_co_simulation<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<CoSimulation, Error> {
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

pub(super) fn parse_unit_definitions<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<Vec<Unit>, Error> {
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
pub(super) fn parse_kind<'a>(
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

pub(super) fn parse_type_definitions<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<Vec<SimpleType>, Error> {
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

pub(super) fn parse_tools<'a>(p: &mut Parser<'a>, e: &Elem<'a>) -> Result<Vec<Tool>, Error> {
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
