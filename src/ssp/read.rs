//! An [`Ssd`] from SSP 1.x XML: what hotbed runs (one top-level system of FMU components,
//! parameter sets inline or in an `.ssv` of the package); anything else is refused naming the
//! element.

use super::ssd::{
    Component, Connection, Connector, Kind, Ssd, Value, FMU_MIME, NS_HOTBED, NS_SSC, NS_SSD, NS_SSV,
};
use crate::units::quote;
use modeldescription::BaseType;
use quick_xml::events::Event;
use quick_xml::name::{Namespace, ResolveResult};
use quick_xml::NsReader;

impl Ssd {
    /// Read an SSD. `resource` returns the text of a file of the package (an `.ssv` a
    /// parameter binding names as `source`), relative to the SSD.
    pub fn from_xml(
        xml: &str,
        resource: &dyn Fn(&str) -> Result<String, String>,
    ) -> Result<Ssd, String> {
        let mut ssd = Ssd::default();
        let mut r = NsReader::from_str(xml);
        r.config_mut().trim_text(true);
        // (namespace, local name) of the open elements.
        let mut stack: Vec<(String, String)> = Vec::new();
        let mut prefix = String::new();
        let mut param: Option<String> = None;
        let mut system_seen = false;
        loop {
            let pos = r.buffer_position();
            let (ns, ev) = r
                .read_resolved_event()
                .map_err(|e| format!("SSD: XML error at byte {pos}: {e}"))?;
            let (start, empty) = match &ev {
                Event::Start(e) => (Some(e.clone()), false),
                Event::Empty(e) => (Some(e.clone()), true),
                Event::End(_) => {
                    stack.pop();
                    continue;
                }
                Event::Eof => break,
                _ => continue,
            };
            let Some(e) = start else { continue };
            let ns = match ns {
                ResolveResult::Bound(Namespace(n)) => String::from_utf8_lossy(n).into_owned(),
                _ => String::new(),
            };
            let local = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
            let attr = |name: &str| -> Result<Option<String>, String> {
                match e.try_get_attribute(name) {
                    Ok(Some(a)) => a
                        .unescape_value()
                        .map(|v| Some(v.into_owned()))
                        .map_err(|err| format!("SSD: <{local}> {name}: {err}")),
                    Ok(None) => Ok(None),
                    Err(err) => Err(format!("SSD: <{local}>: {err}")),
                }
            };
            let need = |name: &str| -> Result<String, String> {
                attr(name)?.ok_or_else(|| format!("SSD: <{local}> needs the attribute `{name}`"))
            };
            let parent = stack.last().map(|(_, l)| l.as_str()).unwrap_or("");
            let grand = stack
                .len()
                .checked_sub(2)
                .map(|i| stack[i].1.as_str())
                .unwrap_or("");
            let depth = stack.len();
            match (ns.as_str(), local.as_str()) {
                (NS_SSD, "SystemStructureDescription") if depth == 0 => {
                    let v = need("version")?;
                    if !v.starts_with("1.") {
                        return Err(format!(
                            "SSD: version \"{}\": only SSP 1.x is read",
                            quote(&v)
                        ));
                    }
                    ssd.name = need("name")?;
                }
                (_, _) if depth == 0 => {
                    return Err(format!(
                        "SSD: the root element is <{}> in namespace \"{}\", not \
                         ssd:SystemStructureDescription ({NS_SSD})",
                        quote(&local),
                        quote(&ns)
                    ))
                }
                (NS_SSD, "System") => {
                    if depth != 1 || system_seen {
                        return Err("SSD: nested systems are not supported".into());
                    }
                    system_seen = true;
                }
                (NS_SSD, "Component") => {
                    let ty = attr("type")?;
                    if ty.as_deref().is_some_and(|t| t != FMU_MIME) {
                        return Err(format!(
                            "SSD: component `{}` of type {}: only FMUs ({FMU_MIME}) are supported",
                            quote(&need("name")?),
                            quote(&ty.unwrap_or_default())
                        ));
                    }
                    if attr("implementation")?.as_deref() == Some("ModelExchange") {
                        return Err(format!(
                            "SSD: component `{}`: implementation ModelExchange is not supported",
                            quote(&need("name")?)
                        ));
                    }
                    ssd.components.push(Component {
                        name: need("name")?,
                        source: need("source")?,
                        connectors: Vec::new(),
                        parameters: Vec::new(),
                    });
                }
                (NS_SSD, "Connector") => {
                    if grand != "Component" {
                        return Err(format!(
                            "SSD: connector `{}` on a system: system connectors are not supported",
                            quote(&need("name")?)
                        ));
                    }
                    let kind = need("kind")?;
                    let kind = Kind::parse(&kind)
                        .ok_or_else(|| format!("SSD: connector kind \"{}\"", quote(&kind)))?;
                    if let Some(c) = ssd.components.last_mut() {
                        c.connectors.push(Connector {
                            name: need("name")?,
                            kind,
                            ty: None,
                        });
                    }
                }
                (NS_SSC, t @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration"))
                    if parent == "Connector" =>
                {
                    let ty = match t {
                        "Real" => BaseType::Real,
                        "Boolean" => BaseType::Boolean,
                        "String" => BaseType::String,
                        _ => BaseType::Integer,
                    };
                    if let Some(k) = ssd
                        .components
                        .last_mut()
                        .and_then(|c| c.connectors.last_mut())
                    {
                        k.ty = Some(ty);
                    }
                }
                (NS_SSD, "ParameterBinding") => {
                    prefix = attr("prefix")?.unwrap_or_default();
                    if let Some(src) = attr("source")? {
                        let text = resource(&src)?;
                        let set = read_parameter_set(&text, &format!("SSD: {src}"))?;
                        if let Some(c) = ssd.components.last_mut() {
                            for (n, v) in set {
                                let n = n.strip_prefix(prefix.as_str()).unwrap_or(&n).to_string();
                                c.parameters.push((n, v));
                            }
                        }
                    }
                }
                (NS_SSV, "Parameter") => param = Some(need("name")?),
                (NS_SSV, t @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration"))
                    if parent == "Parameter" =>
                {
                    let name = param.clone().unwrap_or_default();
                    let v = parameter_value(t, &need("value")?)
                        .map_err(|why| format!("SSD: parameter `{}`: {why}", quote(&name)))?;
                    let name = name.strip_prefix(prefix.as_str()).unwrap_or(&name);
                    match ssd.components.last_mut() {
                        Some(c) if stack.iter().any(|(_, l)| l == "Component") => {
                            c.parameters.push((name.to_string(), v))
                        }
                        _ => {
                            return Err(format!(
                                "SSD: parameter `{}` bound to the system: bind it to a \
                                 component",
                                quote(name)
                            ))
                        }
                    }
                }
                (NS_SSD, "Connection") => {
                    let (se, ee) = (attr("startElement")?, attr("endElement")?);
                    let (sc, ec) = (need("startConnector")?, need("endConnector")?);
                    let (Some(se), Some(ee)) = (se, ee) else {
                        return Err(format!(
                            "SSD: connection {} -> {} to a system connector: not supported",
                            quote(&sc),
                            quote(&ec)
                        ));
                    };
                    ssd.connections.push(Connection {
                        start_element: se,
                        start_connector: sc,
                        end_element: ee,
                        end_connector: ec,
                    });
                }
                (NS_SSC, "LinearTransformation" | "BooleanMappingTransformation")
                | (NS_SSC, "IntegerMappingTransformation" | "EnumerationMappingTransformation") => {
                    return Err(format!(
                        "SSD: <{local}> on a connection: transformations are not supported"
                    ))
                }
                (NS_SSD, "SignalDictionaries" | "SignalDictionaryReference") => {
                    return Err(format!(
                        "SSD: <{local}>: signal dictionaries are not supported"
                    ))
                }
                (NS_SSD, "DefaultExperiment") => {
                    ssd.start_time = attr("startTime")?
                        .map(|v| parse_f64(&v, "startTime"))
                        .transpose()?;
                    ssd.stop_time = attr("stopTime")?
                        .map(|v| parse_f64(&v, "stopTime"))
                        .transpose()?;
                }
                (NS_HOTBED, "Cosim") => {
                    ssd.step = attr("stepSize")?
                        .map(|v| parse_f64(&v, "stepSize"))
                        .transpose()?;
                    ssd.scheme = attr("scheme")?;
                }
                _ => {}
            }
            if !empty {
                stack.push((ns, local));
            }
        }
        if !system_seen {
            return Err("SSD: no ssd:System".into());
        }
        Ok(ssd)
    }
}

fn parse_f64(v: &str, what: &str) -> Result<f64, String> {
    let x: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("SSD: {what} = \"{}\" is not a number", quote(v)))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("SSD: {what} = \"{}\" is not finite", quote(v)))
    }
}

fn parameter_value(ty: &str, v: &str) -> Result<Value, String> {
    Ok(match ty {
        "Real" => Value::Real(
            v.trim()
                .parse()
                .map_err(|_| format!("Real value \"{}\"", quote(v)))?,
        ),
        "Integer" => Value::Integer(
            v.trim()
                .parse()
                .map_err(|_| format!("Integer value \"{}\"", quote(v)))?,
        ),
        "Boolean" => Value::Boolean(match v.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(format!("Boolean value \"{}\"", quote(v))),
        }),
        "String" => Value::String(v.to_string()),
        _ => Value::Enumeration(v.to_string()),
    })
}

/// The parameters of an `.ssv` (`ssv:ParameterSet`) document.
fn read_parameter_set(xml: &str, file: &str) -> Result<Vec<(String, Value)>, String> {
    let mut r = NsReader::from_str(xml);
    r.config_mut().trim_text(true);
    let mut out = Vec::new();
    let mut name: Option<String> = None;
    loop {
        let (ns, ev) = r
            .read_resolved_event()
            .map_err(|e| format!("{file}: XML error: {e}"))?;
        let e = match &ev {
            Event::Start(e) | Event::Empty(e) => e.clone(),
            Event::Eof => break,
            _ => continue,
        };
        if !matches!(ns, ResolveResult::Bound(Namespace(n)) if n == NS_SSV.as_bytes()) {
            continue;
        }
        let local = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let get = |k: &str| -> Result<String, String> {
            e.try_get_attribute(k)
                .ok()
                .flatten()
                .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
                .ok_or_else(|| format!("{file}: <{local}> needs `{k}`"))
        };
        match local.as_str() {
            "Parameter" => name = Some(get("name")?),
            t @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration") => {
                let n = name.clone().unwrap_or_default();
                let v = parameter_value(t, &get("value")?)
                    .map_err(|why| format!("{file}: parameter `{}`: {why}", quote(&n)))?;
                out.push((n, v));
            }
            _ => {}
        }
    }
    Ok(out)
}
