//! The exported C API of the FMI 2.0 shell, driven like a master would.
mod common;

use common::*;
use fmi2_shell::ffi::*;

fmi2_shell::export_fmi2!(TestUnit);

#[test]
fn all_34_functions_are_exported() {
    let f: [usize; 34] = [
        fmi2GetTypesPlatform as *const () as usize,
        fmi2GetVersion as *const () as usize,
        fmi2SetDebugLogging as *const () as usize,
        fmi2Instantiate as *const () as usize,
        fmi2FreeInstance as *const () as usize,
        fmi2SetupExperiment as *const () as usize,
        fmi2EnterInitializationMode as *const () as usize,
        fmi2ExitInitializationMode as *const () as usize,
        fmi2Terminate as *const () as usize,
        fmi2Reset as *const () as usize,
        fmi2GetReal as *const () as usize,
        fmi2GetInteger as *const () as usize,
        fmi2GetBoolean as *const () as usize,
        fmi2GetString as *const () as usize,
        fmi2SetReal as *const () as usize,
        fmi2SetInteger as *const () as usize,
        fmi2SetBoolean as *const () as usize,
        fmi2SetString as *const () as usize,
        fmi2GetFMUstate as *const () as usize,
        fmi2SetFMUstate as *const () as usize,
        fmi2FreeFMUstate as *const () as usize,
        fmi2SerializedFMUstateSize as *const () as usize,
        fmi2SerializeFMUstate as *const () as usize,
        fmi2DeSerializeFMUstate as *const () as usize,
        fmi2GetDirectionalDerivative as *const () as usize,
        fmi2SetRealInputDerivatives as *const () as usize,
        fmi2GetRealOutputDerivatives as *const () as usize,
        fmi2DoStep as *const () as usize,
        fmi2CancelStep as *const () as usize,
        fmi2GetStatus as *const () as usize,
        fmi2GetRealStatus as *const () as usize,
        fmi2GetIntegerStatus as *const () as usize,
        fmi2GetBooleanStatus as *const () as usize,
        fmi2GetStringStatus as *const () as usize,
    ];
    let distinct: std::collections::HashSet<usize> = f.iter().copied().collect();
    assert_eq!(distinct.len(), FMI2_CS_FUNCTIONS.len());
    // The signatures are the standard's: they coerce to the function-pointer types.
    let _: fmi2DoStepTYPE = fmi2DoStep;
    let _: fmi2InstantiateTYPE = fmi2Instantiate;
    let _: fmi2GetRealTYPE = fmi2GetReal;
    let _: fmi2SerializeFMUstateTYPE = fmi2SerializeFMUstate;
    let v = unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
}

use fmi2_shell::glue;
use fmi2_shell::MachineState;
use std::ffi::{c_char, CStr};
use std::ptr::{null, null_mut};

// Value references of the test unit (per base type, in table order).
const VR_X: u32 = 0;
const VR_U: u32 = N as u32;
const VR_K: u32 = 2 * N as u32;
const VR_GAIN: u32 = VR_K + 1;
const VR_STEPS: u32 = 0;
const VR_FAIL: u32 = 0;
const VR_PANIC: u32 = 1;
const VR_LABEL: u32 = 0;

/// A master's view of one instance.
struct Fmu {
    c: fmi2Component,
    rec: Box<Recorder>,
    _cb: Box<fmi2CallbackFunctions>,
}

fn instantiate_raw(
    guid: &str,
    ty: fmi2Type,
    resources: Option<&str>,
) -> (fmi2Component, Box<Recorder>, Box<fmi2CallbackFunctions>) {
    let rec = Box::<Recorder>::default();
    let cb = Box::new(callbacks(&rec));
    let name = cstr("inst");
    let guid = cstr(guid);
    let res = resources.map(cstr);
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            ty,
            guid.as_ptr(),
            res.as_ref().map_or(null(), |r| r.as_ptr()),
            &*cb,
            fmi2False,
            fmi2True,
        )
    };
    (c, rec, cb)
}

impl Fmu {
    fn new() -> Fmu {
        let (c, rec, cb) = instantiate_raw(&test_guid(), fmi2CoSimulation, None);
        assert!(!c.is_null());
        Fmu { c, rec, _cb: cb }
    }
    /// Instantiated, set up at t = 0 and initialized.
    fn ready() -> Fmu {
        let f = Fmu::new();
        unsafe {
            assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
        }
        f
    }
    fn lines(&self) -> Vec<Line> {
        self.rec.lines.lock().unwrap().clone()
    }
    fn logged(&self, needle: &str) -> bool {
        self.lines().iter().any(|l| l.3.contains(needle))
    }
    fn clear(&self) {
        self.rec.lines.lock().unwrap().clear();
    }
    fn state(&self) -> MachineState {
        unsafe { glue::instance::<TestUnit>(self.c) }
            .unwrap()
            .machine_state()
    }
    fn get(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut v = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }
    fn x(&self) -> Vec<f64> {
        let vrs: Vec<u32> = (VR_X..VR_X + N as u32).collect();
        let (s, v) = self.get(&vrs);
        assert_eq!(s, fmi2OK);
        v
    }
    fn set(&self, vrs: &[u32], v: &[f64]) -> fmi2Status {
        assert_eq!(vrs.len(), v.len());
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()) }
    }
    fn set_bool(&self, vr: u32, b: bool) -> fmi2Status {
        let v = [b as fmi2Boolean];
        unsafe { fmi2SetBoolean(self.c, &vr, 1, v.as_ptr()) }
    }
    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, fmi2True) }
    }
    fn get_state(&self) -> fmi2FMUstate {
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut s) }, fmi2OK);
        assert!(!s.is_null());
        s
    }
    fn serialize(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        assert_eq!(
            unsafe { fmi2SerializedFMUstateSize(self.c, s, &mut n) },
            fmi2OK
        );
        let mut buf = vec![0u8; n];
        let st = unsafe { fmi2SerializeFMUstate(self.c, s, buf.as_mut_ptr() as *mut c_char, n) };
        assert_eq!(st, fmi2OK);
        buf
    }
    fn deserialize(&self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = null_mut();
        let st = unsafe {
            fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s)
        };
        (st, s)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

#[test]
fn instantiate_checks_type_guid_callbacks_and_resources() {
    // GUID mismatch: NULL and a logged line naming both GUIDs.
    let (c, rec, _cb) = instantiate_raw(
        "{00000000-0000-0000-0000-000000000000}",
        fmi2CoSimulation,
        None,
    );
    assert!(c.is_null());
    let lines = rec.lines.lock().unwrap().clone();
    assert!(
        lines.iter().any(|l| l.0 == fmi2Error.0
            && l.3.contains("GUID mismatch")
            && l.3.contains(&test_guid())),
        "{lines:?}"
    );
    // Model exchange is refused.
    let (c, rec, _cb) = instantiate_raw(&test_guid(), fmi2ModelExchange, None);
    assert!(c.is_null());
    assert!(rec
        .lines
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.3.contains("fmuType 0")));
    // NULL callbacks or logger: NULL without a crash.
    let (name, guid) = (cstr("i"), cstr(&test_guid()));
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            null(),
            null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    };
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            null(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
    // Resource URI: percent-decoded path handed to the unit; a non-file URI refused.
    let (c, _rec, _cb) = instantiate_raw(
        &test_guid(),
        fmi2CoSimulation,
        Some("file:///tmp/my%20fmu/resources"),
    );
    assert!(!c.is_null());
    let res = unsafe { glue::instance::<TestUnit>(c) }
        .unwrap()
        .unit()
        .resources
        .clone();
    assert_eq!(
        res.as_deref(),
        Some(std::path::Path::new("/tmp/my fmu/resources"))
    );
    unsafe { fmi2FreeInstance(c) };
    let (c, rec, _cb) = instantiate_raw(&test_guid(), fmi2CoSimulation, Some("http://x/r"));
    assert!(c.is_null());
    assert!(rec
        .lines
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.3.contains("not a file: URI")));
    // The unit's own error and a panic in the unit: NULL, logged.
    let (c, rec, _cb) = instantiate_raw(&test_guid(), fmi2CoSimulation, Some("file:/r/fail"));
    assert!(c.is_null());
    assert!(rec
        .lines
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.3.contains("'fail' refused")));
    let (c, rec, _cb) = instantiate_raw(&test_guid(), fmi2CoSimulation, Some("file:/r/panic"));
    assert!(c.is_null());
    assert!(rec
        .lines
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.0 == fmi2Fatal.0 && l.3.contains("instantiate asked to panic")));
}

#[test]
fn resource_uris() {
    let p = |u: &str| glue::resource_path(u).map(|p| p.display().to_string());
    assert_eq!(p("file:///a/b%25c").unwrap(), "/a/b%c");
    assert_eq!(p("file://localhost/a/b").unwrap(), "/a/b");
    assert_eq!(p("file:/a/b/").unwrap(), "/a/b/");
    assert!(p("file://host/a").is_err());
    assert!(p("file:relative").is_err());
    assert!(p("file:///a%2").is_err());
    assert!(p("/plain/path").is_err());
}

#[test]
fn state_machine_rejects_calls_in_the_wrong_state() {
    let f = Fmu::new();
    assert_eq!(f.state(), MachineState::Instantiated);
    // DoStep and getters before initialization.
    assert_eq!(f.step(0.0, 0.1), fmi2Error);
    assert!(f.logged("fmi2DoStep: not allowed in state Instantiated"));
    assert_eq!(f.get(&[VR_X]).0, fmi2Error);
    assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, fmi2Error);
    assert_eq!(unsafe { fmi2Terminate(f.c) }, fmi2Error);
    // A rejected call changes nothing: the normal sequence still works.
    assert_eq!(f.state(), MachineState::Instantiated);
    assert_eq!(unsafe { fmi2EnterInitializationMode(f.c) }, fmi2OK);
    f.clear();
    assert_eq!(unsafe { fmi2EnterInitializationMode(f.c) }, fmi2Error);
    assert!(f.logged("fmi2EnterInitializationMode: not allowed in state InitializationMode"));
    assert_eq!(
        unsafe { fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0) },
        fmi2Error
    );
    assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, fmi2OK);
    assert_eq!(f.state(), MachineState::StepComplete);
    assert_eq!(f.step(0.0, 0.1), fmi2OK);
    assert_eq!(unsafe { fmi2Terminate(f.c) }, fmi2OK);
    assert_eq!(f.step(0.1, 0.1), fmi2Error);
    assert!(f.logged("fmi2DoStep: not allowed in state Terminated"));
    // Getters stay usable after terminate; setters do not.
    assert_eq!(f.get(&[VR_X + 5]).0, fmi2OK);
    assert_eq!(f.set(&[VR_U], &[1.0]), fmi2Error);
    // Reset goes back to instantiated with the initial state.
    assert_eq!(unsafe { fmi2Reset(f.c) }, fmi2OK);
    assert_eq!(f.state(), MachineState::Instantiated);
    // Unsupported functions: fmi2Error with a reason.
    f.clear();
    assert_eq!(unsafe { fmi2CancelStep(f.c) }, fmi2Error);
    assert!(f.logged("synchronous"));
    // NULL component: fmi2Error, no crash.
    assert_eq!(unsafe { fmi2DoStep(null_mut(), 0.0, 1.0, 0) }, fmi2Error);
    unsafe { fmi2FreeInstance(null_mut()) };
    // Every message was passed through "%s".
    assert!(f.lines().iter().all(|l| l.2 == "%s"));
}

#[test]
fn setting_respects_causality_and_variability() {
    let f = Fmu::new();
    // Instantiated: parameters and inputs settable, outputs never.
    assert_eq!(f.set(&[VR_K], &[0.5]), fmi2OK);
    assert_eq!(f.set(&[VR_X + 3], &[1.0]), fmi2Error);
    assert!(f.logged("variable \"x\" (Output, Continuous) cannot be set"));
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
        assert_eq!(f.set(&[VR_K], &[0.25]), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
    }
    // After initialization: fixed parameter refused (by name), tunable and input accepted.
    f.clear();
    assert_eq!(f.set(&[VR_K], &[3.0]), fmi2Error);
    assert!(f.logged("variable \"k\" (Parameter, Fixed) cannot be set in state StepComplete"));
    assert_eq!(f.set(&[VR_GAIN], &[4.0]), fmi2OK);
    assert_eq!(f.set(&[VR_U + 7], &[1.0]), fmi2OK);
    // A call with one forbidden variable changes nothing (checked before the first write).
    assert_eq!(f.set(&[VR_U + 8, VR_X], &[9.0, 9.0]), fmi2Error);
    assert_eq!(
        f.get(&[VR_U + 7, VR_U + 8, VR_K, VR_GAIN]).1,
        vec![1.0, 0.0, 0.25, 4.0]
    );
    // String parameter: settable before initialization only.
    let s = cstr("new label");
    let p = [s.as_ptr()];
    assert_eq!(
        unsafe { fmi2SetString(f.c, &VR_LABEL, 1, p.as_ptr()) },
        fmi2Error
    );
    assert!(f.logged("\"label\""));
    assert_eq!(f.state(), MachineState::StepComplete);
}

#[test]
fn bad_value_references_and_null_pointers() {
    let f = Fmu::ready();
    let mut v = [0.0f64; 2];
    // Out of range, per type.
    assert_eq!(f.get(&[VR_GAIN + 1]).0, fmi2Error);
    assert!(f.logged("value reference 2002 (argument 0) is not a Real variable (valid: 0..2002)"));
    let mut i = [0i32; 1];
    assert_eq!(
        unsafe { fmi2GetInteger(f.c, &1, 1, i.as_mut_ptr()) },
        fmi2Error
    );
    let mut b = [0 as fmi2Boolean; 1];
    assert_eq!(
        unsafe { fmi2GetBoolean(f.c, &2, 1, b.as_mut_ptr()) },
        fmi2Error
    );
    let mut s = [null::<c_char>(); 1];
    assert_eq!(
        unsafe { fmi2GetString(f.c, &1, 1, s.as_mut_ptr()) },
        fmi2Error
    );
    // NULL arrays: refused unless nvr == 0.
    assert_eq!(
        unsafe { fmi2GetReal(f.c, null(), 2, v.as_mut_ptr()) },
        fmi2Error
    );
    assert_eq!(
        unsafe { fmi2GetReal(f.c, [0u32, 1].as_ptr(), 2, null_mut()) },
        fmi2Error
    );
    assert_eq!(
        unsafe { fmi2SetReal(f.c, [VR_U].as_ptr(), 1, null()) },
        fmi2Error
    );
    assert_eq!(unsafe { fmi2GetReal(f.c, null(), 0, null_mut()) }, fmi2OK);
    assert_eq!(unsafe { fmi2SetReal(f.c, null(), 0, null()) }, fmi2OK);
    let nul = [null::<c_char>()];
    assert_eq!(
        unsafe { fmi2SetString(f.c, &VR_LABEL, 1, nul.as_ptr()) },
        fmi2Error
    );
    assert!(f.logged("value 0 is NULL"));
    // The valid types work, and none of this moved the state machine.
    assert_eq!(
        unsafe { fmi2GetInteger(f.c, &VR_STEPS, 1, i.as_mut_ptr()) },
        fmi2OK
    );
    assert_eq!(
        unsafe { fmi2GetBoolean(f.c, &VR_PANIC, 1, b.as_mut_ptr()) },
        fmi2OK
    );
    assert_eq!((i[0], b[0]), (0, fmi2False));
    assert_eq!(
        unsafe { fmi2GetString(f.c, &VR_LABEL, 1, s.as_mut_ptr()) },
        fmi2OK
    );
    assert_eq!(unsafe { CStr::from_ptr(s[0]) }.to_str().unwrap(), "hello");
    assert_eq!(f.state(), MachineState::StepComplete);
}

#[test]
fn consecutive_value_references_become_one_block_call() {
    let f = Fmu::ready();
    let unit = || unsafe { glue::instance::<TestUnit>(f.c) }.unwrap().unit();
    let calls = || {
        unit()
            .get_real_calls
            .load(std::sync::atomic::Ordering::Relaxed)
    };
    let c0 = calls();
    let x = f.x();
    assert_eq!(
        calls() - c0,
        1,
        "1000 consecutive VRs of one block: one call"
    );
    assert_eq!(x[999], 0.999);
    // Across a block boundary (x[999], u[0], u[1]): two calls. Reversed order: one per VR.
    let c0 = calls();
    assert_eq!(f.get(&[VR_X + 999, VR_U, VR_U + 1]).0, fmi2OK);
    assert_eq!(calls() - c0, 2);
    let rev: Vec<u32> = (0..N as u32).rev().collect();
    let c0 = calls();
    let (s, xr) = f.get(&rev);
    assert_eq!(s, fmi2OK);
    assert_eq!(calls() - c0, N);
    assert!(xr.iter().rev().eq(x.iter()));
    // A whole input block set at once, read back exactly.
    let vrs: Vec<u32> = (VR_U..VR_U + N as u32).collect();
    let u: Vec<f64> = (0..N).map(|i| (i as f64).sin()).collect();
    assert_eq!(f.set(&vrs, &u), fmi2OK);
    assert_eq!(f.get(&vrs).1, u);
}

#[test]
fn do_step_checks_time_and_step_size_and_integrates() {
    let f = Fmu::ready();
    let vrs: Vec<u32> = (VR_U..VR_U + N as u32).collect();
    assert_eq!(f.set(&vrs, &vec![1.0; N]), fmi2OK);
    f.clear();
    assert_eq!(f.step(0.5, 0.1), fmi2Error);
    assert!(f.logged("currentCommunicationPoint 0.5 differs from the unit time 0"));
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(f.step(0.0, h), fmi2Error, "h = {h}");
    }
    assert_eq!(f.state(), MachineState::StepComplete);
    // 10 steps of 0.1 with the master's time accumulated its own way (within 1e-9 relative).
    let mut t = 0.0;
    for _ in 0..10 {
        assert_eq!(f.step(t + 1e-13, 0.1), fmi2OK);
        t += 0.1;
    }
    // x_i(t) = x_i(0) e^{-kt} + gain/k (1 - e^{-kt}) u, k = 1, gain = 2, u = 1: the unit
    // integrates exactly, so only round-off (~10 steps * a few ulp) separates them.
    let x = f.x();
    let e = (-t).exp();
    for (i, xi) in x.iter().enumerate() {
        let exact = i as f64 * 1e-3 * e + 2.0 * (1.0 - e);
        assert!((xi - exact).abs() < 1e-13, "x[{i}] = {xi}, exact {exact}");
    }
    let mut steps = 0;
    assert_eq!(
        unsafe { fmi2GetInteger(f.c, &VR_STEPS, 1, &mut steps) },
        fmi2OK
    );
    assert_eq!(steps, 10);
    let mut last = 0.0;
    assert_eq!(
        unsafe { fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut last) },
        fmi2OK
    );
    assert!((last - t).abs() < 1e-12);
    let mut st = fmi2OK;
    assert_eq!(
        unsafe { fmi2GetStatus(f.c, fmi2DoStepStatus, &mut st) },
        fmi2Error
    );
}

#[test]
fn failed_step_then_restore_and_resume() {
    let f = Fmu::ready();
    assert_eq!(f.step(0.0, 0.1), fmi2OK);
    let saved = f.get_state();
    let x_before = f.x();
    assert_eq!(f.set_bool(VR_FAIL, true), fmi2OK);
    f.clear();
    assert_eq!(f.step(0.1, 0.1), fmi2Error);
    // The '%' in the unit's message is passed verbatim through "%s".
    assert!(f.logged("step 0.1 + 0.1 failed: asked to fail at t = 0.1 (100% on purpose)"));
    assert_eq!(f.state(), MachineState::Error);
    // Error state: getters give the values of the last good point; stepping is refused.
    assert_eq!(f.x(), x_before);
    assert_eq!(f.step(0.1, 0.1), fmi2Error);
    // Restoring a state taken at stepComplete resumes the simulation.
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, saved) }, fmi2OK);
    assert_eq!(f.state(), MachineState::StepComplete);
    assert_eq!(f.step(0.1, 0.1), fmi2OK);
    let mut s = saved;
    assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut s) }, fmi2OK);
    assert!(s.is_null());
    // Reset also leaves the error state.
    assert_eq!(f.set_bool(VR_FAIL, true), fmi2OK);
    assert_eq!(f.step(0.2, 0.1), fmi2Error);
    assert_eq!(unsafe { fmi2Reset(f.c) }, fmi2OK);
    assert_eq!(f.state(), MachineState::Instantiated);
}

#[test]
fn a_panic_in_the_unit_is_fatal_and_contained() {
    let f = Fmu::ready();
    assert_eq!(f.set_bool(VR_PANIC, true), fmi2OK);
    assert_eq!(f.step(0.0, 0.1), fmi2Fatal);
    assert!(f.lines().iter().any(|l| l.0 == fmi2Fatal.0
        && l.1 == "logStatusFatal"
        && l.3.contains("unit asked to panic at t = 0")));
    assert_eq!(f.state(), MachineState::Fatal);
    // Only fmi2FreeInstance (in Drop) is accepted now.
    assert_eq!(f.get(&[VR_X]).0, fmi2Error);
    assert_eq!(unsafe { fmi2Reset(f.c) }, fmi2Error);
    let mut s: fmi2FMUstate = null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut s) }, fmi2Error);
    assert!(f.logged("fmi2Reset: not allowed in state Fatal"));
}

#[test]
fn fmu_state_round_trip_is_bit_identical() {
    let f = Fmu::ready();
    let vrs: Vec<u32> = (VR_U..VR_U + N as u32).collect();
    let u: Vec<f64> = (0..N).map(|i| (i as f64 * 0.01).cos()).collect();
    assert_eq!(f.set(&vrs, &u), fmi2OK);
    let h = 0.037;
    for n in 0..3 {
        assert_eq!(f.step(n as f64 * h, h), fmi2OK);
    }
    let s = f.get_state();
    let run = |f: &Fmu| {
        for n in 3..8 {
            assert_eq!(f.step(n as f64 * h, h), fmi2OK);
        }
        f.x()
    };
    let a = run(&f);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, s) }, fmi2OK);
    let b = run(&f);
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
    // Overwriting an existing state in place, then restoring it.
    let mut s2 = s;
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut s2) }, fmi2OK);
    assert_eq!(s2, s);
    assert_eq!(f.step(8.0 * h, h), fmi2OK);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, s) }, fmi2OK);
    assert_eq!(f.x(), b);
    // Foreign pointers are rejected without being dereferenced.
    let mut junk = 0u64;
    let foreign = &mut junk as *mut u64 as fmi2FMUstate;
    f.clear();
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, foreign) }, fmi2Error);
    assert!(f.logged("is not a live FMU state of this instance"));
    let other = Fmu::ready();
    assert_eq!(unsafe { fmi2SetFMUstate(other.c, s) }, fmi2Error);
    let mut fp = foreign;
    assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut fp) }, fmi2Error);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, null_mut()) }, fmi2Error);
    // Freed states are no longer accepted; freeing NULL is a no-op.
    let mut s3 = s;
    assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut s3) }, fmi2OK);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, s) }, fmi2Error);
    assert_eq!(unsafe { fmi2FreeFMUstate(f.c, &mut s3) }, fmi2OK);
    assert_eq!(junk, 0);
}

#[test]
fn serialized_state_round_trip_and_rejections() {
    let a = Fmu::ready();
    let vrs: Vec<u32> = (VR_U..VR_U + N as u32).collect();
    assert_eq!(a.set(&vrs, &vec![0.5; N]), fmi2OK);
    assert_eq!(a.step(0.0, 0.2), fmi2OK);
    let s = a.get_state();
    let bytes = a.serialize(s);
    // Restored in ANOTHER instance: same outputs, bit for bit, after stepping on.
    let b = Fmu::ready();
    let (st, sb) = b.deserialize(&bytes);
    assert_eq!(st, fmi2OK);
    assert_eq!(unsafe { fmi2SetFMUstate(b.c, sb) }, fmi2OK);
    assert_eq!(b.state(), MachineState::StepComplete);
    for f in [&a, &b] {
        assert_eq!(f.step(0.2, 0.3), fmi2OK);
    }
    assert!(a
        .x()
        .iter()
        .zip(b.x())
        .all(|(p, q)| p.to_bits() == q.to_bits()));
    // Re-serializing the deserialized state gives the same bytes.
    assert_eq!(b.serialize(sb), bytes);
    // Too small a buffer.
    let mut small = vec![0u8; bytes.len() - 1];
    let st =
        unsafe { fmi2SerializeFMUstate(a.c, s, small.as_mut_ptr() as *mut c_char, small.len()) };
    assert_eq!(st, fmi2Error);
    // Truncated, corrupted, foreign model, foreign GUID: all rejected with a reason.
    let reject = |buf: &[u8], why: &str| {
        b.clear();
        let (st, p) = b.deserialize(buf);
        assert_eq!(st, fmi2Error, "{why}");
        assert!(p.is_null());
        assert!(b.logged(why), "{why}: {:?}", b.lines());
    };
    reject(&bytes[..bytes.len() / 2], "truncated");
    reject(&bytes[..5], "truncated");
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 0x10;
    reject(&bad, "checksum mismatch");
    let mut bad = bytes.clone();
    bad[0] = b'X';
    reject(&bad, "bad magic");
    let state = unsafe { glue::instance::<TestUnit>(a.c) }.unwrap().unit();
    let st = fmi2_shell::Unit::save_state(state);
    let foreign = fmi2_shell::state::encode("other_unit", &test_guid(), 3, &st).unwrap();
    reject(&foreign, "is of model \"other_unit\"");
    let foreign = fmi2_shell::state::encode(
        <TestUnit as fmi2_shell::Unit>::MODEL_IDENTIFIER,
        "{x}",
        3,
        &st,
    )
    .unwrap();
    reject(&foreign, "has GUID {x}");
    let (st, _) = b.deserialize(&[]);
    assert_eq!(st, fmi2Error);
}

#[test]
fn debug_logging_categories() {
    let f = Fmu::ready();
    let cat = |names: &[&str], on: bool| {
        let c: Vec<_> = names.iter().map(|n| cstr(n)).collect();
        let p: Vec<_> = c.iter().map(|c| c.as_ptr()).collect();
        unsafe { fmi2SetDebugLogging(f.c, on as fmi2Boolean, p.len(), p.as_ptr()) }
    };
    assert_eq!(cat(&["logEvents", "noSuchCategory"], true), fmi2Error);
    assert!(f.logged("unknown log category \"noSuchCategory\""));
    // Logging off: events dropped, errors still passed on.
    assert_eq!(
        unsafe { fmi2SetDebugLogging(f.c, fmi2False, 0, null()) },
        fmi2OK
    );
    f.clear();
    assert_eq!(f.step(0.0, 0.1), fmi2OK);
    assert_eq!(f.step(9.0, 0.1), fmi2Error);
    let l = f.lines();
    assert!(l.iter().all(|l| l.1 != "logEvents"));
    assert!(l.iter().any(|l| l.1 == "logStatusError"));
    // Only logEvents on: events passed.
    assert_eq!(cat(&["logEvents"], true), fmi2OK);
    f.clear();
    assert_eq!(f.step(0.1, 0.1), fmi2OK);
    assert!(f
        .lines()
        .iter()
        .any(|l| l.1 == "logEvents" && l.3.contains("stepped to")));
    // All on, then logEvents off again.
    assert_eq!(
        unsafe { fmi2SetDebugLogging(f.c, fmi2True, 0, null()) },
        fmi2OK
    );
    assert_eq!(cat(&["logEvents"], false), fmi2OK);
    f.clear();
    assert_eq!(f.step(0.2, 0.1), fmi2OK);
    assert!(f.lines().iter().all(|l| l.1 != "logEvents"));
}
