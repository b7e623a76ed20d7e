//! `hotbed campaign`: killed with SIGKILL in its second run and started again with the same
//! command, it skips the finished run, resumes the killed one from its checkpoint and runs the
//! rest; the resumed run's series equals a standalone run's bit for bit. Between the two,
//! `--status` reports each run's state without running anything.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const HOTBED: &str = env!("CARGO_BIN_EXE_hotbed");

fn scenes(dir: &Path) -> Vec<PathBuf> {
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    (1..=3)
        .map(|k| {
            let text = base
                .replace("name = \"tiny\"", &format!("name = \"tiny{k}\""))
                .replace("seed = 3", &format!("seed = {k}"))
                .replace("t_end = \"0.005 s\"", "t_end = \"0.15 s\"")
                .replace("[output]\n", "[output]\ncheckpoint_interval = \"0.2 s\"\n");
            let p = dir.join(format!("tiny{k}.toml"));
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect()
}

fn campaign(dir: &Path) -> Command {
    let mut c = Command::new(HOTBED);
    c.current_dir(dir)
        .args([
            "campaign",
            "scenes",
            "--scenes",
            "tiny1.toml,tiny2.toml,tiny3.toml",
            "--out",
            "camp",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

#[test]
fn a_killed_campaign_continues_without_redoing_finished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    scenes(d);
    let mut child = campaign(d).spawn().unwrap();
    // Kill once the first run has finished and the second has written some rows.
    let first = d.join("camp/tiny1/summary.json");
    let second = d.join("camp/tiny2/series.csv");
    let rows = |p: &Path| {
        std::fs::read_to_string(p)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while !(first.is_file() && rows(&second) > 120) && t0.elapsed().as_secs() < 120 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign ended early"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(hotbed::campaign::finished(&d.join("camp/tiny1")).is_some());
    assert!(hotbed::campaign::finished(&d.join("camp/tiny2")).is_none());
    let first_mtime = std::fs::metadata(&first).unwrap().modified().unwrap();
    // `--status` says where each run stands and runs nothing.
    let o = campaign(d).arg("--status").output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("1/3 tiny1: finished, 6000 macro steps in"),
        "{out}"
    );
    assert!(
        out.contains("2/3 tiny2: in progress, checkpoint at macro step "),
        "{out}"
    );
    assert!(out.contains(" of 6000 (t = "), "{out}");
    assert!(out.contains("3/3 tiny3: pending; bed "), "{out}");
    assert!(!d.join("camp/tiny3").exists(), "--status started a run");
    // The same command again.
    let o = campaign(d).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("1/3 tiny1: finished before, skipped"), "{out}");
    assert!(out.contains("2/3 tiny2: resuming"), "{out}");
    assert!(out.contains("3/3 tiny3: starting"), "{out}");
    assert!(err.contains("resuming from"), "{err}");
    assert_eq!(
        std::fs::metadata(&first).unwrap().modified().unwrap(),
        first_mtime,
        "the finished run was redone"
    );
    for k in 1..=3 {
        assert!(hotbed::campaign::finished(&d.join(format!("camp/tiny{k}"))).is_some());
    }
    let state = std::fs::read_to_string(d.join("camp/campaign.json")).unwrap();
    assert!(state.contains("skipped (finished before)"), "{state}");
    // The resumed run equals the same scene run alone.
    let o = Command::new(HOTBED)
        .current_dir(d)
        .args(["run", "tiny2.toml", "--out", "alone"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(
        std::fs::read_to_string(d.join("alone/series.csv")).unwrap()
            == std::fs::read_to_string(d.join("camp/tiny2/series.csv")).unwrap()
    );
    // A third start has nothing left to do.
    let o = campaign(d).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert_eq!(out.matches("finished before, skipped").count(), 3, "{out}");
}
