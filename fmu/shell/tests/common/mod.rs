//! The test unit and a Rust-side master harness shared by the shell tests.
//!
//! `TestUnit`: N decoupled linear ODEs dx_i/dt = -k x_i + gain u_i, integrated exactly
//! (x <- x e^{-k h} + gain u / k (1 - e^{-k h})), so results can be checked against the closed
//! form to round-off. Variables (table order):
//! x (Real output block, N), u (Real input block, N), k (Real fixed parameter, 1/s),
//! gain (Real tunable parameter), label (String fixed parameter), steps (Integer output),
//! fail_next / panic_next (Boolean inputs: make the next do_step fail / panic).
#![allow(dead_code)]

use fmi2_shell::ffi::*;
use fmi2_shell::{Causality, Log, Unit, UnitResult, VarSpec, VarTable, VarType, Variability};
use serde::{Deserialize, Serialize};
use std::ffi::{c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

pub const N: usize = 1000;
pub const X: usize = 0;
pub const U: usize = 1;
pub const K: usize = 2;
pub const GAIN: usize = 3;
pub const LABEL: usize = 4;
pub const STEPS: usize = 5;
pub const FAIL: usize = 6;
pub const PANIC: usize = 7;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct State {
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    k: f64,
    gain: f64,
    label: String,
    steps: i32,
    fail_next: bool,
    panic_next: bool,
}

pub struct TestUnit {
    vars: VarTable,
    s: State,
    pub resources: Option<PathBuf>,
    /// Number of get_real calls (to check that consecutive VRs are grouped).
    pub get_real_calls: AtomicUsize,
}

pub fn table() -> VarTable {
    let mut v = vec![
        VarSpec::real(
            "x",
            "state",
            Causality::Output,
            Variability::Continuous,
            None,
            "m",
            N,
        ),
        VarSpec::real(
            "u",
            "forcing",
            Causality::Input,
            Variability::Continuous,
            Some(0.0),
            "m/s",
            N,
        ),
        VarSpec::real(
            "k",
            "rate",
            Causality::Parameter,
            Variability::Fixed,
            Some(1.0),
            "1/s",
            1,
        ),
        VarSpec::real(
            "gain",
            "gain",
            Causality::Parameter,
            Variability::Tunable,
            Some(2.0),
            "",
            1,
        ),
        VarSpec::string_parameter("label", "a label", "hello"),
    ];
    v.push(VarSpec {
        name: "steps".into(),
        description: "steps taken".into(),
        causality: Causality::Output,
        variability: Variability::Discrete,
        ty: VarType::Integer { start: None },
        len: 1,
    });
    for name in ["fail_next", "panic_next"] {
        v.push(VarSpec {
            name: name.into(),
            description: String::new(),
            causality: Causality::Input,
            variability: Variability::Discrete,
            ty: VarType::Boolean { start: Some(false) },
            len: 1,
        });
    }
    VarTable::new(v)
}

fn initial() -> State {
    State {
        t: 0.0,
        x: (0..N).map(|i| i as f64 * 1e-3).collect(),
        u: vec![0.0; N],
        k: 1.0,
        gain: 2.0,
        label: "hello".into(),
        steps: 0,
        fail_next: false,
        panic_next: false,
    }
}

impl Unit for TestUnit {
    const MODEL_IDENTIFIER: &'static str = "shell_test";
    type State = State;

    fn instantiate(resources: Option<&Path>, _log: &Log) -> UnitResult<Self> {
        if resources.is_some_and(|p| p.ends_with("panic")) {
            panic!("instantiate asked to panic");
        }
        if resources.is_some_and(|p| p.ends_with("fail")) {
            return Err("resources folder 'fail' refused".into());
        }
        Ok(TestUnit {
            vars: table(),
            s: initial(),
            resources: resources.map(Path::to_path_buf),
            get_real_calls: AtomicUsize::new(0),
        })
    }
    fn variables(&self) -> &VarTable {
        &self.vars
    }
    fn guid(&self) -> String {
        self.vars.guid("scene: test")
    }
    fn setup_experiment(&mut self, start: f64, _stop: Option<f64>) -> UnitResult {
        self.s.t = start;
        Ok(())
    }
    fn exit_initialization(&mut self, _log: &Log) -> UnitResult {
        if self.s.k <= 0.0 {
            return Err(format!("k = {} must be > 0", self.s.k));
        }
        Ok(())
    }
    fn get_real(&self, var: usize, start: usize, out: &mut [f64]) -> UnitResult {
        self.get_real_calls.fetch_add(1, Ordering::Relaxed);
        let n = out.len();
        match var {
            X => out.copy_from_slice(&self.s.x[start..start + n]),
            U => out.copy_from_slice(&self.s.u[start..start + n]),
            K => out[0] = self.s.k,
            GAIN => out[0] = self.s.gain,
            _ => return Err(format!("no Real variable {var}")),
        }
        Ok(())
    }
    fn set_real(&mut self, var: usize, start: usize, values: &[f64]) -> UnitResult {
        match var {
            U => self.s.u[start..start + values.len()].copy_from_slice(values),
            K => self.s.k = values[0],
            GAIN => self.s.gain = values[0],
            _ => return Err(format!("Real variable {var} is not settable")),
        }
        Ok(())
    }
    fn get_integer(&self, var: usize, _start: usize, out: &mut [i32]) -> UnitResult {
        match var {
            STEPS => out[0] = self.s.steps,
            _ => return Err(format!("no Integer variable {var}")),
        }
        Ok(())
    }
    fn get_boolean(&self, var: usize, _start: usize, out: &mut [bool]) -> UnitResult {
        match var {
            FAIL => out[0] = self.s.fail_next,
            PANIC => out[0] = self.s.panic_next,
            _ => return Err(format!("no Boolean variable {var}")),
        }
        Ok(())
    }
    fn set_boolean(&mut self, var: usize, _start: usize, values: &[bool]) -> UnitResult {
        match var {
            FAIL => self.s.fail_next = values[0],
            PANIC => self.s.panic_next = values[0],
            _ => return Err(format!("no Boolean variable {var}")),
        }
        Ok(())
    }
    fn get_string(&self, var: usize) -> UnitResult<String> {
        match var {
            LABEL => Ok(self.s.label.clone()),
            _ => Err(format!("no String variable {var}")),
        }
    }
    fn set_string(&mut self, var: usize, value: &str) -> UnitResult {
        match var {
            LABEL => self.s.label = value.to_string(),
            _ => return Err(format!("no String variable {var}")),
        }
        Ok(())
    }
    fn time(&self) -> f64 {
        self.s.t
    }
    /// A nominal internal step of 1 us: the shell refuses steps over 1 s (10^6 of them).
    fn internal_step(&self) -> Option<f64> {
        Some(1e-6)
    }
    fn do_step(&mut self, t: f64, h: f64, log: &Log) -> UnitResult {
        if self.s.panic_next {
            panic!("unit asked to panic at t = {t}");
        }
        if self.s.fail_next {
            self.s.fail_next = false;
            return Err(format!("asked to fail at t = {t} (100% on purpose)"));
        }
        let a = (-self.s.k * h).exp();
        let b = self.s.gain / self.s.k * (1.0 - a);
        for (x, u) in self.s.x.iter_mut().zip(&self.s.u) {
            *x = *x * a + b * u;
        }
        self.s.t = t + h;
        self.s.steps += 1;
        log.event(&format!("stepped to {}", self.s.t));
        Ok(())
    }
    fn reset(&mut self, _log: &Log) -> UnitResult {
        self.s = initial();
        Ok(())
    }
    fn save_state(&self) -> State {
        self.s.clone()
    }
    fn restore_state(&mut self, state: &State) -> UnitResult {
        if state.x.len() != N || state.u.len() != N {
            return Err("state of another size".into());
        }
        self.s = state.clone();
        Ok(())
    }
}

// ---------------------------------------------------------------- master-side harness

/// One logged line: (status, category, format, message).
pub type Line = (i32, String, String, String);

/// Where the test logger writes (the componentEnvironment).
#[derive(Default)]
pub struct Recorder {
    pub lines: Mutex<Vec<Line>>,
}

/// The logger as the shell calls it: (env, instance, status, category, "%s", message). Rust
/// cannot define a C-variadic function, so this fixed-arity function is cast to the variadic
/// type: on x86-64 System V and AArch64 Linux the first variadic argument is passed exactly
/// like a 6th fixed one.
unsafe extern "C" fn logger6(
    env: fmi2ComponentEnvironment,
    _instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    message: fmi2String,
) {
    let text = |p: fmi2String| {
        if p.is_null() {
            String::from("<NULL>")
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let rec = unsafe { &*(env as *const Recorder) };
    if let Ok(mut l) = rec.lines.lock() {
        l.push((status.0, text(category), text(format), text(message)));
    }
}

pub fn logger() -> fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        fmi2String,
    );
    type Variadic = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    );
    // SAFETY: see `logger6`; both are plain function pointers of the same size.
    Some(unsafe { std::mem::transmute::<Fixed, Variadic>(logger6 as Fixed) })
}

/// Callback struct pointing at `rec`.
pub fn callbacks(rec: &Recorder) -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: logger(),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: rec as *const Recorder as *mut c_void,
    }
}

pub fn test_guid() -> String {
    TestUnit::instantiate(None, &Log::silent()).unwrap().guid()
}

pub fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}
