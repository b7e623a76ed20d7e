//! Imports run down the layers, in every crate: each crate's modules are listed here bottom to
//! top, and a `crate::` or `super::` path from a file to a module of a higher layer is an
//! upward import. Each upward import must say why, in a comment on its line or the line above
//! that starts `// up:`; the test lists the ones that do not, and prints the count of the
//! ones that do (the figure the issue "walls the compiler keeps" asks for). Between crates the
//! compiler keeps the layers (a crate cannot name one that depends on it); this test keeps
//! them within a crate. Module paths are read as `../shared/tools/import_cycles.py` reads
//! them: a path names the longest module it reaches; a child naming its parent is not an
//! import.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// (crate source folder, its top-level modules bottom to top). A module not listed is an
/// error (a new file must take its place in the layers).
const LAYERS: &[(&str, &[&str])] = &[
    ("crates/stages/src", &[]),
    (
        "crates/model/src",
        &[
            "units",
            "atomic",
            "hashed",
            "grid",
            "properties",
            "scene",
            "interface",
            "start_values",
        ],
    ),
    (
        "crates/gas/src",
        &[
            "layout", "iccg", "tvd", "boundary", "solver", "params", "vtk", "unit",
        ],
    ),
    (
        "crates/dem",
        &[], // filled from DEM below (the list is long)
    ),
    (
        "crates/master/src",
        &[
            "archive",
            "tempdir",
            "fmu",
            "unit",
            "inprocess",
            "timed",
            "coupling",
            "schemes",
        ],
    ),
    (
        "fmu/shell/src",
        &[
            "hash",
            "ffi",
            "log",
            "stop",
            "cadence",
            "vars",
            "modeldesc",
            "state",
            "unit",
            "instance",
            "glue",
        ],
    ),
    ("modeldescription/src", &["error", "types", "read", "write"]),
    (
        "src",
        &[
            "mpi",
            "seed",
            "analysis",
            "plot",
            "presets",
            "record",
            "outdir",
            "interrupt",
            "timed",
            "shared",
            "schemes",
            "checkpoint",
            "prepare",
            "export",
            "report",
            "run",
            "system",
            "ssp",
            "cosim",
            "campaign",
            "validate",
            "bench",
        ],
    ),
];

/// The DEM's modules, bottom to top.
const DEM: &[&str] = &[
    "vec3",
    "particles",
    "size_draw",
    "contact_law",
    "linear_spring",
    "liggghts_history",
    "contact",
    "batch",
    "isa",
    "neighbour",
    "drag",
    "heat",
    "coupling",
    "comm",
    "solver",
    "deposit",
    "bed",
    "vtk",
    "cluster",
    "unit",
];

fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let code = match line.find("//") {
            Some(k) => &line[..k],
            None => line,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// Module path of a source file under `src` (`a/b.rs` and `a/b/mod.rs` -> [a, b]).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(|s| s.as_str()),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The `crate::`/`super::` paths of a line (with `{a, b}` groups expanded one level).
fn paths(code: &str) -> Vec<(bool, Vec<String>)> {
    let mut out = Vec::new();
    for kind in ["crate::", "super::"] {
        let mut rest = code;
        while let Some(k) = rest.find(kind) {
            let before = rest[..k].chars().last();
            let after = &rest[k + kind.len()..];
            rest = after;
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let mut segs = vec![];
            if kind == "super::" {
                segs.push("super".to_string());
            }
            let mut tail = after;
            loop {
                let n = tail
                    .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .unwrap_or(tail.len());
                if n == 0 {
                    if let Some(group) = tail.strip_prefix('{') {
                        let end = group.find('}').unwrap_or(group.len());
                        for item in group[..end].split(',') {
                            let item = item.trim().split("::").next().unwrap_or("").trim();
                            if !item.is_empty() {
                                let mut s = segs.clone();
                                s.push(item.to_string());
                                out.push((kind == "crate::", s));
                            }
                        }
                    }
                    break;
                }
                segs.push(tail[..n].to_string());
                tail = &tail[n..];
                match tail.strip_prefix("::") {
                    Some(t) => tail = t,
                    None => break,
                }
            }
            if !segs.is_empty() && !tail.starts_with('{') {
                out.push((kind == "crate::", segs));
            }
        }
    }
    out
}

#[test]
fn imports_run_down_the_layers_or_say_why() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut bad = Vec::new();
    let mut justified: BTreeMap<&str, usize> = BTreeMap::new();
    for &(dir, layers) in LAYERS {
        let (dir, layers) = if dir == "crates/dem" {
            ("crates/dem/src", DEM)
        } else {
            (dir, layers)
        };
        let src = root.join(dir);
        let mut all = Vec::new();
        files(&src, &mut all);
        let mods: Vec<Vec<String>> = all.iter().map(|f| module_of(&src, f)).collect();
        let layer = |m: &[String]| -> Option<usize> {
            m.first()
                .and_then(|top| layers.iter().position(|l| l == top))
        };
        for (file, m) in all.iter().zip(&mods) {
            if m.is_empty() {
                continue; // lib.rs / main.rs: the crate's front door
            }
            let Some(own) = layer(m) else {
                bad.push(format!(
                    "{}: module `{}` has no layer in tests/layers.rs",
                    file.display(),
                    m[0]
                ));
                continue;
            };
            let text = std::fs::read_to_string(file).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            let code = strip_comments(&text);
            for (ln, line) in code.lines().enumerate() {
                for (from_crate, segs) in paths(line) {
                    // `super` is the parent module, each further `super` one more up.
                    let mut base: Vec<String> = if from_crate {
                        vec![]
                    } else {
                        m[..m.len() - 1].to_vec()
                    };
                    let mut segs = &segs[usize::from(!from_crate)..];
                    while segs.first().is_some_and(|s| s == "super") {
                        base.pop();
                        segs = &segs[1..];
                    }
                    let full: Vec<String> =
                        base.iter().cloned().chain(segs.iter().cloned()).collect();
                    let Some(target) = (1..=full.len())
                        .rev()
                        .map(|n| full[..n].to_vec())
                        .find(|t| mods.contains(t))
                    else {
                        continue;
                    };
                    if target == *m || m.starts_with(&target) {
                        continue;
                    }
                    let Some(to) = layer(&target) else { continue };
                    if to <= own {
                        continue;
                    }
                    let says_why = [ln, ln.wrapping_sub(1)]
                        .iter()
                        .filter_map(|&k| lines.get(k))
                        .any(|l| l.contains("// up:"));
                    if says_why {
                        *justified.entry(dir).or_default() += 1;
                    } else {
                        bad.push(format!(
                            "{}:{}: `{}` (layer {}) imports `{}` (layer {}) above it: move it \
                             down, or say why with `// up:`",
                            file.display(),
                            ln + 1,
                            m.join("::"),
                            layers[own],
                            target.join("::"),
                            layers[to]
                        ));
                    }
                }
            }
        }
    }
    bad.dedup();
    println!("upward imports with a reason, by crate: {justified:?}");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
