//! A small FMI 2.0 co-simulation FMU of our own making for the master's tests:
//! `tests/fixtures/probe_fmu.c` (see its header for the variables), compiled once per test
//! binary with the system C compiler (`$CC`, else `cc`) and packed with a model description
//! written here.
#![allow(dead_code)]

use hotbed::master::archive::write_fmu;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The compiled probe library (built once per test binary).
pub fn library() -> &'static [u8] {
    static LIB: OnceLock<Vec<u8>> = OnceLock::new();
    LIB.get_or_init(|| {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/probe_fmu.c");
        let dir = std::env::temp_dir().join(format!("hotbed-probe-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let so = dir.join("probe.so");
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let out = std::process::Command::new(&cc)
            .args(["-shared", "-fPIC", "-O1", "-Wall", "-o"])
            .arg(&so)
            .arg(&src)
            .output()
            .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
        assert!(
            out.status.success(),
            "{cc} {}: {}",
            src.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&so).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        bytes
    })
}

/// How to pack the probe.
#[derive(Clone, Debug)]
pub struct Options {
    pub model_identifier: String,
    pub can_get_and_set_fmu_state: bool,
    /// Contents of `resources/probe.txt` (None: no such file).
    pub resource_text: Option<String>,
    /// `variableNamingConvention`.
    pub structured: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            model_identifier: "probe".into(),
            can_get_and_set_fmu_state: true,
            resource_text: Some("found".into()),
            structured: true,
        }
    }
}

/// (name, base type element, value reference, causality, variability, extra attributes)
const VARS: &[(&str, &str, u32, &str, &str, &str)] = &[
    ("y[1]", "Real", 0, "output", "continuous", ""),
    ("y[2]", "Real", 1, "output", "continuous", ""),
    ("u", "Real", 2, "input", "continuous", "start=\"0\""),
    ("u_seen", "Real", 3, "output", "discrete", ""),
    ("h_last", "Real", 4, "output", "discrete", ""),
    ("gain", "Real", 5, "parameter", "fixed", "start=\"1\""),
    ("counter", "Integer", 0, "output", "discrete", ""),
    ("k_in", "Integer", 1, "input", "discrete", "start=\"0\""),
    ("k_seen", "Integer", 2, "output", "discrete", ""),
    ("do_steps", "Integer", 3, "output", "discrete", ""),
    (
        "mode",
        "Enumeration",
        4,
        "parameter",
        "fixed",
        "declaredType=\"Mode\" start=\"1\"",
    ),
    (
        "mode_out",
        "Enumeration",
        5,
        "output",
        "discrete",
        "declaredType=\"Mode\"",
    ),
    (
        "terminate_at",
        "Integer",
        6,
        "parameter",
        "fixed",
        "start=\"0\"",
    ),
    (
        "flag",
        "Boolean",
        0,
        "parameter",
        "fixed",
        "start=\"false\"",
    ),
    ("flag_out", "Boolean", 1, "output", "discrete", ""),
    ("b_in", "Boolean", 2, "input", "discrete", "start=\"false\""),
    ("b_seen", "Boolean", 3, "output", "discrete", ""),
    ("no_set_prior", "Boolean", 4, "output", "discrete", ""),
    ("no_set_prior_all", "Boolean", 5, "output", "discrete", ""),
    (
        "label",
        "String",
        0,
        "parameter",
        "fixed",
        "start=\"hello\"",
    ),
    ("label_out", "String", 1, "output", "discrete", ""),
    (
        "trace_file",
        "String",
        2,
        "parameter",
        "fixed",
        "start=\"\"",
    ),
    ("resource_text", "String", 3, "output", "discrete", ""),
    ("resource_uri", "String", 4, "output", "discrete", ""),
];

/// The model description of the probe.
pub fn model_description(o: &Options) -> String {
    let mut vars = String::new();
    let mut outputs = String::new();
    for (i, (name, ty, vr, caus, var, extra)) in VARS.iter().enumerate() {
        let initial = if *caus == "output" {
            " initial=\"calculated\""
        } else {
            ""
        };
        vars.push_str(&format!(
            "    <ScalarVariable name=\"{name}\" valueReference=\"{vr}\" causality=\"{caus}\" \
             variability=\"{var}\"{initial}><{ty} {extra}/></ScalarVariable>\n"
        ));
        if *caus == "output" {
            outputs.push_str(&format!("      <Unknown index=\"{}\"/>\n", i + 1));
        }
    }
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="probe" guid="{{probe}}" variableNamingConvention="{conv}">
  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="{state}" canSerializeFMUstate="{state}"/>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="slow" value="1"/><Item name="fast" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
{vars}  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}    </Outputs>
    <InitialUnknowns>
{outputs}    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"#,
        conv = if o.structured { "structured" } else { "flat" },
        id = o.model_identifier,
        state = o.can_get_and_set_fmu_state,
    )
}

/// Write the probe FMU to `path`.
pub fn write(path: &Path, o: &Options) -> PathBuf {
    let mut files = vec![
        (
            "modelDescription.xml".to_string(),
            model_description(o).into_bytes(),
        ),
        (
            format!("binaries/linux64/{}.so", o.model_identifier),
            library().to_vec(),
        ),
    ];
    if let Some(t) = &o.resource_text {
        files.push(("resources/probe.txt".into(), format!("{t}\n").into_bytes()));
    }
    write_fmu(path, &files).unwrap();
    path.to_path_buf()
}
