//! The DEM decomposed over MPI ranks (`--features mpi`, src/mpi.rs): `mpirun -n N hotbed run
//! SCENE --in-process` for N = 1, 2, 3 writes the threaded run's series.csv and final
//! checkpoint byte for byte, and a run stopped under 3 ranks, resumed under 2 and stopped
//! again, then resumed threaded, ends with them too.
//!
//! The scene (tests/fixtures/mpi.toml) has about 2,750 particles, so that its neighbour list
//! has 4 force chunks for the ranks to share. The MPI build is its own (`cargo build --release
//! --features mpi --target-dir target/mpi`, made here once, a few minutes the first time).
//! Without `mpirun` on PATH the test is skipped with a note, or fails with HOTBED_REQUIRE_MPI=1
//! (CI, which installs Open MPI).

use hotbed::dem::unit::DemCore;
use hotbed::gas::unit::GasUnitState;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const HOTBED: &str = env!("CARGO_BIN_EXE_hotbed");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The longest a single run may take before the test calls it hung.
const RUN_LIMIT: Duration = Duration::from_secs(300);

/// `tool` on PATH.
fn on_path(tool: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .map(|d| d.join(tool))
        .find(|p| p.is_file())
}

/// The `mpi`-feature hotbed, built once into target/mpi.
fn build_mpi_binary() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let t0 = Instant::now();
    let o = Command::new(&cargo)
        .current_dir(ROOT)
        .args([
            "build",
            "--release",
            "--features",
            "mpi",
            "--bin",
            "hotbed",
            "--target-dir",
            "target/mpi",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("{cargo}: {e}"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success(),
        "cargo build --release --features mpi failed (needs an MPI library and libclang: \
         Debian's libopenmpi-dev and libclang-dev):\n{err}"
    );
    eprintln!(
        "mpi test: the mpi build took {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Path::new(ROOT).join("target/mpi/release/hotbed")
}

/// A run's folder `dir/name` with the test scene in it (the runs write into `run` there).
fn run_dir(dir: &Path, name: &str) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(
        Path::new(ROOT).join("tests/fixtures/mpi.toml"),
        d.join("scene.toml"),
    )
    .unwrap();
    d
}

/// How to start the runs.
struct Launch {
    mpirun: PathBuf,
    /// Open MPI's flags (CI runs as root, and 3 ranks on 2 cores oversubscribe).
    flags: Vec<&'static str>,
    mpi_hotbed: PathBuf,
    cache: PathBuf,
}

impl Launch {
    /// `hotbed ARGS` in `cwd`: threaded (2 threads) for `ranks` = None, else under mpirun with
    /// one thread per rank. `tag` marks the ranks' environment (to find rank 0's pid).
    fn command(&self, cwd: &Path, ranks: Option<usize>, args: &[&str], tag: &str) -> Command {
        let mut c = match ranks {
            None => {
                let mut c = Command::new(HOTBED);
                c.env("RAYON_NUM_THREADS", "2");
                c
            }
            Some(n) => {
                let mut c = Command::new(&self.mpirun);
                c.args(&self.flags)
                    .args(["-n", &n.to_string()])
                    .arg(&self.mpi_hotbed)
                    .env("RAYON_NUM_THREADS", "1");
                c
            }
        };
        c.current_dir(cwd)
            .args(args)
            .env("HOTBED_CACHE_DIR", &self.cache)
            .env("HOTBED_MPI_TEST_TAG", tag)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }
}

/// Wait for `child` at most [`RUN_LIMIT`], killing it past that.
fn wait(mut child: Child, what: &str) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > RUN_LIMIT {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "{what}: still running after {} s, killed:\n{}",
                RUN_LIMIT.as_secs(),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

/// Run to the end; returns (stdout, wall seconds).
fn run_ok(l: &Launch, cwd: &Path, ranks: Option<usize>, args: &[&str]) -> (String, f64) {
    let what = format!("{ranks:?} ranks: hotbed {}", args.join(" "));
    let t0 = Instant::now();
    let o = wait(l.command(cwd, ranks, args, "").spawn().unwrap(), &what);
    let wall = t0.elapsed().as_secs_f64();
    assert!(
        o.status.success(),
        "{what} failed ({}):\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (String::from_utf8_lossy(&o.stdout).to_string(), wall)
}

/// Lines of series.csv so far.
fn rows(series: &Path) -> usize {
    std::fs::read_to_string(series)
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// The pid of rank 0 of the mpirun whose ranks carry `tag`.
fn rank0_pid(tag: &str) -> Option<i32> {
    let want = format!("HOTBED_MPI_TEST_TAG={tag}");
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let e = e.ok()?;
        let pid: i32 = e.file_name().to_str()?.parse().ok()?;
        let env = std::fs::read(e.path().join("environ")).ok()?;
        let vars: Vec<&[u8]> = env.split(|&b| b == 0).collect();
        let has = |v: &str| vars.contains(&v.as_bytes());
        (has(&want) && (has("OMPI_COMM_WORLD_RANK=0") || has("PMI_RANK=0"))).then_some(pid)
    })
}

/// Start `args` (with `ranks`), stop its rank 0 with SIGTERM once series.csv has `at` lines, and
/// check that it stopped with a checkpoint. Returns the macro step it stopped at.
fn stopped(l: &Launch, cwd: &Path, ranks: Option<usize>, args: &[&str], at: usize) -> u64 {
    let what = format!("{ranks:?} ranks: hotbed {}", args.join(" "));
    let tag = format!("{}-{}", std::process::id(), cwd.display());
    let mut child = l.command(cwd, ranks, args, &tag).spawn().unwrap();
    let series = cwd.join("run/series.csv");
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() && rows(&series) < at && t0.elapsed() < RUN_LIMIT {
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = match ranks {
        None => Some(child.id() as i32),
        Some(_) => rank0_pid(&tag),
    };
    if child.try_wait().unwrap().is_none() {
        let pid = pid.unwrap_or_else(|| panic!("{what}: rank 0 not found in /proc"));
        // SAFETY: kill(2) on a pid this test started (rank 0 of its mpirun).
        assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    }
    let o = wait(child, &what);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("SIGTERM"),
        "{what}: not stopped by the SIGTERM at {at} lines of series.csv ({}):\n{err}",
        o.status
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(cwd.join("run/summary.json")).expect("summary.json"),
    )
    .unwrap();
    assert_eq!(summary["run"]["interrupted_by"], "SIGTERM", "{summary}");
    summary["run"]["macro_steps_done"].as_u64().unwrap()
}

/// A unit state file of an in-process run (the unit's state, bincode: what
/// `fmi2_master::inprocess` writes).
fn decode<S: serde::de::DeserializeOwned>(bytes: &[u8]) -> S {
    bincode::deserialize(bytes).expect("an in-process unit state")
}

/// What a finished run ends with (the states: its newest checkpoint's).
struct Outcome {
    series: String,
    gas: Vec<u8>,
    /// Without its output folder.
    dem: Vec<u8>,
    particles: usize,
    chunks: usize,
}

fn result(cwd: &Path) -> Outcome {
    let run = cwd.join("run");
    let newest = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .max()
        .unwrap();
    let read = |f: &str| std::fs::read(newest.join(f)).unwrap();
    let mut dem: DemCore = decode(&read("dem.state"));
    dem.output_dir.clear();
    let gas: GasUnitState = decode(&read("gas.state"));
    Outcome {
        series: std::fs::read_to_string(run.join("series.csv")).unwrap(),
        gas: bincode::serialize(&gas).unwrap(),
        dem: bincode::serialize(&dem).unwrap(),
        particles: dem.solver.particles.len(),
        chunks: dem.solver.list.chunks(),
    }
}

/// `got` equals the reference `want`, or the first difference.
fn same(what: &str, want: &Outcome, got: &Path) {
    let g = result(got);
    if let Some((i, (a, b))) = want
        .series
        .lines()
        .zip(g.series.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!(
            "{what}: series.csv differs first at line {}:\n{a}\n{b}",
            i + 1
        );
    }
    assert_eq!(
        want.series.lines().count(),
        g.series.lines().count(),
        "{what}: series.csv differs in length"
    );
    assert!(want.series == g.series, "{what}: series.csv differs");
    assert!(want.gas == g.gas, "{what}: the final gas state differs");
    if want.dem != g.dem {
        let at = want.dem.iter().zip(&g.dem).position(|(a, b)| a != b);
        panic!(
            "{what}: the final DEM state differs ({} vs {} bytes, first at byte {at:?})",
            want.dem.len(),
            g.dem.len()
        );
    }
}

/// The traffic line rank 0 prints.
fn traffic(stdout: &str) -> &str {
    stdout
        .lines()
        .find(|l| l.starts_with("mpi: "))
        .unwrap_or("(no traffic line)")
}

#[test]
fn mpirun_on_1_2_3_ranks_equals_the_threaded_run_and_resumes_under_any_rank_count() {
    let Some(mpirun) = on_path("mpirun") else {
        let msg = "MPI test: mpirun not on PATH (Debian: apt-get install libopenmpi-dev \
                   openmpi-bin libclang-dev)";
        if std::env::var("HOTBED_REQUIRE_MPI").as_deref() == Ok("1") {
            panic!("{msg}; HOTBED_REQUIRE_MPI=1 requires it");
        }
        eprintln!("{msg}: skipped");
        return;
    };
    let version = Command::new(&mpirun)
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
        .unwrap_or_default();
    let flags = if version.contains("Open MPI") {
        vec!["--allow-run-as-root", "--oversubscribe"]
    } else {
        Vec::new()
    };
    let mpi_hotbed = build_mpi_binary();
    let tmp = tempfile::tempdir().unwrap();
    let l = Launch {
        mpirun,
        flags,
        mpi_hotbed,
        cache: tmp.path().join("beds"),
    };
    let args = ["run", "scene.toml", "--in-process", "--out", "run"];
    // The threaded reference (it settles the bed into the cache the others read).
    let a = run_dir(tmp.path(), "threaded");
    let (_, wall) = run_ok(&l, &a, None, &args);
    let want = result(&a);
    eprintln!(
        "mpi test: {} particles in {} force chunks; threaded (2 threads, bed settled first): {wall:.2} s",
        want.particles, want.chunks
    );
    assert!(want.chunks >= 4, "only {} force chunks", want.chunks);
    // Once more for a wall time without the settling.
    let a2 = run_dir(tmp.path(), "threaded-again");
    let (_, wall) = run_ok(&l, &a2, None, &args);
    eprintln!("mpi test: threaded (2 threads): {wall:.2} s");
    for n in [1, 2, 3] {
        let b = run_dir(tmp.path(), &format!("ranks-{n}"));
        let (out, wall) = run_ok(&l, &b, Some(n), &args);
        eprintln!("mpi test: mpirun -n {n}: {wall:.2} s; {}", traffic(&out));
        same(&format!("mpirun -n {n}"), &want, &b);
    }
    // Stopped under 3 ranks, resumed under 2 and stopped again, resumed threaded.
    let r = run_dir(tmp.path(), "resumed");
    let s1 = stopped(&l, &r, Some(3), &args, 3);
    let resume = ["run", "scene.toml", "--in-process", "--resume", "run"];
    let s2 = stopped(
        &l,
        &r,
        Some(2),
        &resume,
        rows(&r.join("run/series.csv")) + 3,
    );
    run_ok(&l, &r, None, &resume);
    eprintln!("mpi test: stopped under 3 ranks at macro step {s1}, under 2 at {s2}, then threaded");
    assert!(
        s1 < s2,
        "the run under 2 ranks did not go on from {s1} ({s2})"
    );
    same("stopped under 3 ranks and 2, resumed threaded", &want, &r);
}
