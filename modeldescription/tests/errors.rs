//! Each kind of malformed input is rejected with an error naming line, column and element.

use modeldescription::{Error, ModelDescription};

/// A minimal valid document with `vars` inside ModelVariables and `structure` inside
/// ModelStructure; the root start tag is on line 2.
fn doc(version: &str, vars: &str, structure: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <fmiModelDescription fmiVersion=\"{version}\" modelName=\"m\" guid=\"{{1}}\">\n\
         \x20 <ModelVariables>\n{vars}\
         \x20 </ModelVariables>\n\
         \x20 <ModelStructure>\n{structure}\
         \x20 </ModelStructure>\n\
         </fmiModelDescription>\n"
    )
}

const TWO_REALS: &str =
    "    <ScalarVariable name=\"a\" valueReference=\"0\" causality=\"output\">\n\
                         \x20     <Real start=\"1\"/>\n\
                         \x20   </ScalarVariable>\n\
                         \x20   <ScalarVariable name=\"b\" valueReference=\"1\">\n\
                         \x20     <Real/>\n\
                         \x20   </ScalarVariable>\n";

/// (line, column, element, message) of a parse error.
fn parts(r: Result<ModelDescription, Error>) -> (usize, usize, String, String) {
    match r {
        Err(Error::Parse {
            line,
            column,
            element,
            message,
        }) => (line, column, element, message),
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("expected a parse error, got Ok"),
    }
}

/// 1-based line and column of the first occurrence of `needle` in `text`, computed
/// independently of the crate (ASCII input, so bytes = characters).
fn pos_of(text: &str, needle: &str) -> (usize, usize) {
    let off = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in text"));
    let line = text[..off].matches('\n').count() + 1;
    let col = off - text[..off].rfind('\n').map_or(0, |p| p + 1) + 1;
    (line, col)
}

#[test]
fn the_template_itself_is_valid() {
    let md = ModelDescription::from_xml(&doc(
        "2.0",
        TWO_REALS,
        "    <Outputs><Unknown index=\"1\"/></Outputs>\n",
    ))
    .unwrap();
    assert_eq!(md.model_variables.len(), 2);
}

#[test]
fn missing_value_reference_points_at_the_variable() {
    let vars = "    <ScalarVariable name=\"a\">\n      <Real/>\n    </ScalarVariable>\n";
    let xml = doc("2.0", vars, "");
    let err = ModelDescription::from_xml(&xml).unwrap_err().to_string();
    assert_eq!(
        err,
        "line 4, column 5, in <ScalarVariable>: missing attribute valueReference"
    );
}

#[test]
fn bad_number_names_attribute_and_value() {
    let vars = TWO_REALS.replace("start=\"1\"", "start=\"1.0.0\"");
    let xml = doc("2.0", &vars, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    // Points at the value, just after start=".
    let (l, c) = pos_of(&xml, "1.0.0");
    assert_eq!((line, col, elem.as_str()), (l, c, "Real"));
    assert_eq!((l, c), (5, 20));
    assert!(
        msg.contains("start=\"1.0.0\"") && msg.contains("number"),
        "{msg}"
    );

    let vars = TWO_REALS.replace("valueReference=\"1\"", "valueReference=\"-1\"");
    let (line, _, elem, msg) = parts(ModelDescription::from_xml(&doc("2.0", &vars, "")));
    assert_eq!((line, elem.as_str()), (7, "ScalarVariable"));
    assert!(msg.contains("valueReference=\"-1\""), "{msg}");
}

#[test]
fn unknown_causality_lists_the_allowed_values() {
    let vars = TWO_REALS.replace("causality=\"output\"", "causality=\"ouptut\"");
    let xml = doc("2.0", &vars, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, col), pos_of(&xml, "ouptut"));
    assert_eq!(elem, "ScalarVariable");
    assert!(
        msg.contains("causality=\"ouptut\"") && msg.contains("output") && msg.contains("local"),
        "{msg}"
    );
}

#[test]
fn wrong_fmi_version_is_rejected() {
    let xml = doc("3.0", TWO_REALS, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, col), pos_of(&xml, "3.0"));
    assert_eq!((line, elem.as_str()), (2, "fmiModelDescription"));
    assert!(msg.contains("fmiVersion=\"3.0\""), "{msg}");
}

#[test]
fn duplicate_value_reference_names_both_variables() {
    let vars = TWO_REALS.replace("valueReference=\"1\"", "valueReference=\"0\"");
    let xml = doc("2.0", &vars, "");
    let (line, _, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, elem.as_str()), (7, "ScalarVariable"));
    assert!(
        msg.contains("duplicate valueReference 0") && msg.contains("'a'") && msg.contains("'b'")
    );

    // The same value reference for different base types is fine.
    let vars = vars.replacen("<Real/>", "<Integer/>", 1);
    ModelDescription::from_xml(&doc("2.0", &vars, "")).unwrap();
}

#[test]
fn bad_unknown_index_is_rejected() {
    for (bad, what) in [
        ("<Unknown index=\"3\"/>", "index=\"3\""),
        ("<Unknown index=\"0\"/>", "index=\"0\""),
        (
            "<Unknown index=\"1\" dependencies=\"2 3\"/>",
            "dependencies",
        ),
        (
            "<Unknown index=\"1\" dependencies=\"2\" dependenciesKind=\"dependent fixed\"/>",
            "dependenciesKind",
        ),
    ] {
        let structure = format!("    <Outputs>\n      {bad}\n    </Outputs>\n");
        let xml = doc("2.0", TWO_REALS, &structure);
        let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
        assert_eq!(line, 13, "{bad}: {msg}");
        assert!(col > 7, "{bad}: points into the tag, got column {col}");
        assert_eq!(elem, "Unknown");
        assert!(
            msg.contains(what) && msg.contains("1..=2") || what == "dependenciesKind",
            "{msg}"
        );
    }
}

#[test]
fn unclosed_tags_are_rejected() {
    // End tag of the parent while the variable is still open.
    let vars = "    <ScalarVariable name=\"a\" valueReference=\"0\">\n      <Real/>\n";
    let xml = doc("2.0", vars, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, col), pos_of(&xml, "</ModelVariables>"));
    assert_eq!(elem, "ScalarVariable");
    assert!(msg.contains("ScalarVariable"), "{msg}");

    // The file ends inside an element: point at the element that is not closed.
    let xml =
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\n  <ModelVariables>\n";
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(xml));
    assert_eq!((line, col, elem.as_str()), (2, 3, "ModelVariables"));
    assert!(msg.contains("not closed"), "{msg}");

    // The file ends inside a start tag.
    let xml =
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\n  <ModelVariables\n";
    let (line, _, elem, _) = parts(ModelDescription::from_xml(xml));
    assert!(line >= 2, "line {line}");
    assert_eq!(elem, "fmiModelDescription");
}

#[test]
fn type_element_must_be_exactly_one() {
    let vars = TWO_REALS.replacen("<Real/>", "<Real/><Integer/>", 1);
    let xml = doc("2.0", &vars, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, col), pos_of(&xml, "<Integer/>"));
    assert_eq!(elem, "ScalarVariable");
    assert!(msg.contains("exactly one") && msg.contains("'b'"), "{msg}");

    let vars = TWO_REALS.replacen("<Real/>", "", 1);
    let (line, col, _, msg) = parts(ModelDescription::from_xml(&doc("2.0", &vars, "")));
    assert_eq!((line, col), (7, 5));
    assert!(msg.contains("no type element"), "{msg}");
}

#[test]
fn stray_content_is_rejected() {
    let vars = TWO_REALS.replacen("<Real/>", "<Real/> oops", 1);
    let (line, _, elem, msg) = parts(ModelDescription::from_xml(&doc("2.0", &vars, "")));
    assert_eq!((line, elem.as_str()), (8, "ScalarVariable"));
    assert!(msg.contains("oops"), "{msg}");

    let vars = TWO_REALS.replacen("<Real/>", "<Reall/>", 1);
    let (_, _, _, msg) = parts(ModelDescription::from_xml(&doc("2.0", &vars, "")));
    assert!(msg.contains("<Reall>"), "{msg}");

    let (line, col, _, msg) = parts(ModelDescription::from_xml("\n\n<model/>"));
    assert_eq!((line, col), (3, 1));
    assert!(msg.contains("fmiModelDescription"), "{msg}");
}

#[test]
fn bad_derivative_index_is_rejected() {
    let vars = TWO_REALS.replacen("<Real/>", "<Real derivative=\"5\"/>", 1);
    let xml = doc("2.0", &vars, "");
    let (line, col, elem, msg) = parts(ModelDescription::from_xml(&xml));
    assert_eq!((line, col), pos_of(&xml, "5\"/>"));
    assert_eq!(elem, "Real");
    assert!(
        msg.contains("derivative=\"5\"") && msg.contains("'b'"),
        "{msg}"
    );
}

#[test]
fn columns_count_characters_not_bytes() {
    // "é" is two bytes in UTF-8 but one column.
    let vars = "    <ScalarVariable name=\"é\" valueReference=\"x\"><Real/></ScalarVariable>\n";
    let (line, col, _, _) = parts(ModelDescription::from_xml(&doc("2.0", vars, "")));
    assert_eq!((line, col), (4, 46)); // bytes would give 47
}
