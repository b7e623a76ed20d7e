//! Opening FMUs: unsafe archives, missing or corrupt files and missing symbols are errors that
//! name the file (and the entry or symbol).

use hotbed::master::archive::{extract, write_fmu};
use hotbed::master::Fmu;
use std::io::Write;

fn zip_with(path: &std::path::Path, f: impl FnOnce(&mut zip::ZipWriter<std::fs::File>)) {
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    f(&mut z);
    z.finish().unwrap();
}

#[test]
fn rejects_parent_and_absolute_paths_and_links() {
    let dir = tempfile::tempdir().unwrap();
    let opts = zip::write::SimpleFileOptions::default();
    for (n, bad) in ["../evil.txt", "/etc/evil", "a/../../evil"]
        .iter()
        .enumerate()
    {
        let p = dir.path().join(format!("bad{n}.fmu"));
        zip_with(&p, |z| {
            z.start_file(*bad, opts).unwrap();
            z.write_all(b"x").unwrap();
        });
        let e = extract(&p, &dir.path().join("x")).unwrap_err().to_string();
        assert!(e.contains(&format!("bad{n}.fmu")) && e.contains(bad), "{e}");
    }
    let p = dir.path().join("link.fmu");
    zip_with(&p, |z| {
        z.add_symlink("binaries", "/usr/lib", opts).unwrap();
    });
    let e = extract(&p, &dir.path().join("y")).unwrap_err().to_string();
    assert!(e.contains("link.fmu") && e.contains("symbolic"), "{e}");
    assert!(!dir.path().join("evil.txt").exists());
}

#[test]
fn missing_and_corrupt_fmus_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothere.fmu");
    let e = Fmu::open(&missing).err().unwrap().to_string();
    assert!(e.contains("nothere.fmu"), "{e}");
    let corrupt = dir.path().join("corrupt.fmu");
    std::fs::write(&corrupt, b"this is not a zip archive").unwrap();
    let e = Fmu::open(&corrupt).err().unwrap().to_string();
    assert!(e.contains("corrupt.fmu") && e.contains("zip"), "{e}");
    // A zip without a model description.
    let empty = dir.path().join("empty.fmu");
    write_fmu(&empty, &[("resources/x".into(), b"1".to_vec())]).unwrap();
    let e = Fmu::open(&empty).err().unwrap().to_string();
    assert!(
        e.contains("empty.fmu") && e.contains("modelDescription.xml"),
        "{e}"
    );
}

const MD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{00000000-0000-0000-0000-000000000000}">
  <CoSimulation modelIdentifier="notanfmu"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>
"#;

#[test]
fn missing_symbol_is_named() {
    // Any shared library that is not an FMU: the C library's maths part.
    let libm = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
    ]
    .into_iter()
    .find(|p| std::path::Path::new(p).exists())
    .expect("libm.so.6 is on every glibc system");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nosyms.fmu");
    write_fmu(
        &p,
        &[
            ("modelDescription.xml".into(), MD.as_bytes().to_vec()),
            (
                "binaries/linux64/notanfmu.so".into(),
                std::fs::read(libm).unwrap(),
            ),
        ],
    )
    .unwrap();
    let e = Fmu::open(&p).err().unwrap().to_string();
    assert!(
        e.contains("nosyms.fmu") && e.contains("fmi2GetTypesPlatform"),
        "{e}"
    );
    // And a model description naming a library that is not there.
    let p2 = dir.path().join("nolib.fmu");
    write_fmu(
        &p2,
        &[("modelDescription.xml".into(), MD.as_bytes().to_vec())],
    )
    .unwrap();
    let e = Fmu::open(&p2).err().unwrap().to_string();
    assert!(e.contains("nolib.fmu") && e.contains("notanfmu.so"), "{e}");
}
