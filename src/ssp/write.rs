//! An [`Ssd`] as SSP 1.0 XML (`version="1.0"`): its components, connectors, inline parameter
//! sets, connections, and the default experiment with hotbed's annotation.

use super::ssd::{Ssd, Value, ANNOTATION_TYPE, FMU_MIME, NS_HOTBED, NS_SSC, NS_SSD, NS_SSV};
use modeldescription::BaseType;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

/// xs:double text that reads back as the same f64 (shortest round-trip digits).
fn f64_text(v: f64) -> String {
    if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

type W = Writer<Vec<u8>>;

fn tag<'a>(name: &'a str, attrs: &[(&str, &str)]) -> BytesStart<'a> {
    let mut t = BytesStart::new(name);
    for a in attrs {
        t.push_attribute(*a);
    }
    t
}

fn open_tag(w: &mut W, name: &str, attrs: &[(&str, &str)]) -> std::io::Result<()> {
    w.write_event(Event::Start(tag(name, attrs)))
}

fn empty_tag(w: &mut W, name: &str, attrs: &[(&str, &str)]) -> std::io::Result<()> {
    w.write_event(Event::Empty(tag(name, attrs)))
}

fn close_tag(w: &mut W, name: &str) -> std::io::Result<()> {
    w.write_event(Event::End(BytesEnd::new(name)))
}

fn type_name(t: BaseType) -> &'static str {
    match t {
        BaseType::Real => "Real",
        BaseType::Integer => "Integer",
        BaseType::Boolean => "Boolean",
        BaseType::String => "String",
    }
}

impl Ssd {
    /// The SSD as XML (SSP 1.0, `version="1.0"`).
    pub fn to_xml(&self) -> String {
        let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
        // Writing into a Vec cannot fail.
        let _ = self.write(&mut w);
        String::from_utf8(w.into_inner()).unwrap_or_default()
    }

    fn write(&self, w: &mut W) -> std::io::Result<()> {
        w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
        open_tag(
            w,
            "ssd:SystemStructureDescription",
            &[
                ("xmlns:ssc", NS_SSC),
                ("xmlns:ssd", NS_SSD),
                ("xmlns:ssv", NS_SSV),
                ("version", "1.0"),
                ("name", &self.name),
                ("generationTool", "hotbed"),
            ],
        )?;
        open_tag(w, "ssd:System", &[("name", &self.name)])?;
        open_tag(w, "ssd:Elements", &[])?;
        for c in &self.components {
            open_tag(
                w,
                "ssd:Component",
                &[
                    ("name", &c.name),
                    ("type", FMU_MIME),
                    ("source", &c.source),
                    ("implementation", "CoSimulation"),
                ],
            )?;
            if !c.connectors.is_empty() {
                open_tag(w, "ssd:Connectors", &[])?;
                for k in &c.connectors {
                    let attrs = [("name", k.name.as_str()), ("kind", k.kind.as_str())];
                    match k.ty {
                        Some(t) => {
                            open_tag(w, "ssd:Connector", &attrs)?;
                            empty_tag(w, &format!("ssc:{}", type_name(t)), &[])?;
                            close_tag(w, "ssd:Connector")?;
                        }
                        None => empty_tag(w, "ssd:Connector", &attrs)?,
                    }
                }
                close_tag(w, "ssd:Connectors")?;
            }
            if !c.parameters.is_empty() {
                open_tag(w, "ssd:ParameterBindings", &[])?;
                open_tag(w, "ssd:ParameterBinding", &[])?;
                open_tag(w, "ssd:ParameterValues", &[])?;
                open_tag(
                    w,
                    "ssv:ParameterSet",
                    &[("version", "1.0"), ("name", &c.name)],
                )?;
                open_tag(w, "ssv:Parameters", &[])?;
                for (name, v) in &c.parameters {
                    open_tag(w, "ssv:Parameter", &[("name", name)])?;
                    match v {
                        Value::Real(x) => empty_tag(w, "ssv:Real", &[("value", &f64_text(*x))])?,
                        Value::Integer(x) => {
                            empty_tag(w, "ssv:Integer", &[("value", &x.to_string())])?
                        }
                        Value::Boolean(b) => empty_tag(
                            w,
                            "ssv:Boolean",
                            &[("value", if *b { "true" } else { "false" })],
                        )?,
                        Value::String(s) => empty_tag(w, "ssv:String", &[("value", s)])?,
                        Value::Enumeration(s) => empty_tag(w, "ssv:Enumeration", &[("value", s)])?,
                    }
                    close_tag(w, "ssv:Parameter")?;
                }
                close_tag(w, "ssv:Parameters")?;
                close_tag(w, "ssv:ParameterSet")?;
                close_tag(w, "ssd:ParameterValues")?;
                close_tag(w, "ssd:ParameterBinding")?;
                close_tag(w, "ssd:ParameterBindings")?;
            }
            close_tag(w, "ssd:Component")?;
        }
        close_tag(w, "ssd:Elements")?;
        if !self.connections.is_empty() {
            open_tag(w, "ssd:Connections", &[])?;
            for c in &self.connections {
                empty_tag(
                    w,
                    "ssd:Connection",
                    &[
                        ("startElement", &c.start_element),
                        ("startConnector", &c.start_connector),
                        ("endElement", &c.end_element),
                        ("endConnector", &c.end_connector),
                    ],
                )?;
            }
            close_tag(w, "ssd:Connections")?;
        }
        close_tag(w, "ssd:System")?;
        let mut exp: Vec<(&str, String)> = Vec::new();
        if let Some(t) = self.start_time {
            exp.push(("startTime", f64_text(t)));
        }
        if let Some(t) = self.stop_time {
            exp.push(("stopTime", f64_text(t)));
        }
        let exp: Vec<(&str, &str)> = exp.iter().map(|(k, v)| (*k, v.as_str())).collect();
        if self.step.is_some() || self.scheme.is_some() {
            open_tag(w, "ssd:DefaultExperiment", &exp)?;
            open_tag(w, "ssd:Annotations", &[])?;
            open_tag(w, "ssc:Annotation", &[("type", ANNOTATION_TYPE)])?;
            let step = self.step.map(f64_text);
            let mut a: Vec<(&str, &str)> = vec![("xmlns:hotbed", NS_HOTBED)];
            if let Some(s) = &step {
                a.push(("stepSize", s));
            }
            if let Some(s) = &self.scheme {
                a.push(("scheme", s));
            }
            empty_tag(w, "hotbed:Cosim", &a)?;
            close_tag(w, "ssc:Annotation")?;
            close_tag(w, "ssd:Annotations")?;
            close_tag(w, "ssd:DefaultExperiment")?;
        } else if !exp.is_empty() {
            empty_tag(w, "ssd:DefaultExperiment", &exp)?;
        }
        close_tag(w, "ssd:SystemStructureDescription")
    }
}
