//! Shared by the FMU tests: the tiny scene, exported once per test binary.
#![allow(dead_code)]

use hotbed::scene::Scene;
use std::path::PathBuf;
use std::sync::OnceLock;

pub mod lattice;

pub fn tiny() -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"))
        .expect("tests/fixtures/tiny.toml")
}

/// `[gas.fmu, dem.fmu]` of the tiny scene, exported once (the libraries must be built:
/// `cargo build --release --workspace`).
pub fn tiny_fmus() -> &'static [PathBuf; 2] {
    static FMUS: OnceLock<[PathBuf; 2]> = OnceLock::new();
    FMUS.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("hotbed-test-fmus-{}", std::process::id()));
        hotbed::export::export_scene(&tiny(), &dir).expect("export the tiny scene")
    })
}

/// The Python with fmpy: $HOTBED_PYTHON. None (the test says it is skipped) outside CI;
/// under CI (CI set) a missing fmpy is a failure.
pub fn python() -> Option<String> {
    match std::env::var("HOTBED_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            if std::env::var("CI").is_ok() {
                panic!("CI: HOTBED_PYTHON must point at a Python with fmpy (see .ci/run)");
            }
            eprintln!("skipped: set HOTBED_PYTHON to a Python with fmpy (bash .ci/run does)");
            None
        }
    }
}

/// The Python with cofmupy 1.0: $HOTBED_COFMUPY_PYTHON (cofmupy pins fmpy 0.3.20, so .ci/run
/// keeps it in its own venv, `.venv-cofmupy`). None (the test says it is skipped) outside CI;
/// under CI a missing cofmupy is a failure.
pub fn cofmupy_python() -> Option<String> {
    match std::env::var("HOTBED_COFMUPY_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            if std::env::var("CI").is_ok() {
                panic!(
                    "CI: HOTBED_COFMUPY_PYTHON must point at a Python with cofmupy (see .ci/run)"
                );
            }
            eprintln!(
                "skipped: set HOTBED_COFMUPY_PYTHON to a Python with cofmupy (bash .ci/run does)"
            );
            None
        }
    }
}

/// SplitMix64 + Box-Muller: reproducible uniform and Gaussian numbers without extra crates.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// The tiny test scene written to `dir/name`, `t_end` \[s\] long, a checkpoint every `interval` s
/// of wall time (the run and resume tests drive the binary with it).
pub fn tiny_scene_file(dir: &std::path::Path, name: &str, t_end: f64, interval: f64) -> PathBuf {
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    let text = base
        .replace("t_end = \"0.005 s\"", &format!("t_end = \"{t_end} s\""))
        .replace(
            "[output]\n",
            &format!("[output]\ncheckpoint_interval = \"{interval} s\"\n"),
        );
    assert!(text.contains(&format!("t_end = \"{t_end} s\"")));
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
