//! docs/scenes.md documents every scene key, and only those: the keys are collected from the
//! scene types themselves (maximal scenes, every optional key set and every variant of every
//! `kind` built, serialised with serde and walked) and compared with the key tables of the page,
//! with the `kind` each key belongs to and the names each enum-valued key takes.
//!
//! Key paths: dotted (`gas.viscosity`), `[]` for an array of tables (`gas.nozzles[].face`) and
//! `<face>` for each of the six boundary faces (`gas.boundaries.<face>.kind`).

use hotbed::scene::{
    Bed, Boundaries, Boundary, Convection, Coupling, Domain, DragLaw, FluidModel, Gas, Integrator,
    Nozzle, Output, Packing, Particles, Preparation, PropertyLaw, Scene, Skips, Tangential,
    Thermal, TimeSettings, RELAXATIONS, SCHEMES,
};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};

/// The boundary faces' placeholder in key paths.
const FACE: &str = "<face>";
/// String-valued keys that take free text, not one of a set of names.
const FREE_TEXT: [&str; 4] = ["name", "description", "output.dir", "particles.bed.path"];

fn boundaries(faces: [Boundary; 6]) -> Boundaries {
    let [x_min, x_max, y_min, y_max, z_min, z_max] = faces;
    Boundaries {
        x_min,
        x_max,
        y_min,
        y_max,
        z_min,
        z_max,
    }
}

/// Every variant of [`Boundary`] and of [`Thermal`] on some face of one of the returned sets
/// (whether all are there is checked against serde's own variant lists).
fn boundary_sets() -> Vec<Boundaries> {
    let fixed = Thermal::Fixed { temperature: 350.0 };
    vec![
        boundaries([
            Boundary::NoSlip {
                thermal: Thermal::Adiabatic,
            },
            Boundary::NoSlip { thermal: fixed },
            Boundary::FreeSlip {
                thermal: Thermal::Adiabatic,
            },
            Boundary::FreeSlip { thermal: fixed },
            Boundary::Inflow {
                velocity: [0.0, 0.0, 1.45],
                temperature: 300.0,
            },
            Boundary::PressureOutlet { pressure: 101325.0 },
        ]),
        boundaries([
            Boundary::Periodic,
            Boundary::Periodic,
            Boundary::Periodic,
            Boundary::Periodic,
            Boundary::Inflow {
                velocity: [0.0, 0.0, 1.0],
                temperature: 300.0,
            },
            Boundary::PressureOutlet { pressure: 1e5 },
        ]),
    ]
}

/// Every variant of [`Bed`].
fn beds() -> Vec<Bed> {
    vec![
        Bed::Fill {
            height: 0.14,
            seed: 1,
            settle_time: 0.3,
            packing: Packing::Deposition,
        },
        Bed::CubicLattice {
            count: [5, 5, 50],
            spacing: 0.004,
            origin: [0.0, 0.0, 0.0],
        },
        Bed::File {
            path: "bed.dat".into(),
        },
    ]
}

/// A scene with every optional key set (each `Option` `Some`, each list non-empty, each key
/// left out of the TOML at its default set to another value). Struct literals throughout, so a
/// new field does not compile here until it is set.
fn maximal(boundaries: Boundaries, bed: Bed) -> Scene {
    Scene {
        name: "maximal".into(),
        description: "every key".into(),
        time: TimeSettings {
            t_end: 0.01,
            dt_fluid: 2.5e-5,
            dem_substeps: 10,
        },
        domain: Domain {
            lx: 0.126,
            ly: 0.012,
            lz: 0.36,
            cells: [9, 2, 48],
        },
        gas: Gas {
            model: FluidModel::IdealGas,
            viscosity: 1.8e-5,
            conductivity: 0.026,
            properties: PropertyLaw::Sutherland,
            cp: 1010.0,
            molar_mass: 0.02896,
            density: Some(1.2),
            pressure: 101325.0,
            temperature: 300.0,
            initial_velocity: [0.0, 0.0, 1.45],
            energy: false,
            convection: Convection::Upwind,
            gravity: [0.0, 0.0, -9.81],
            tolerance: 1e-8,
            boundaries,
            nozzles: vec![Nozzle {
                face: "z_min".into(),
                span_a: [0.056, 0.070],
                span_b: [0.0, 0.012],
                velocity: [0.0, 0.0, 30.0],
                temperature: 900.0,
                switch_time: 0.04,
                velocity_after: [0.0, 0.0, 1.45],
                temperature_after: 300.0,
            }],
        },
        particles: Particles {
            diameter: 0.003,
            size_distribution: vec![[0.003, 0.5], [0.002, 0.5]],
            density: 2526.0,
            cp: 840.0,
            temperature: 300.0,
            e_n: 0.97,
            beta_0: 0.33,
            friction: 0.1,
            wall_friction: Some(0.2),
            k_n: 19000.0,
            k_t: Some(6104.1),
            integrator: Integrator::VelocityVerlet,
            drag: DragLaw::HuilinGidaspow,
            tangential: Tangential::LiggghtsHistory,
            skin: 0.15,
            kernel_width: 1.0,
            fixed: true,
            skips: Skips {
                fixed_particles: false,
                half_skin_rebuild: false,
            },
            bed,
        },
        coupling: Coupling {
            scheme: "iterative".into(),
            macro_step: Some(5e-5),
            relaxation: "iqn_ils".into(),
            omega: 0.5,
            tolerance: 1e-6,
            max_iterations: 10,
            extrapolate: true,
            reuse: 8,
        },
        output: Output {
            dir: "out/maximal".into(),
            vtk_interval: 0.05,
            series_interval: 0.005,
            snapshot_times: vec![0.1, 0.2],
            checkpoint_interval: 600.0,
        },
        preparation: Some(Preparation {
            fluidize: true,
            max_time: 1.0,
            min_time: 0.1,
            window: 0.05,
            sample: 0.005,
            tolerance: 0.03,
            dt_fluid: Some(1e-4),
        }),
    }
}

/// What the types say about the keys.
#[derive(Default)]
struct Collected {
    /// Key path -> every chain of enclosing `kind`s it was seen under: (tag key path, value),
    /// outermost first.
    keys: BTreeMap<String, BTreeSet<Vec<(String, String)>>>,
    /// Tag key path (`particles.bed.kind`) -> the values seen.
    tags: BTreeMap<String, BTreeSet<String>>,
    /// Key path -> the string values seen (for the enum-valued keys).
    strings: BTreeMap<String, BTreeSet<String>>,
    /// The boundary faces' names.
    faces: BTreeSet<String>,
}

impl Collected {
    fn walk(&mut self, v: &toml::Value, path: &str, chain: &[(String, String)]) {
        let join = |k: &str| {
            if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            }
        };
        match v {
            toml::Value::Table(t) => {
                let mut chain = chain.to_vec();
                if let Some(toml::Value::String(kind)) = t.get("kind") {
                    let tag = join("kind");
                    self.tags
                        .entry(tag.clone())
                        .or_default()
                        .insert(kind.clone());
                    chain.push((tag, kind.clone()));
                }
                for (k, child) in t {
                    let key = if path == "gas.boundaries" {
                        self.faces.insert(k.clone());
                        join(FACE)
                    } else {
                        join(k)
                    };
                    self.walk(child, &key, &chain);
                }
            }
            toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
                for x in a {
                    self.walk(x, &format!("{path}[]"), chain);
                }
            }
            leaf => {
                // A tag key belongs to the kinds around its own table, not to its own value.
                let chain: Vec<(String, String)> =
                    chain.iter().filter(|(t, _)| t != path).cloned().collect();
                self.keys.entry(path.to_string()).or_default().insert(chain);
                if let toml::Value::String(s) = leaf {
                    self.strings
                        .entry(path.to_string())
                        .or_default()
                        .insert(s.clone());
                }
            }
        }
    }

    /// The `kind` a key belongs to: the innermost enclosing tag under whose values the key is
    /// not always there, with the values it is there for; None for a key of every variant.
    fn condition(&self, key: &str) -> Option<(String, BTreeSet<String>)> {
        let chains = &self.keys[key];
        let depth = chains.iter().map(|c| c.len()).max().unwrap_or(0);
        for level in (0..depth).rev() {
            let mut tag = None;
            let mut values = BTreeSet::new();
            for c in chains.iter().filter(|c| c.len() > level) {
                tag = Some(c[level].0.clone());
                values.insert(c[level].1.clone());
            }
            let tag = tag.unwrap();
            if values != self.tags[&tag] {
                return Some((tag, values));
            }
        }
        None
    }
}

/// The variant names serde knows for `T`, from its error on an unknown one: the names come
/// from the type, not from a list here. `wrap` makes the TOML of a field `v` holding a name.
fn serde_variants<T: DeserializeOwned>(wrap: fn(&str) -> String) -> BTreeSet<String> {
    #[derive(Deserialize)]
    #[allow(dead_code)]
    struct W<T> {
        v: T,
    }
    let text = wrap("no_such_variant");
    let e = match toml::from_str::<W<T>>(&text) {
        Ok(_) => panic!("`{text}` parsed"),
        Err(e) => e.to_string(),
    };
    let at = e
        .rfind("expected")
        .unwrap_or_else(|| panic!("no variant list in serde's error: {e}"));
    let names = backticked(&e[at..]);
    assert!(!names.is_empty(), "no variant list in serde's error: {e}");
    names.into_iter().collect()
}

fn unit(name: &str) -> String {
    format!("v = \"{name}\"")
}
fn tagged(name: &str) -> String {
    format!("v = {{ kind = \"{name}\" }}")
}

/// The `code spans` of a piece of markdown, quotes around a TOML string removed.
fn backticked(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(|s| s.trim_matches('"').to_string())
        .collect()
}

/// One row of a key table of docs/scenes.md.
#[derive(Debug)]
struct DocRow {
    /// The `kind` it belongs to, as written: (tag key, relative to the key's tables; values).
    when: Option<(String, BTreeSet<String>)>,
    /// The names in the value column.
    values: BTreeSet<String>,
}

/// The rows of every table whose first header cell is `key`.
fn documented(text: &str) -> BTreeMap<String, DocRow> {
    let mut rows = BTreeMap::new();
    let mut in_table = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells[0] == "key" {
            assert_eq!(
                cells[..3],
                ["key", "when", "value"],
                "line {}: a key table's columns start key | when | value",
                n + 1
            );
            in_table = true;
            continue;
        }
        if !in_table || cells[0].starts_with("---") {
            continue;
        }
        let key = backticked(cells[0]);
        assert!(
            key.len() == 1 && cells[0] == format!("`{}`", key[0]),
            "line {}: the key cell must be one `key`, not {:?}",
            n + 1,
            cells[0]
        );
        let when = backticked(cells[1]);
        let when = (!when.is_empty()).then(|| {
            assert!(
                when.len() >= 2,
                "line {}: `when` names a tag and its values",
                n + 1
            );
            (when[0].clone(), when[1..].iter().cloned().collect())
        });
        let row = DocRow {
            when,
            values: backticked(cells[2]).into_iter().collect(),
        };
        if rows.insert(key[0].clone(), row).is_some() {
            panic!("line {}: `{}` is documented twice", n + 1, key[0]);
        }
    }
    rows
}

/// The tag key a `when` cell of `key` names: `rel` under the longest of the key's enclosing
/// tables where it is a tag (`kind` for `gas.boundaries.<face>.thermal.kind` is the
/// boundary's own `gas.boundaries.<face>.kind`).
fn resolve(key: &str, rel: &str, tags: &BTreeMap<String, BTreeSet<String>>) -> Option<String> {
    let parts: Vec<&str> = key.split('.').collect();
    (0..parts.len()).rev().find_map(|n| {
        let prefix = parts[..n].join(".");
        let t = if prefix.is_empty() {
            rel.to_string()
        } else {
            format!("{prefix}.{rel}")
        };
        (t != key && tags.contains_key(&t)).then_some(t)
    })
}

fn collect() -> Collected {
    let mut c = Collected::default();
    for b in boundary_sets() {
        for bed in beds() {
            let scene = maximal(b.clone(), bed);
            let v = toml::Value::try_from(&scene).expect("a scene serialises");
            c.walk(&v, "", &[]);
        }
    }
    c
}

fn show<'a>(keys: impl IntoIterator<Item = &'a String>) -> String {
    keys.into_iter()
        .map(|k| format!("\n    {k}"))
        .collect::<String>()
}

#[test]
fn docs_scenes_md_documents_every_scene_key_and_only_those() {
    let c = collect();
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scenes.md");
    let text = std::fs::read_to_string(file).expect("docs/scenes.md");
    let docs = documented(&text);
    let mut problems: Vec<String> = Vec::new();

    // (a) The same keys.
    let code: BTreeSet<&String> = c.keys.keys().collect();
    let doc: BTreeSet<&String> = docs.keys().collect();
    let missing: Vec<&String> = code.difference(&doc).copied().collect();
    let extra: Vec<&String> = doc.difference(&code).copied().collect();
    if !missing.is_empty() {
        problems.push(format!(
            "scene keys missing from docs/scenes.md:{}",
            show(missing)
        ));
    }
    if !extra.is_empty() {
        problems.push(format!(
            "keys in docs/scenes.md that no scene has:{}",
            show(extra)
        ));
    }

    // (b) Each key under the `kind` it belongs to.
    for (key, row) in &docs {
        if !c.keys.contains_key(key) {
            continue;
        }
        let want = c.condition(key);
        let got = row.when.as_ref().map(|(rel, values)| {
            let tag =
                resolve(key, rel, &c.tags).unwrap_or_else(|| format!("(unknown tag `{rel}`)"));
            (tag, values.clone())
        });
        if want != got {
            problems.push(format!(
                "`{key}`: the types put it under {want:?}, docs/scenes.md under {got:?}"
            ));
        }
    }

    // (c) The names of every tag and enum-valued key, from the types.
    let mut names: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let faces = "gas.boundaries.<face>";
    names.insert(format!("{faces}.kind"), serde_variants::<Boundary>(tagged));
    names.insert(
        format!("{faces}.thermal.kind"),
        serde_variants::<Thermal>(tagged),
    );
    names.insert("particles.bed.kind".into(), serde_variants::<Bed>(tagged));
    names.insert("gas.model".into(), serde_variants::<FluidModel>(unit));
    names.insert("gas.convection".into(), serde_variants::<Convection>(unit));
    names.insert(
        "gas.properties".into(),
        PropertyLaw::ALL
            .iter()
            .map(|(_, n)| n.to_string())
            .collect(),
    );
    names.insert(
        "particles.integrator".into(),
        serde_variants::<Integrator>(unit),
    );
    names.insert("particles.drag".into(), serde_variants::<DragLaw>(unit));
    names.insert(
        "particles.tangential".into(),
        serde_variants::<Tangential>(unit),
    );
    names.insert(
        "particles.bed.packing".into(),
        serde_variants::<Packing>(unit),
    );
    names.insert(
        "coupling.scheme".into(),
        SCHEMES.iter().map(|s| s.to_string()).collect(),
    );
    names.insert(
        "coupling.relaxation".into(),
        RELAXATIONS.iter().map(|s| s.to_string()).collect(),
    );
    names.insert("gas.nozzles[].face".into(), c.faces.clone());
    assert_eq!(c.faces.len(), 6, "six boundary faces: {:?}", c.faces);

    // Every tag's variants were built above.
    for (tag, seen) in &c.tags {
        match names.get(tag) {
            None => problems.push(format!(
                "`{tag}`: a `kind` key this test has no variant list for (add one to `names`)"
            )),
            Some(all) if all != seen => problems.push(format!(
                "`{tag}`: the scenes built here have {seen:?}, the type has {all:?} (build the missing variants in boundary_sets / beds)"
            )),
            _ => {}
        }
    }
    // Every string-valued key is free text or has a list of names.
    for key in c.strings.keys() {
        if !FREE_TEXT.contains(&key.as_str()) && !names.contains_key(key) {
            problems.push(format!(
                "`{key}` takes a string: add its names to this test, or the key to FREE_TEXT"
            ));
        }
    }
    for (key, all) in &names {
        match docs.get(key) {
            Some(row) if &row.values != all => problems.push(format!(
                "`{key}`: docs/scenes.md lists {:?}, the types take {all:?}",
                row.values
            )),
            _ => {}
        }
    }

    // Every preset and example scene uses documented keys only (a check of the walk itself).
    let mut scenes: Vec<(String, Scene)> = ["default", "scene_a", "scene_b_d2_t700_f17.55"]
        .iter()
        .map(|n| (n.to_string(), hotbed::presets::load(n).unwrap()))
        .collect();
    for f in [
        "tests/fixtures/tiny.toml",
        "tests/fixtures/scene_a_small.toml",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(f);
        scenes.push((f.into(), Scene::load(&path).unwrap()));
    }
    for (name, s) in &scenes {
        let mut one = Collected::default();
        one.walk(&toml::Value::try_from(s).unwrap(), "", &[]);
        for key in one.keys.keys() {
            // An empty array of tables (`nozzles = []`) is a key of its entries' table.
            let entries = format!("{key}[].");
            if !docs.contains_key(key) && !docs.keys().any(|d| d.starts_with(&entries)) {
                problems.push(format!("{name}: key `{key}` is not documented"));
            }
        }
    }

    assert!(
        problems.is_empty(),
        "docs/scenes.md and the scene types disagree:\n{}",
        problems.join("\n")
    );
    println!(
        "{} scene keys documented, {} of them enum-valued",
        docs.len(),
        names.len()
    );
}
