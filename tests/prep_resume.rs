//! A bed preparation stopped part-way goes on where it stopped: the settling of a `Fill` bed
//! and the fluidising at the background flow (seed Section 5's incipiently fluidised start),
//! each stopped after some steps with a checkpoint and resumed, give the bed of an
//! uninterrupted preparation bit for bit. A damaged checkpoint is not used.

use hotbed::dem::bed::{build_bed, build_bed_resumable, StageCheckpoints};
use hotbed::dem::particles::Particles;
use hotbed::prepare::{prepare, prepare_resumable};
use hotbed::scene::Preparation;
use hotbed::scene::Scene;
use std::path::PathBuf;

fn tiny() -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"))
        .unwrap()
}

/// Every state the bed carries, compared bit for bit.
fn same_bed(a: &Particles, b: &Particles) {
    assert_eq!(a.len(), b.len());
    assert_eq!(a.id, b.id);
    let bits = |p: &Particles| -> Vec<u64> {
        p.x.iter()
            .chain(&p.v)
            .chain(&p.w)
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert!(
        bits(a) == bits(b),
        "the resumed bed differs from the uninterrupted one"
    );
}

fn stage(path: PathBuf, stop_after: Option<u64>) -> StageCheckpoints {
    StageCheckpoints {
        path,
        interval: f64::INFINITY,
        stop_after,
        signal: hotbed::dem::bed::no_signal,
    }
}

#[test]
fn a_stopped_settling_resumes_bit_for_bit() {
    let scene = tiny();
    let whole = build_bed(&scene, None).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("bed.settling");
    // Stopped twice (the second call goes on from the first's step 300), then to the end.
    for (stop, at) in [(300, 300), (500, 800)] {
        let e = build_bed_resumable(
            &scene,
            None,
            Some(&stage(file.clone(), Some(stop))),
            &|_| {},
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(&format!("settling stopped by request at step {at} of")),
            "{e}"
        );
        assert!(file.exists(), "no checkpoint after a stop");
    }
    let resumed =
        build_bed_resumable(&scene, None, Some(&stage(file.clone(), None)), &|_| {}).unwrap();
    same_bed(&whole, &resumed);
    assert!(
        !file.exists(),
        "the checkpoint outlives the finished settling"
    );

    // A damaged checkpoint is refused and the settling starts over (same bed again).
    build_bed_resumable(&scene, None, Some(&stage(file.clone(), Some(300))), &|_| {}).unwrap_err();
    let mut bytes = std::fs::read(&file).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x40;
    std::fs::write(&file, bytes).unwrap();
    let again =
        build_bed_resumable(&scene, None, Some(&stage(file.clone(), None)), &|_| {}).unwrap();
    same_bed(&whole, &again);
}

#[test]
fn a_stopped_fluidisation_resumes_bit_for_bit() {
    let scene = tiny();
    // A short preparation (the tiny bed is steady within a few hundredths of a second).
    let p = Preparation {
        min_time: 0.02,
        window: 0.01,
        sample: 0.001,
        tolerance: 0.5,
        max_time: 0.2,
        ..Default::default()
    };
    let settled = build_bed(&scene, None).unwrap();
    let (bed, report) = prepare(&scene, &p, &settled).unwrap();
    assert!(report.time_s >= p.min_time && report.time_s < p.max_time);
    let steps = (report.time_s / scene.macro_step()).round() as u64;
    assert!(steps > 300, "too short to stop twice: {steps} steps");

    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bed.preparing");
    // Stopped twice (the second call goes on from the first's checkpoint), then to the end.
    let (a, b) = (steps / 3, steps / 3 + 7);
    for (stop, at) in [(a, a), (b, a + b)] {
        let e = prepare_resumable(&scene, &p, &settled, Some(&stage(dir.clone(), Some(stop))))
            .unwrap_err();
        assert!(e.contains("stopped by request"), "{e}");
        let newest = hotbed::checkpoint::list(&dir)
            .into_iter()
            .map(|c| c.0)
            .max();
        assert_eq!(
            newest,
            Some(at),
            "checkpoints: {:?}",
            hotbed::checkpoint::list(&dir)
        );
    }
    let (bed2, report2) =
        prepare_resumable(&scene, &p, &settled, Some(&stage(dir.clone(), None))).unwrap();
    same_bed(&bed, &bed2);
    assert_eq!(report.time_s.to_bits(), report2.time_s.to_bits());
    assert_eq!(report.samples, report2.samples);
    assert_eq!(
        report.pressure_drop_pa.to_bits(),
        report2.pressure_drop_pa.to_bits()
    );
    assert!(
        !dir.exists(),
        "the checkpoints outlive the finished preparation"
    );

    // Checkpoints that are all refused (here damaged) are cleared: the preparation starts over,
    // its new checkpoints are the ones resumed, and the bed is the same again.
    prepare_resumable(&scene, &p, &settled, Some(&stage(dir.clone(), Some(a)))).unwrap_err();
    for (_, ck) in hotbed::checkpoint::list(&dir) {
        std::fs::write(ck.join("master.state"), b"damaged").unwrap();
    }
    prepare_resumable(&scene, &p, &settled, Some(&stage(dir.clone(), Some(5)))).unwrap_err();
    let steps_now: Vec<u64> = hotbed::checkpoint::list(&dir).iter().map(|c| c.0).collect();
    assert_eq!(steps_now, [5], "checkpoints after starting over");
    let (bed3, _) =
        prepare_resumable(&scene, &p, &settled, Some(&stage(dir.clone(), None))).unwrap();
    same_bed(&bed, &bed3);
}

/// `preparation.dt_fluid`: four fluid steps in one, the DEM step still within t_c/10 and no
/// finer than the run's, and the bed it ends in the same as the run's own step gives: both
/// meet the steadiness criterion (every sample of the window within `tolerance` of its mean),
/// so their heights and pressure drops agree within twice that tolerance.
#[test]
fn a_coarser_fluid_step_prepares_the_same_bed() {
    let scene = tiny();
    let p = Preparation {
        min_time: 0.05,
        window: 0.02,
        sample: 0.001,
        max_time: 0.5,
        ..Default::default()
    };
    let coarse = Preparation {
        dt_fluid: Some(4.0 * scene.time.dt_fluid),
        ..p.clone()
    };
    let ps = hotbed::prepare::preparation_scene(&scene, &coarse);
    let t_c = hotbed::dem::scene_contact_time(&scene);
    assert_eq!(ps.time.dt_fluid, 4.0 * scene.time.dt_fluid);
    assert!(
        ps.time.dt_dem() <= 0.1 * t_c * (1.0 + 1e-12),
        "{}",
        ps.time.dt_dem()
    );
    assert!(ps.time.dt_dem() >= scene.time.dt_dem() * (1.0 - 1e-12));
    assert_eq!(ps.macro_step(), ps.time.dt_fluid);

    let settled = build_bed(&scene, None).unwrap();
    let (_, fine) = prepare(&scene, &p, &settled).unwrap();
    let (_, wide) = prepare(&scene, &coarse, &settled).unwrap();
    let tol = 2.0 * p.tolerance;
    for (what, a, b) in [
        ("bed height", fine.bed_height_m, wide.bed_height_m),
        (
            "pressure drop",
            fine.pressure_drop_pa,
            wide.pressure_drop_pa,
        ),
    ] {
        assert!((a / b - 1.0).abs() <= tol, "{what}: {a} against {b}");
    }
}
