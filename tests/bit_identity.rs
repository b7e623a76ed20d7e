//! The same bits through a refactor: the tiny scene (tests/fixtures/tiny.toml) run by the CLI
//! through both FMUs under every coupling scheme and relaxation, each fingerprinted by its
//! `series.csv` (every scalar of every row, printed to round-trip precision) and the unit
//! states of its final checkpoint. The expected fingerprints are those of a5a9473, the last
//! commit before the crate split (issue "walls the compiler keeps"); they change only when
//! the physics or the numerics are meant to change, and then in the same commit, with the
//! reason.
//!
//! Both states are decoded by the shell and re-encoded (the same bytes as their payloads); the
//! DEM's without its output folder, which holds the run's path.

use fmi2_shell::hash::fnv1a64 as fnv;
use fmi2_shell::state;
use hotbed::dem::unit::DemCore;
use hotbed::gas::unit::GasUnitState;
use std::path::Path;
use std::process::Command;

const HOTBED: &str = env!("CARGO_BIN_EXE_hotbed");

/// The unit state in a state file, decoded by the shell (header, GUID and checksum checked).
fn decode<S: serde::de::DeserializeOwned>(bytes: &[u8]) -> S {
    let (id, guid) = state::identity(bytes).unwrap();
    state::decode(bytes, id, guid).unwrap().1
}

/// The DEM state without its output folder.
fn dem_fingerprint(bytes: &[u8]) -> u64 {
    let mut core: DemCore = decode(bytes);
    core.output_dir.clear();
    fnv(&bincode::serialize(&core).unwrap())
}

/// (series.csv, gas state, DEM state) fingerprints of the tiny scene with `scheme` and, for
/// the iterative scheme, `relaxation`.
fn fingerprints(dir: &Path, scheme: &str, relaxation: Option<&str>) -> (u64, u64, u64) {
    let mut text = std::fs::read_to_string("tests/fixtures/tiny.toml").unwrap();
    if let Some(r) = relaxation {
        text = text.replace(
            "[coupling]\n",
            &format!("[coupling]\nrelaxation = \"{r}\"\n"),
        );
    }
    let name = format!("{scheme}-{}", relaxation.unwrap_or("constant"));
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(&name);
    let status = Command::new(HOTBED)
        .args(["run", scene.to_str().unwrap(), "--scheme", scheme, "--out"])
        .arg(&out)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "hotbed run {name}: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let last = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .max()
        .unwrap();
    let read = |f: &str| std::fs::read(last.join(f)).unwrap();
    (
        fnv(&std::fs::read(out.join("series.csv")).unwrap()),
        fnv(&bincode::serialize(&decode::<GasUnitState>(&read("gas.state"))).unwrap()),
        dem_fingerprint(&read("dem.state")),
    )
}

/// (scheme, relaxation, (series.csv, gas state, DEM state)).
type Expected = (&'static str, Option<&'static str>, (u64, u64, u64));

#[test]
fn the_tiny_scene_keeps_its_bits_under_every_scheme() {
    // (scheme, relaxation) -> (series.csv, gas state, DEM state), from a5a9473 (checked on
    // 2026-12-23 with the whole files, output path included, run into the same folder by
    // both builds; the constant-relaxation row by the same check with a5a9473's binary). gauss_seidel runs the units in the order given, gas first, so it equals
    // gauss_seidel_gas_first. Aitken is the scene default of the iterative scheme.
    let want: [Expected; 7] = [
        (
            "jacobi",
            None,
            (0x721fafea33563193, 0xf2f18f8237a0b897, 0xafafc11de8bfa57c),
        ),
        (
            "gauss_seidel",
            None,
            (0xc6b2c2c1c8b6b29c, 0xef307552f065897c, 0xf8e6a7adc1828a41),
        ),
        (
            "gauss_seidel_dem_first",
            None,
            (0xa18a873508cf1a36, 0xc68c5b1ef1ce7ba2, 0xb42703192d5931a4),
        ),
        (
            "gauss_seidel_gas_first",
            None,
            (0xc6b2c2c1c8b6b29c, 0xef307552f065897c, 0xf8e6a7adc1828a41),
        ),
        (
            "iterative",
            Some("constant"),
            (0xacd94626515d7fbf, 0xd4491c085f456bfe, 0x4b57f1dc900cfbe8),
        ),
        (
            "iterative",
            Some("aitken"),
            (0xa98612b6d393afb1, 0x0ea5a08874de25df, 0xc30a0371ea0859eb),
        ),
        (
            "iterative",
            Some("iqn_ils"),
            (0x12b92d907c08aee4, 0x952e544c7c751f03, 0xc1d860774460105b),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut wrong = Vec::new();
    for (scheme, relax, expected) in want {
        let got = fingerprints(dir.path(), scheme, relax);
        println!(
            "(\"{scheme}\", {relax:?}, ({:#x}, {:#x}, {:#x})),",
            got.0, got.1, got.2
        );
        if got != expected {
            wrong.push(format!(
                "{scheme} {relax:?}: {got:x?}, expected {expected:x?}"
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "fingerprints changed:\n{}",
        wrong.join("\n")
    );
}
