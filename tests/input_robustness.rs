//! Issue 34, parts 1, 6 and 7: every input path through the same door. System files, SSP
//! packages and bed files under generated mutations are either accepted and valid, or refused
//! with a message that names the file and the field and is bounded in length (no raw control
//! bytes); never a panic, never a hang. Also the message helpers, the TOML key locator and
//! the neighbour search on a box far larger than its bins allow.

use hotbed::cosim::{self, SystemFile};
use hotbed::units::{bounded, key_at, quote, LINE_LIMIT, MESSAGE_LIMIT, QUOTE_LIMIT};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// A message is bounded: at most MESSAGE_LIMIT bytes (and a little for the cut marks), no
/// control character but its line breaks.
fn assert_bounded(e: &str) {
    assert!(
        e.len() <= MESSAGE_LIMIT + 400,
        "{} bytes: {}",
        e.len(),
        &e[..300]
    );
    assert!(
        !e.chars().any(|c| c.is_control() && c != '\n'),
        "raw control bytes in {e:?}"
    );
}

// ---------------------------------------------------------------- message helpers

#[test]
fn quotes_and_messages_are_bounded_and_escaped() {
    let long = "x".repeat(5000);
    assert!(quote(&long).len() < QUOTE_LIMIT + 40);
    assert!(quote(&long).contains("4800 more bytes"), "{}", quote(&long));
    assert_eq!(quote("a\0b\u{1b}c\n"), "a\\0b\\u{1b}c\\n");
    assert_eq!(quote("2 mm é"), "2 mm é");
    let m = bounded(&format!("first\n{long}\n{long}"));
    assert!(
        m.starts_with("first\n") && m.len() < 2 * LINE_LIMIT + 80,
        "{m}"
    );
    let many = "line\n".repeat(10_000);
    assert!(bounded(&many).len() < MESSAGE_LIMIT + 100);
}

#[test]
fn toml_keys_are_found_at_a_position() {
    let t = "a = 1\n[domain]\ncells = [1, 2]\n[[n]]\nx = 1\n[[n]]\nv = [0, 1]\n[p]\n\
             bed = { kind = \"x\", count = [1] }\n[q]\n\"a.b\" = \"s # [x]\"\nc = 2\n";
    let at = |s: &str| key_at(t, t.find(s).unwrap());
    assert_eq!(at("1, 2]").as_deref(), Some("domain.cells"));
    assert_eq!(at("[0, 1]").as_deref(), Some("n[1].v"));
    assert_eq!(at("[1] }").as_deref(), Some("p.bed.count"));
    assert_eq!(at("kind").as_deref(), Some("p.bed.kind"));
    assert_eq!(at("1\n[domain]").as_deref(), Some("a"));
    assert_eq!(at("\"s #").as_deref(), Some("q.a.b"));
    assert_eq!(at("2\n").as_deref(), Some("q.c"));
}

/// Scene errors quote at most a few hundred bytes of a value and no raw control bytes: a
/// 1 MiB line, a NUL in a unit.
#[test]
fn scene_errors_are_bounded() {
    let tiny = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    let lz = "lz = \"0.04 m\"";
    let scheme = "scheme = \"gauss_seidel_dem_first\"";
    for (from, bad) in [
        (lz, format!("lz = \"{} m\"", "9".repeat(1 << 20))),
        (lz, format!("lz = \"1 {}\"", "m".repeat(1 << 20))),
        (lz, "lz = \"1 m\u{0}\u{1b}[31m\"".to_string()),
        (lz, format!("lz = [{}]", "1, ".repeat(1 << 18))),
        (scheme, format!("scheme = \"{}\"", "q".repeat(1 << 20))),
    ] {
        let text = tiny.replacen(from, &bad, 1);
        let e = hotbed::scene::Scene::from_toml(&text, "big.toml")
            .unwrap_err()
            .to_string();
        assert_bounded(&e);
        assert!(e.contains("big.toml"), "{e}");
        assert!(
            e.contains("domain.lz") || e.contains("coupling.scheme"),
            "{}",
            &e[..e.len().min(600)]
        );
    }
}

/// `diameter = inf` is the diameter's fault, not the box's; a box too large for its
/// particles' neighbour search is refused naming the box and the diameter it derives from.
#[test]
fn derived_checks_name_the_key_they_derive_from() {
    let tiny = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    let e = hotbed::scene::Scene::from_toml(
        &tiny.replacen("diameter = \"2 mm\"", "diameter = inf", 1),
        "s.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("particles.diameter") && !e.contains("domain.lx"),
        "{e}"
    );
    let text = tiny
        .replacen(
            "lx = \"0.02 m\"\nly = \"0.008 m\"\nlz = \"0.04 m\"",
            "lx = 900.0\nly = 900.0\nlz = 900.0",
            1,
        )
        .replacen(
            "bed = { kind = \"fill\", height = \"0.012 m\", seed = 3, settle_time = \"0.04 s\" }",
            "bed = { kind = \"cubic_lattice\", count = [1, 1, 1], spacing = 0.002, origin = [0.0, 0.0, 0.0] }",
            1,
        );
    let e = hotbed::scene::Scene::from_toml(&text, "s.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("domain.lx") && e.contains("particles.diameter") && e.contains("bins"),
        "{e}"
    );
}

/// The neighbour search on a box whose bins would not fit in memory (a bed of far smaller
/// particles than its scene's): wider bins, the same pairs, no capacity overflow.
#[test]
fn neighbour_search_on_a_vast_box_does_not_overflow() {
    use hotbed::dem::neighbour::{NeighbourList, SearchBox};
    let mut p = hotbed::dem::particles::Particles::default();
    p.push([1.0, 1.0, 1.0], 0.002, 2526.0, 300.0, false);
    p.push([1.0015, 1.0, 1.0], 0.002, 2526.0, 300.0, false);
    p.push([5e299, 1.0, 1.0], 0.002, 2526.0, 300.0, false);
    for size in [1e300, 1e3, f64::MAX] {
        let g = SearchBox {
            size: [size, size, size],
            skin: 0.0003,
            d_max: 0.002,
            full_fixed: false,
        };
        let mut list = NeighbourList::default();
        list.rebuild(&mut p, &g);
        // The touching pair is listed.
        let pairs = list.j.iter().filter(|&&j| j < p.len() as u32).count();
        assert_eq!(pairs, 1, "box {size}");
    }
}

// ---------------------------------------------------------------- system files

const SYSTEM: &str = "t_end = 0.01
step = 0.001
scheme = \"gauss_seidel\"
omega = 0.5
record = [\"a.y\"]
[[unit]]
name = \"a\"
fmu = \"a.fmu\"
[[unit]]
name = \"b\"
fmu = \"b.fmu\"
[[connection]]
from = \"a.y\"
to = \"b.u\"
[parameters]
\"a.gain\" = 2.0
\"b.flag\" = true
";

/// What an accepted system guarantees the master.
fn assert_valid(s: &SystemFile) {
    assert!(s.step > 0.0 && s.step.is_finite(), "step {}", s.step);
    assert!(s.t_end > 0.0 && s.t_end.is_finite(), "t_end {}", s.t_end);
    assert!(s.t_end / s.step <= cosim::MAX_STEPS);
    assert!(!s.units.is_empty());
    let mut names: Vec<&str> = s.units.iter().map(|u| u.name.as_str()).collect();
    assert!(names.iter().all(|n| !n.is_empty() && !n.contains('.')));
    names.sort();
    names.dedup();
    assert_eq!(names.len(), s.units.len(), "duplicate unit names accepted");
    for (k, v) in &s.parameters {
        let unit = k.split_once('.').expect("unit.variable").0;
        assert!(names.contains(&unit), "{k}");
        if let toml::Value::Float(x) = v {
            assert!(x.is_finite(), "{k} = {x}");
        }
    }
    for c in &s.connections {
        for end in [&c.from, &c.to] {
            assert!(names.contains(&end.split_once('.').expect("unit.variable").0));
        }
    }
}

#[test]
fn system_file_checks() {
    let ok = cosim::parse(SYSTEM, "sys.toml").unwrap();
    assert_valid(&ok);
    let refused = |from: &str, to: &str, needles: &[&str]| {
        assert!(SYSTEM.contains(from), "{from}");
        let e = cosim::parse(&SYSTEM.replacen(from, to, 1), "sys.toml").unwrap_err();
        assert_bounded(&e);
        for n in needles {
            assert!(e.contains(n), "`{to}`: {e} should name {n}");
        }
    };
    refused("step = 0.001", "step = -0.001", &["step", "-0.001"]);
    refused("step = 0.001", "step = 0.0", &["step"]);
    refused("step = 0.001", "step = 1e-300", &["step", "macro steps"]);
    refused("t_end = 0.01", "t_end = -1.0", &["t_end", "-1"]);
    refused("t_end = 0.01", "t_end = inf", &["t_end", "inf"]);
    refused("name = \"b\"", "name = \"a\"", &["unit[1].name", "unique"]);
    refused("name = \"b\"", "name = \"b.c\"", &["unit[1].name"]);
    refused("\"a.gain\" = 2.0", "\"a.gain\" = inf", &["a.gain", "inf"]);
    refused("\"a.gain\" = 2.0", "\"a.gain\" = [1.0]", &["a.gain"]);
    refused(
        "\"a.gain\" = 2.0",
        "\"c.gain\" = 2.0",
        &["c.gain", "no unit"],
    );
    refused("omega = 0.5", "omega = 1.5", &["omega", "1.5"]);
    refused(
        "from = \"a.y\"",
        "from = \"z.y\"",
        &["connection[0].from", "z"],
    );
    refused(
        "to = \"b.u\"",
        "to = \"b.u\"\n[[connection]]\nfrom = \"a.y\"\nto = \"b.u\"",
        &["connection[1].to", "one connection"],
    );
    refused("record = [\"a.y\"]", "record = [\"q.y\"]", &["record"]);
    refused("step = 0.001", "step = \"1 ms\"", &["step"]);
    refused(
        "fmu = \"a.fmu\"",
        &format!("fmu = \"a.fmu\"\nextra = \"{}\"", "\u{1}".repeat(1 << 20)),
        &["unit", "extra"],
    );
}

/// Numbers, words and odd tokens a malformed input may hold.
fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("0.0".to_string()),
        Just("-1".to_string()),
        Just("-0.001".to_string()),
        Just("1e-300".to_string()),
        Just("1e308".to_string()),
        Just("18446744073709551616".to_string()),
        Just("\"\"".to_string()),
        Just("\"a\"".to_string()),
        Just("\"b\"".to_string()),
        Just("\"a.y\"".to_string()),
        Just("\"é.\\u0000\"".to_string()),
        Just("[]".to_string()),
        Just("[1, 2]".to_string()),
        Just("{}".to_string()),
        Just("true".to_string()),
        any::<f64>().prop_map(|x| format!("{x:?}")),
        any::<i64>().prop_map(|x| x.to_string()),
        "[a-z_. ]{0,8}".prop_map(|s| format!("\"{s}\"")),
    ]
}

/// The bare key of a `key = value` line (quotes removed).
fn line_key(l: &str) -> Option<String> {
    let (k, _) = l.split_once('=')?;
    Some(k.trim().trim_matches('"').to_string())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any value in place of any value of a system file, or a line duplicated: accepted and
    /// valid, or refused naming the file and the key (or, for a check across keys, the key
    /// the check is about), bounded.
    #[test]
    fn system_file_any_value(line in 0usize..40, v in odd_value(), dup in any::<bool>()) {
        let lines: Vec<&str> = SYSTEM.lines().collect();
        let line = line % lines.len();
        let mut out = Vec::new();
        let mut key = None;
        for (n, l) in lines.iter().enumerate() {
            if n == line {
                if let Some(k) = line_key(l) {
                    key = Some(k.clone());
                    out.push(format!("{} = {v}", l.split_once('=').unwrap().0.trim_end()));
                    if dup {
                        out.push(l.to_string());
                    }
                    continue;
                }
            }
            out.push(l.to_string());
        }
        match cosim::parse(&out.join("\n"), "sys.toml") {
            Ok(s) => assert_valid(&s),
            Err(e) => {
                assert_bounded(&e);
                prop_assert!(e.contains("sys.toml"), "{}", e);
                if let Some(k) = key {
                    // A unit's name or a connection end may break a reference elsewhere:
                    // then the message names that reference and the unit.
                    let about = e.contains(&k)
                        || e.contains("no unit named")
                        || (k == "step" && e.contains("t_end"))
                        || (k == "t_end" && e.contains("step"));
                    prop_assert!(about, "mutated `{}`: {}", k, e);
                }
            }
        }
    }

    /// Damaged system text: never a panic; a refusal names the file and is bounded.
    #[test]
    fn system_file_damaged_text(cut in 0usize..600, flip in 0usize..600, b in any::<u8>()) {
        let mut bytes = SYSTEM.as_bytes().to_vec();
        let n = bytes.len();
        bytes[flip % n] = b;
        bytes.truncate(cut % (n + 1));
        match cosim::parse(&String::from_utf8_lossy(&bytes), "sys.toml") {
            Ok(s) => assert_valid(&s),
            Err(e) => {
                assert_bounded(&e);
                prop_assert!(e.contains("sys.toml"), "{}", e);
            }
        }
    }
}

// ---------------------------------------------------------------- SSP packages

const NS: &str = "xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" \
    xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" \
    xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"";

fn ssd_text() -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="s">
  <ssd:System name="s">
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="a"><ssv:Parameters>
            <ssv:Parameter name="gain"><ssv:Real value="2.5"/></ssv:Parameter>
            <ssv:Parameter name="n"><ssv:Integer value="3"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" type="application/x-fmu-sharedlibrary" source="resources/b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.01">
    <ssd:Annotations><ssc:Annotation type="org.hotbed.cosim">
      <hotbed:Cosim xmlns:hotbed="urn:hotbed:ssp:cosim" stepSize="0.001" scheme="jacobi"/>
    </ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"#
    )
}

/// `dir/x.ssp` holding `ssd` and two placeholder FMUs.
fn write_ssp(dir: &Path, ssd: &[u8]) -> PathBuf {
    let p = dir.join("x.ssp");
    let files = vec![
        ("SystemStructure.ssd".to_string(), ssd.to_vec()),
        ("resources/a.fmu".to_string(), b"not an fmu".to_vec()),
        ("resources/b.fmu".to_string(), b"not an fmu".to_vec()),
    ];
    hotbed::master::archive::write_fmu(&p, &files).unwrap();
    p
}

#[test]
fn ssp_packages_pass_the_system_file_checks() {
    let dir = tempfile::tempdir().unwrap();
    let o = cosim::open(&write_ssp(dir.path(), ssd_text().as_bytes())).unwrap();
    assert_valid(&o.spec);
    assert_eq!(o.spec.step, 0.001);
    let refused = |from: &str, to: &str, needles: &[&str]| {
        let t = ssd_text();
        assert!(t.contains(from), "{from}");
        let d = tempfile::tempdir().unwrap();
        let e = match cosim::open(&write_ssp(d.path(), t.replacen(from, to, 1).as_bytes())) {
            Ok(_) => panic!("accepted: {to}"),
            Err(e) => e,
        };
        assert_bounded(&e);
        for n in needles.iter().chain(&["x.ssp"]) {
            assert!(e.contains(n), "`{to}`: {e} should name {n}");
        }
    };
    refused("stepSize=\"0.001\"", "stepSize=\"0\"", &["stepSize", "0"]);
    refused(
        "stepSize=\"0.001\"",
        "stepSize=\"-0.001\"",
        &["stepSize", "-0.001"],
    );
    refused(
        "stepSize=\"0.001\"",
        "stepSize=\"1e-300\"",
        &["stepSize", "macro steps"],
    );
    refused("stopTime=\"0.01\"", "stopTime=\"-1\"", &["stopTime", "-1"]);
    refused("stopTime=\"0.01\"", "stopTime=\"inf\"", &["stopTime"]);
    refused("startTime=\"0\"", "startTime=\"1\"", &["startTime"]);
    refused(
        "name=\"b\" type",
        "name=\"a\" type",
        &["Component[1].name", "unique"],
    );
    refused("value=\"2.5\"", "value=\"inf\"", &["a.gain", "finite"]);
    refused(
        "scheme=\"jacobi\"",
        "scheme=\"magic\"",
        &["scheme", "magic"],
    );
    refused(
        "value=\"2.5\"",
        &format!("value=\"{}\"", "7".repeat(1 << 20)),
        &["a.gain"],
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any attribute value of the SSD swapped for an odd one, or the SSD's bytes damaged:
    /// the package is accepted and valid or refused naming the package, bounded; never a
    /// panic or a hang (a step of 0 included).
    #[test]
    fn ssp_any_attribute(attr in 0usize..60, v in odd_value(), cut in 0usize..4000, flip in 0usize..4000, b in any::<u8>(), damage in any::<bool>()) {
        let ssd = ssd_text();
        let bytes = if damage {
            let mut x = ssd.into_bytes();
            let n = x.len();
            x[flip % n] = b;
            x.truncate(cut % (n + 1));
            x
        } else {
            let quotes: Vec<usize> = ssd.match_indices("=\"").map(|(i, _)| i + 2).collect();
            let at = quotes[attr % quotes.len()];
            let end = at + ssd[at..].find('"').unwrap();
            let mut x = ssd.clone();
            x.replace_range(at..end, &v.replace('"', "&quot;"));
            x.into_bytes()
        };
        let dir = tempfile::tempdir().unwrap();
        match cosim::open(&write_ssp(dir.path(), &bytes)) {
            Ok(o) => assert_valid(&o.spec),
            Err(e) => {
                assert_bounded(&e);
                prop_assert!(e.contains("x.ssp"), "{}", e);
            }
        }
    }
}

// ---------------------------------------------------------------- bed files

fn bed_text() -> String {
    let mut p = hotbed::dem::particles::Particles::default();
    p.push([0.01, 0.004, 0.01], 0.002, 2526.0, 300.0, false);
    p.push([0.012, 0.004, 0.01], 0.002, 2526.0, 310.0, true);
    p.push([0.014, 0.004, 0.0125], 0.0015, 2500.0, 300.0, false);
    String::from_utf8(hotbed::dem::bed::bed_bytes(&p)).unwrap()
}

fn assert_valid_bed(p: &hotbed::dem::particles::Particles) {
    for i in 0..p.len() {
        assert!(p.x[i]
            .iter()
            .chain(&p.v[i])
            .chain(&p.w[i])
            .all(|c| c.is_finite()));
        assert!(p.diameter[i] > 0.0 && p.density[i] > 0.0 && p.temperature[i] > 0.0);
    }
}

#[test]
fn bed_file_errors_are_bounded() {
    let t = bed_text();
    for bad in [
        format!("{}\n", "h".repeat(1 << 20)),
        t.replacen("count 3", &format!("count {}", "9".repeat(1 << 20)), 1),
        t.replacen("0 ", &format!("0\u{0}{} ", "x".repeat(1 << 20)), 1),
        t.replacen("hotbed-bed 1", "hotbed-bed 1\u{1b}[2J", 1),
    ] {
        let e = hotbed::dem::bed::parse_bed(bad.as_bytes(), "b.dat")
            .unwrap_err()
            .to_string();
        assert_bounded(&e);
        assert!(e.contains("b.dat") && e.contains("line"), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// A bed file with a field swapped for an odd token, or damaged bytes: read and valid,
    /// or refused naming the file and the line, bounded.
    #[test]
    fn bed_file_any_field(line in 0usize..6, field in 0usize..14, v in odd_value(), cut in 0usize..2000, flip in 0usize..2000, b in any::<u8>(), damage in any::<bool>()) {
        let t = bed_text();
        let bytes = if damage {
            let mut x = t.into_bytes();
            let n = x.len();
            x[flip % n] = b;
            x.truncate(cut % (n + 1));
            x
        } else {
            let lines: Vec<String> = t
                .lines()
                .enumerate()
                .map(|(n, l)| {
                    if n != line % 6 {
                        return l.to_string();
                    }
                    let mut f: Vec<String> = l.split(' ').map(str::to_string).collect();
                    let k = field % f.len();
                    f[k] = v.clone();
                    f.join(" ")
                })
                .collect();
            lines.join("\n").into_bytes()
        };
        match hotbed::dem::bed::parse_bed(&bytes, "b.dat") {
            Ok(p) => assert_valid_bed(&p),
            Err(e) => {
                let e = e.to_string();
                assert_bounded(&e);
                prop_assert!(e.contains("b.dat") && (e.contains("line") || e.contains("UTF-8")), "{}", e);
            }
        }
    }
}
