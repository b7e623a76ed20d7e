//! Round trip and refusals of the SSD reader and writer.

use super::*;
use modeldescription::BaseType;

fn sample() -> Ssd {
    Ssd {
        name: "s".into(),
        components: vec![Component {
            name: "a".into(),
            source: "resources/a.fmu".into(),
            connectors: vec![
                Connector {
                    name: "y[0]".into(),
                    kind: Kind::Output,
                    ty: Some(BaseType::Real),
                },
                Connector {
                    name: "k".into(),
                    kind: Kind::Parameter,
                    ty: Some(BaseType::Integer),
                },
            ],
            parameters: vec![
                ("k".into(), Value::Integer(-3)),
                ("x".into(), Value::Real(1e-300)),
                ("s".into(), Value::String("a<\"&'>b".into())),
                ("b".into(), Value::Boolean(true)),
            ],
        }],
        connections: vec![Connection {
            start_element: "a".into(),
            start_connector: "y[0]".into(),
            end_element: "a".into(),
            end_connector: "u".into(),
        }],
        start_time: Some(0.0),
        stop_time: Some(2.5e-5),
        step: Some(1.0 / 3.0),
        scheme: Some("jacobi".into()),
    }
}

#[test]
fn writes_and_reads_back_the_same() {
    let s = sample();
    let xml = s.to_xml();
    let back = Ssd::from_xml(&xml, &|_| Err("no files".into())).unwrap();
    assert_eq!(back, s);
}

#[test]
fn refuses_what_it_cannot_run() {
    let xml = sample().to_xml();
    let none = |_: &str| -> Result<String, String> { Err("none".into()) };
    let bad = |from: &str, to: &str, needle: &str| {
        let x = xml.replacen(from, to, 1);
        let e = Ssd::from_xml(&x, &none).expect_err(needle);
        assert!(e.contains(needle), "{e} should say {needle}");
    };
    bad(
        "version=\"1.0\" name=\"s\"",
        "version=\"2.0\" name=\"s\"",
        "only SSP 1.x",
    );
    bad(
        "type=\"application/x-fmu-sharedlibrary\"",
        "type=\"application/x-ssp-package\"",
        "only FMUs",
    );
    bad(" endElement=\"a\"", "", "system connector");
    bad(
        "<ssv:Integer value=\"-3\"/>",
        "<ssv:Integer value=\"x\"/>",
        "Integer value",
    );
    bad(NS_SSD, "urn:other", "root element");
    bad(
        "<ssd:Component ",
        "<ssd:System name=\"n\"/><ssd:Component ",
        "nested",
    );
}

#[test]
fn a_parameter_set_from_an_ssv_file_with_a_prefix() {
    let xml = sample().to_xml().replacen(
        "<ssd:ParameterBinding>",
        "<ssd:ParameterBinding source=\"resources/p.ssv\" prefix=\"a.\"/>\
         <ssd:ParameterBinding>",
        1,
    );
    let ssv = format!(
        "<ssv:ParameterSet xmlns:ssv=\"{NS_SSV}\" version=\"1.0\" name=\"p\"><ssv:Parameters>\
         <ssv:Parameter name=\"a.g\"><ssv:Real value=\"2.5\"/></ssv:Parameter>\
         </ssv:Parameters></ssv:ParameterSet>"
    );
    let s = Ssd::from_xml(&xml, &|rel| {
        assert_eq!(rel, "resources/p.ssv");
        Ok(ssv.clone())
    })
    .unwrap();
    assert_eq!(
        s.components[0].parameters[0],
        ("g".into(), Value::Real(2.5))
    );
    assert_eq!(s.components[0].parameters.len(), 5);
}
