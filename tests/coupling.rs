//! The master's coupling schemes on the tiny scene: every scheme runs, the FMU path equals the
//! in-process path, the iterative scheme converges, and a failing unit stops the run cleanly
//! with a resumable state.

mod common;

use hotbed::master::fmu::FmuError;
use hotbed::master::unit::{CoSimUnit, SavedState};
use hotbed::run::{make_units, run_scene, run_units, RunError, RunOptions};
use modeldescription::ModelDescription;

fn opts(scheme: &str, in_process: bool) -> RunOptions {
    RunOptions {
        scheme: Some(scheme.into()),
        in_process,
        quiet: true,
        no_output: true,
        t_end: Some(1e-3),
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-coupling-{}-{scheme}", std::process::id())),
        ),
        ..Default::default()
    }
}

#[test]
fn every_scheme_runs_and_stays_physical() {
    let scene = common::tiny();
    for scheme in [
        "jacobi",
        "gauss_seidel_dem_first",
        "gauss_seidel_gas_first",
        "iterative",
    ] {
        let rec =
            run_scene(&scene, &opts(scheme, true)).unwrap_or_else(|e| panic!("{scheme}: {e}"));
        let last = rec.last.unwrap();
        assert_eq!(rec.steps, 40, "{scheme}");
        // The hot jet can only warm the gas, never above the jet or below the bed temperature.
        for t in &last.t_gas {
            assert!(
                *t >= 300.0 - 1e-6 && *t <= 700.0 + 1e-6,
                "{scheme}: T_gas = {t}"
            );
        }
        for e in &last.porosity {
            assert!(*e > 0.2 && *e <= 1.0, "{scheme}: porosity = {e}");
        }
        if scheme == "iterative" {
            let mean = rec.coupling_iterations.iter().sum::<usize>() as f64 / rec.steps as f64;
            assert!(
                mean >= 2.0,
                "the iterative scheme must iterate at least once more"
            );
        }
    }
}

#[test]
fn fmu_path_equals_in_process_path() {
    let scene = common::tiny();
    let a = run_scene(&scene, &opts("gauss_seidel_dem_first", false))
        .unwrap()
        .last
        .unwrap();
    let b = run_scene(&scene, &opts("gauss_seidel_dem_first", true))
        .unwrap()
        .last
        .unwrap();
    // The same Rust code on both sides of the C boundary: identical bits.
    assert_eq!(a.t_gas, b.t_gas);
    assert_eq!(a.porosity, b.porosity);
}

/// A unit that fails at its `fail_at`-th step, as a unit returning fmi2Error would.
struct Failing {
    inner: Box<dyn CoSimUnit>,
    steps: usize,
    fail_at: usize,
}

impl CoSimUnit for Failing {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn description(&self) -> &ModelDescription {
        self.inner.description()
    }
    fn setup(&mut self, s: f64, e: Option<f64>) -> Result<(), FmuError> {
        self.inner.setup(s, e)
    }
    fn enter_init(&mut self) -> Result<(), FmuError> {
        self.inner.enter_init()
    }
    fn exit_init(&mut self) -> Result<(), FmuError> {
        self.inner.exit_init()
    }
    fn get_real(&mut self, v: &[u32], o: &mut [f64]) -> Result<(), FmuError> {
        self.inner.get_real(v, o)
    }
    fn set_real(&mut self, v: &[u32], x: &[f64]) -> Result<(), FmuError> {
        self.inner.set_real(v, x)
    }
    fn set_string(&mut self, v: u32, x: &str) -> Result<(), FmuError> {
        self.inner.set_string(v, x)
    }
    fn get_integer(&mut self, v: &[u32], o: &mut [i32]) -> Result<(), FmuError> {
        self.inner.get_integer(v, o)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        self.steps += 1;
        if self.steps == self.fail_at {
            return Err(FmuError::Call {
                unit: self.name().into(),
                call: "fmi2DoStep".into(),
                status: "fmi2Error".into(),
                messages: "injected failure for the test".into(),
            });
        }
        self.inner.do_step(t, h)
    }
    fn save(&mut self) -> Result<SavedState, FmuError> {
        self.inner.save()
    }
    fn restore(&mut self, s: &SavedState) -> Result<(), FmuError> {
        self.inner.restore(s)
    }
    fn free_state(&mut self, s: SavedState) {
        self.inner.free_state(s)
    }
    fn serialize(&mut self) -> Result<Vec<u8>, FmuError> {
        self.inner.serialize()
    }
    fn deserialize(&mut self, b: &[u8]) -> Result<(), FmuError> {
        self.inner.deserialize(b)
    }
    fn terminate(&mut self) -> Result<(), FmuError> {
        self.inner.terminate()
    }
}

#[test]
fn a_failing_unit_stops_the_run_cleanly_and_it_resumes() {
    let scene = common::tiny();
    let dir = tempfile::tempdir().unwrap();
    let o = RunOptions {
        scheme: Some("gauss_seidel_dem_first".into()),
        quiet: true,
        no_output: true,
        t_end: Some(1e-3),
        checkpoint_interval: Some(0.0),
        ..Default::default()
    };
    // The clean reference.
    let clean_units = make_units(&scene, &dir.path().join("clean"), true).unwrap();
    let clean = run_units(&scene, clean_units, &dir.path().join("clean"), &o).unwrap();
    // The gas unit fails at its 30th step of 40.
    let out = dir.path().join("failing");
    let mut units = make_units(&scene, &out, true).unwrap();
    let gas = units.remove(0);
    units.insert(
        0,
        Box::new(Failing {
            inner: gas,
            steps: 0,
            fail_at: 30,
        }),
    );
    let err = run_units(&scene, units, &out, &o).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, RunError::Stopped { .. }), "{msg}");
    assert!(
        msg.contains("gas") && msg.contains("injected failure"),
        "{msg}"
    );
    assert!(out.join("series.csv").is_file() && out.join("summary.json").is_file());
    assert!(msg.contains("--resume"), "{msg}");
    // A checkpoint after every step (interval 0): the newest is the last good step, 29.
    let cks = hotbed::checkpoint::list(&out.join("checkpoints"));
    assert_eq!(cks.len(), hotbed::checkpoint::KEEP, "{cks:?}");
    assert_eq!(cks.iter().map(|c| c.0).max(), Some(29));
    for f in [
        "gas.state",
        "dem.state",
        "master.state",
        "time.txt",
        "manifest.json",
    ] {
        let newest = &cks.iter().max().unwrap().1;
        assert!(newest.join(f).is_file(), "{}/{f}", newest.display());
    }
    // Resume in the same folder from the last good states and finish: the same result as the
    // clean run, and series.csv equal to the clean run's bit for bit.
    let resumed_units = make_units(&scene, &out, true).unwrap();
    let mut r = o.clone();
    r.resume = Some(out.clone());
    let resumed = run_units(&scene, resumed_units, &out, &r).unwrap();
    assert_eq!(resumed.resumed_from_step, Some(29));
    assert_eq!(
        std::fs::read_to_string(out.join("series.csv")).unwrap(),
        std::fs::read_to_string(dir.path().join("clean").join("series.csv")).unwrap()
    );
    assert_eq!(resumed.last.unwrap().t_gas, clean.last.unwrap().t_gas);
}

/// IQN-ILS converges to the same coupled solution as Aitken relaxation: both iterate every
/// macro step to a scaled residual of 1e-9, so their fields at the end agree to well below the
/// change one macro step makes (1e-6 relative), and it needs fewer iterations (measured with
/// `hotbed bench iterations tests/fixtures/tiny.toml`: 6.9 with reuse, 12.8 for Aitken).
#[test]
fn iqn_ils_converges_to_the_aitken_solution_in_fewer_iterations() {
    let mut scene = common::tiny();
    scene.coupling.tolerance = 1e-9;
    scene.coupling.max_iterations = 50;
    let run = |relax: &str| {
        let mut s = scene.clone();
        s.coupling.relaxation = relax.into();
        let mut o = opts("iterative", true);
        o.out_dir = Some(
            std::env::temp_dir().join(format!("hotbed-coupling-{}-{relax}", std::process::id())),
        );
        run_scene(&s, &o).unwrap_or_else(|e| panic!("{relax}: {e}"))
    };
    let (a, q) = (run("aitken"), run("iqn_ils"));
    let (fa, fq) = (a.last.unwrap(), q.last.unwrap());
    let rel = |x: &[f64], y: &[f64]| {
        let d: f64 = x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>();
        let n: f64 = y.iter().map(|q| q * q).sum::<f64>();
        (d / n).sqrt()
    };
    assert!(
        rel(&fq.t_gas, &fa.t_gas) < 1e-6,
        "{}",
        rel(&fq.t_gas, &fa.t_gas)
    );
    assert!(rel(&fq.porosity, &fa.porosity) < 1e-6);
    // Neither hit the iteration limit.
    assert!(a.coupling_iterations.iter().all(|&k| k < 50));
    assert!(q.coupling_iterations.iter().all(|&k| k < 50));
    let (ia, iq): (usize, usize) = (
        a.coupling_iterations.iter().sum(),
        q.coupling_iterations.iter().sum(),
    );
    assert!(iq < ia, "IQN-ILS {iq} iterations, Aitken {ia}");
}

/// FMI 2.0 §4.2.4 (fmi2DoStep, stopTime of fmi2SetupExperiment): a t_end that is not a whole
/// multiple of the macro step ends with one shortened step, exactly at t_end, never past it.
#[test]
fn the_last_macro_step_is_shortened_to_end_at_t_end() {
    let scene = common::tiny();
    for (scheme, in_process) in [("gauss_seidel_dem_first", false), ("jacobi", true)] {
        let mut o = opts(scheme, in_process);
        o.t_end = Some(5e-3);
        o.macro_step = Some(4e-4); // 12.5 steps
        let rec = run_scene(&scene, &o).unwrap_or_else(|e| panic!("{scheme}: {e}"));
        assert_eq!(rec.steps, 13, "{scheme}");
        assert_eq!(rec.rows.last().unwrap().t, 5e-3, "{scheme}");
        assert_eq!(hotbed::run::macro_steps(5e-3, 4e-4), 13);
        assert_eq!(hotbed::run::macro_steps(5e-3, 2.5e-5), 200);
    }
}
