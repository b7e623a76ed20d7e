//! `hotbed campaign ... --slurm` under a real one-node SLURM: munged, slurmctld and slurmd
//! started here (configuration, state, spool, logs and the munge socket in a temporary folder),
//! a small campaign of tiny scenes written as jobs and submitted with its `submit.sh`, one array
//! task requeued while it runs. Every run finishes, `--status` says so, each run's series.csv
//! equals the same run made without SLURM byte for byte (the requeued one resumed from its
//! checkpoint), and `hotbed validate` reads the folder. Without `sbatch`, `slurmctld`, `slurmd`
//! and `munged` on PATH the test is skipped with a note, or fails with HOTBED_REQUIRE_SLURM=1
//! (CI, which installs them). A second test checks the written job files, without SLURM.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const HOTBED: &str = env!("CARGO_BIN_EXE_hotbed");

/// The tiny test scene as a Scene B-named run (so `hotbed validate` takes it): `t_end`, bed
/// seed, and a checkpoint every 0.3 s of wall time.
fn scene(dir: &Path, name: &str, t_end: &str, seed: u32) -> PathBuf {
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    let text = base
        .replace("name = \"tiny\"", &format!("name = \"{name}\""))
        .replace("seed = 3", &format!("seed = {seed}"))
        .replace("t_end = \"0.005 s\"", &format!("t_end = \"{t_end}\""))
        .replace("[output]\n", "[output]\ncheckpoint_interval = \"0.3 s\"\n");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Three runs on two beds (seeds 1 and 2 of the 2 mm fill); the second is long enough to be
/// requeued while it runs.
const RUNS: [(&str, &str, u32); 3] = [
    ("scene_b_d2_t900_f17.55", "0.05 s", 1),
    ("scene_b_d2_t700_f17.55", "0.4 s", 1),
    ("scene_b_d2_t900_f17.55_seed2", "0.05 s", 2),
];

fn scenes(dir: &Path) -> String {
    RUNS.iter()
        .map(|(n, t, s)| scene(dir, n, t, *s).display().to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn text(o: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn hotbed(cache: &Path, args: &[&str]) -> Output {
    Command::new(HOTBED)
        .args(args)
        .env("HOTBED_CACHE_DIR", cache)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn the_job_files_name_every_run_bed_and_dependency_with_absolute_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let list = scenes(d);
    let camp = d.join("camp");
    let cache = d.join("cache");
    let c = camp.to_str().unwrap();
    let o = hotbed(
        &cache,
        &[
            "campaign",
            "scenes",
            "--scenes",
            &list,
            "--out",
            c,
            "--slurm",
            "--partition",
            "batch,long",
            "--time",
            "1-12:00:00",
            "--cpus-per-task",
            "4",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = camp.join("slurm");
    let runs = std::fs::read_to_string(s.join("runs.sbatch")).unwrap();
    let camp_abs = std::fs::canonicalize(&camp).unwrap();
    let ca = camp_abs.display();
    for line in [
        "#SBATCH --array=1-3".to_string(),
        "#SBATCH --partition=batch,long".into(),
        "#SBATCH --time=1-12:00:00".into(),
        "#SBATCH --cpus-per-task=4".into(),
        "#SBATCH --requeue".into(),
        format!("#SBATCH --chdir={ca}"),
        format!("#SBATCH --output={ca}/slurm/logs/run-%a.out"),
        format!("export HOTBED_CACHE_DIR={}", cache.display()),
        format!("exec {HOTBED} campaign {ca} --task \"$SLURM_ARRAY_TASK_ID\""),
        "#   2 scene_b_d2_t700_f17.55".into(),
    ] {
        assert!(runs.lines().any(|l| l == line), "no `{line}` in\n{runs}");
    }
    // One job per settled bed: seeds 1 (runs 1, 2) and 2 (run 3).
    let d2 = std::fs::read_to_string(s.join("prepare-d2.sbatch")).unwrap();
    assert!(
        d2.contains(&format!("{HOTBED} campaign {ca} --task 1 --bed-only")),
        "{d2}"
    );
    assert!(!d2.contains("--task 2"), "{d2}");
    let d2b = std::fs::read_to_string(s.join("prepare-d2-2.sbatch")).unwrap();
    assert!(d2b.contains("--task 3 --bed-only"), "{d2b}");
    let submit = std::fs::read_to_string(s.join("submit.sh")).unwrap();
    for f in ["prepare-d2.sbatch", "prepare-d2-2.sbatch"] {
        assert!(
            submit.contains(&format!("id=$(submit {ca}/slurm/{f})")),
            "{submit}"
        );
    }
    assert!(
        submit.contains("--dependency=afterok$deps --kill-on-invalid-dep=yes"),
        "{submit}"
    );
    assert!(submit.contains("sbatch --parsable"), "{submit}");
    // Nothing ran; the plan names the runs, and --status reads the folder alone.
    for (n, _, _) in RUNS {
        assert!(!camp.join(n).exists(), "--slurm started {n}");
        assert!(camp.join(format!("plan/scenes/{n}.toml")).is_file());
    }
    let o = hotbed(&cache, &["campaign", c, "--status"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        out.contains("campaign: 3 runs: 0 finished, 0 running, 0 in progress"),
        "{out}"
    );
    assert!(out.contains("3 pending"), "{out}");
    // Bad job options are refused, naming the flag and the value.
    for (args, says) in [
        (vec!["--slurm", "--partition", "a b"], "--partition \"a b\""),
        (vec!["--slurm", "--time", "1:75:00"], "--time \"1:75:00\""),
        (vec!["--slurm", "--time", "0"], "a time limit of zero"),
        (vec!["--slurm", "--cpus-per-task", "0"], "--cpus-per-task 0"),
        (vec!["--partition", "batch"], "give it with --slurm"),
        (vec!["--slurm", "--task", "1"], "--slurm and --task"),
        (vec!["--task", "4"], "--task 4: the campaign has 3 run(s)"),
        (vec!["--bed-only"], "--bed-only"),
    ] {
        let mut a = vec!["campaign", c];
        a.extend(&args);
        let o = hotbed(&cache, &a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was taken");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// What the one-node SLURM needs on PATH.
const TOOLS: [&str; 7] = [
    "sbatch",
    "squeue",
    "sinfo",
    "scontrol",
    "slurmctld",
    "slurmd",
    "munged",
];

fn on_path(tool: &str) -> bool {
    let extra = ["/usr/sbin", "/sbin", "/usr/local/sbin"];
    std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .unwrap_or_default()
        .iter()
        .map(|d| d.as_path())
        .chain(extra.iter().map(Path::new))
        .any(|d| d.join(tool).is_file())
}

fn tool(name: &str) -> PathBuf {
    for d in ["/usr/sbin", "/sbin", "/usr/local/sbin"] {
        let p = Path::new(d).join(name);
        if p.is_file() {
            return p;
        }
    }
    PathBuf::from(name)
}

/// A free TCP port on this host.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The daemons, killed (and the jobs cancelled) however the test ends.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    children: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn cmd(&self, name: &str) -> Command {
        let mut c = Command::new(tool(name));
        c.env("SLURM_CONF", &self.conf).stdin(Stdio::null());
        c
    }

    fn run(&self, name: &str, args: &[&str]) -> Output {
        self.cmd(name).args(args).output().unwrap()
    }

    /// Every daemon's log, the last 60 lines each, for an error message.
    fn logs(&self) -> String {
        let mut s = String::new();
        for f in [
            "munged.log",
            "munged.out",
            "slurmctld.log",
            "slurmctld.out",
            "slurmd.log",
            "slurmd.out",
        ] {
            let t = std::fs::read_to_string(self.dir.join("log").join(f)).unwrap_or_default();
            let lines: Vec<&str> = t.lines().collect();
            let tail = &lines[lines.len().saturating_sub(60)..];
            s.push_str(&format!("--- {f}:\n{}\n", tail.join("\n")));
        }
        for (name, c) in &self.children {
            s.push_str(&format!("--- {name}: pid {}\n", c.id()));
        }
        s
    }

    fn start(&mut self, name: &'static str, args: &[&str], log: &str) {
        let out = std::fs::File::create(self.dir.join("log").join(log)).unwrap();
        let err = out.try_clone().unwrap();
        let child = self
            .cmd(name)
            .args(args)
            .stdout(out)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.children.push((name, child));
    }

    /// Fails, with the daemons' logs, if one of them has exited.
    fn check_alive(&mut self) {
        for (name, c) in &mut self.children {
            if let Some(st) = c.try_wait().unwrap() {
                let (name, st) = (*name, st);
                panic!("{name} exited ({st}):\n{}", self.logs());
            }
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs first (their steps outlive a killed slurmd), then the daemons, newest first.
        let _ = self
            .cmd("scancel")
            .args(["--partition=hotbed", "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(15) {
            let o = self.run("squeue", &["-h"]);
            if !o.status.success() || o.stdout.is_empty() {
                break;
            }
            std::thread::sleep(Duration::from_millis(250));
        }
        for (_, c) in self.children.iter_mut().rev() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn user() -> (String, bool) {
    let o = Command::new("id").arg("-un").output().unwrap();
    let name = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let uid = Command::new("id").arg("-u").output().unwrap();
    let root = String::from_utf8_lossy(&uid.stdout).trim() == "0";
    (name, root)
}

/// munged, slurmctld and slurmd on this host, up and the node idle (bounded waits).
fn cluster(dir: &Path) -> Cluster {
    for sub in ["state", "spool", "log", "run", "munge", "munge-key"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    use std::os::unix::fs::PermissionsExt;
    let perm = |p: &str, m: u32| {
        std::fs::set_permissions(dir.join(p), std::fs::Permissions::from_mode(m)).unwrap()
    };
    perm("munge-key", 0o700);
    perm("munge", 0o755);
    let mut c = Cluster {
        dir: dir.to_path_buf(),
        conf: dir.join("slurm.conf"),
        children: Vec::new(),
    };
    let key = dir.join("munge-key/munge.key");
    // A fresh key: 1 KiB from /dev/urandom (what mungekey makes), mode 0600.
    let bytes: Vec<u8> = {
        use std::io::Read;
        let mut b = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut b)
            .unwrap();
        b
    };
    std::fs::write(&key, bytes).unwrap();
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    let socket = dir.join("munge/munge.sock");
    let (user, root) = user();
    let p = |s: &str| dir.join(s).display().to_string();
    let mut args = vec![
        "-F".to_string(),
        format!("--socket={}", socket.display()),
        format!("--key-file={}", key.display()),
        format!("--log-file={}", p("log/munged.log")),
        format!("--pid-file={}", p("munge/munged.pid")),
        format!("--seed-file={}", p("munge-key/munged.seed")),
    ];
    if root {
        args.push("--force".into());
    }
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    c.start("munged", &a, "munged.out");
    let t0 = Instant::now();
    while !socket.exists() {
        c.check_alive();
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "munged made no socket in 30 s:\n{}",
            c.logs()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let host =
        String::from_utf8_lossy(&Command::new("hostname").arg("-s").output().unwrap().stdout)
            .trim()
            .to_string();
    assert!(!host.is_empty(), "hostname -s printed nothing");
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (ctld_port, d_port) = (free_port(), free_port());
    let conf = format!(
        "ClusterName=hotbedtest\n\
         SlurmctldHost={host}(127.0.0.1)\n\
         SlurmUser={user}\n\
         SlurmdUser={user}\n\
         AuthType=auth/munge\n\
         CredType=cred/munge\n\
         AuthInfo=socket={sock}\n\
         SlurmctldPort={ctld_port}\n\
         SlurmdPort={d_port}\n\
         StateSaveLocation={state}\n\
         SlurmdSpoolDir={spool}\n\
         SlurmctldPidFile={ctld_pid}\n\
         SlurmdPidFile={d_pid}\n\
         SlurmctldLogFile={ctld_log}\n\
         SlurmdLogFile={d_log}\n\
         ProctrackType=proctrack/linuxproc\n\
         TaskPlugin=task/none\n\
         JobAcctGatherType=jobacct_gather/none\n\
         SelectType=select/cons_tres\n\
         SelectTypeParameters=CR_CPU\n\
         MpiDefault=none\n\
         SwitchType=switch/none\n\
         AccountingStorageType=accounting_storage/none\n\
         JobCompType=jobcomp/none\n\
         SchedulerType=sched/backfill\n\
         ReturnToService=2\n\
         NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
         PartitionName=hotbed Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
        sock = socket.display(),
        state = p("state"),
        spool = p("spool"),
        ctld_pid = p("run/slurmctld.pid"),
        d_pid = p("run/slurmd.pid"),
        ctld_log = p("log/slurmctld.log"),
        d_log = p("log/slurmd.log"),
    );
    std::fs::write(&c.conf, conf).unwrap();
    c.start("slurmctld", &["-D", "-i"], "slurmctld.out");
    c.start("slurmd", &["-D"], "slurmd.out");
    let t0 = Instant::now();
    loop {
        c.check_alive();
        let o = c.run("sinfo", &["-h", "-o", "%T"]);
        let state = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if o.status.success() && state == "idle" {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the node is not idle after 60 s (sinfo: {:?} {}):\n{}",
            state,
            String::from_utf8_lossy(&o.stderr),
            c.logs()
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    c
}

#[test]
fn a_campaign_runs_to_the_end_under_a_one_node_slurm_bit_for_bit() {
    let missing: Vec<&str> = TOOLS.into_iter().filter(|t| !on_path(t)).collect();
    if !missing.is_empty() {
        let msg = format!(
            "SLURM test: not on PATH: {} (Debian: apt-get install slurm-wlm munge)",
            missing.join(", ")
        );
        if std::env::var("HOTBED_REQUIRE_SLURM").as_deref() == Ok("1") {
            panic!("{msg}; HOTBED_REQUIRE_SLURM=1 requires them");
        }
        eprintln!("{msg}: skipped");
        return;
    }
    let start = Instant::now();
    let note = |what: &str| {
        eprintln!(
            "slurm test: {what} at {:.1} s",
            start.elapsed().as_secs_f64()
        )
    };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let list = scenes(d);
    // The same runs without SLURM (a bed cache of their own).
    let plain = d.join("plain");
    let o = hotbed(
        &d.join("cache-plain"),
        &[
            "campaign",
            "scenes",
            "--scenes",
            &list,
            "--out",
            plain.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    note("the runs without SLURM done");
    let sl = cluster(&d.join("slurm"));
    note("the node is idle");
    let camp = d.join("camp");
    let c = camp.to_str().unwrap();
    let cache = d.join("cache");
    let o = hotbed(
        &cache,
        &[
            "campaign",
            "scenes",
            "--scenes",
            &list,
            "--out",
            c,
            "--slurm",
            "--partition",
            "hotbed",
            "--time",
            "10:00",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = sl
        .cmd("bash")
        .arg(camp.join("slurm/submit.sh"))
        .output()
        .unwrap();
    assert!(o.status.success(), "submit.sh: {}\n{}", text(&o), sl.logs());
    let said = String::from_utf8_lossy(&o.stdout).to_string();
    let array: String = said
        .lines()
        .find_map(|l| l.strip_prefix("runs: job array "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("submit.sh named no array: {said}"))
        .to_string();
    assert!(said.contains("bed d2: job "), "{said}");
    assert!(said.contains("bed d2-2: job "), "{said}");
    // Task 2 requeued once it has a checkpoint past the start; `--status` says it runs.
    let long = camp.join(RUNS[1].0);
    let checkpoints = |dir: &Path| -> Vec<String> {
        std::fs::read_dir(dir.join("checkpoints"))
            .map(|r| {
                r.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default()
    };
    let t0 = Instant::now();
    let mut seen_running = false;
    loop {
        let o = hotbed(&cache, &["campaign", c, "--status"]);
        let out = String::from_utf8_lossy(&o.stdout);
        seen_running |= out.contains(&format!("2/3 {}: running (pid ", RUNS[1].0));
        if checkpoints(&long)
            .iter()
            .any(|n| n.starts_with("step-") && n != "step-000000000000")
        {
            break;
        }
        assert!(
            hotbed::campaign::finished(&long).is_none(),
            "run 2 finished before it could be requeued (make it longer)"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "run 2 wrote no checkpoint in 300 s: {out}\n{}",
            sl.logs()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    note("run 2 has a checkpoint");
    let task = format!("{array}_2");
    let o = sl.run("scontrol", &["requeue", &task]);
    assert!(o.status.success(), "scontrol requeue {task}: {}", text(&o));
    // A requeued job waits for a begin time minutes on: moved to now once it is pending again
    // (after its first run has ended), until it runs.
    let t1 = Instant::now();
    loop {
        let o = sl.run("squeue", &["-h", "-j", &task, "-o", "%T"]);
        let state = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if o.status.success() && (state.is_empty() || state == "RUNNING" || state == "COMPLETED") {
            break;
        }
        if state == "PENDING" {
            sl.run(
                "scontrol",
                &["update", &format!("JobId={task}"), "StartTime=now"],
            );
        }
        assert!(
            t1.elapsed() < Duration::from_secs(120),
            "requeued {task} not running again after 120 s (state {state:?})\n{}",
            sl.logs()
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    note("run 2 requeued");
    let t0 = Instant::now();
    loop {
        let o = sl.run("squeue", &["-h"]);
        assert!(o.status.success(), "squeue: {}\n{}", text(&o), sl.logs());
        if o.stdout.is_empty() {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "jobs still queued after 10 min:\n{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            sl.logs()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let logs =
        |f: &str| std::fs::read_to_string(camp.join("slurm/logs").join(f)).unwrap_or_default();
    let all_logs = || {
        [
            "prepare-d2.out",
            "prepare-d2-2.out",
            "run-1.out",
            "run-2.out",
            "run-3.out",
        ]
        .iter()
        .map(|f| format!("--- {f}:\n{}", logs(f)))
        .collect::<String>()
    };
    for (k, (n, _, _)) in RUNS.iter().enumerate() {
        assert!(
            hotbed::campaign::finished(&camp.join(n)).is_some(),
            "run {} ({n}) did not finish:\n{}",
            k + 1,
            all_logs()
        );
        let a = std::fs::read(camp.join(n).join("series.csv")).unwrap();
        let b = std::fs::read(plain.join(n).join("series.csv")).unwrap();
        assert!(
            a == b,
            "{n}: series.csv under SLURM differs from the run without"
        );
    }
    // The prepare jobs made the beds; the requeued task went on from its checkpoint.
    assert!(
        logs("prepare-d2.out").contains("bed settled (cached)"),
        "{}",
        all_logs()
    );
    let run2 = logs("run-2.out");
    assert!(
        run2.contains("DUE TO JOB REQUEUE") || run2.contains("SIGTERM"),
        "{run2}"
    );
    assert!(
        run2.contains("task 2/3 scene_b_d2_t700_f17.55: resuming"),
        "{run2}"
    );
    assert!(seen_running, "--status never said run 2 was running");
    let o = hotbed(&cache, &["campaign", c, "--status"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        out.contains("campaign: 3 runs: 3 finished, 0 running"),
        "{out}"
    );
    // The report over the campaign folder (its tables are empty for runs this short; it reads
    // every run and writes its files).
    let val = d.join("validation");
    let o = hotbed(&cache, &["validate", c, "--out", val.to_str().unwrap()]);
    assert!(o.status.success(), "validate: {}", text(&o));
    let runs_csv = std::fs::read_to_string(val.join("runs.csv")).unwrap();
    for (n, _, _) in RUNS {
        assert!(
            runs_csv.contains(n),
            "validate's runs.csv lacks {n}: {runs_csv}"
        );
    }
    assert!(val.join("results.md").is_file());
}
