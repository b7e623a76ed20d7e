//! The shell strict where FMI 2.0 says so: stopTime, absurd step sizes, absurd nvr. Each test
//! names the clause it checks.
mod common;

use common::*;
use fmi2_shell::ffi::*;
use fmi2_shell::{glue, MachineState};
use std::ptr::null;

fmi2_shell::export_fmi2!(TestUnit);

struct Fmu {
    c: fmi2Component,
    rec: Box<Recorder>,
    _cb: Box<fmi2CallbackFunctions>,
}

impl Fmu {
    /// Instantiated, set up at t = 0 with `stop` and initialized.
    fn ready(stop: Option<f64>) -> Fmu {
        let rec = Box::<Recorder>::default();
        let cb = Box::new(callbacks(&rec));
        let (name, guid) = (cstr("inst"), cstr(&test_guid()));
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                null(),
                &*cb,
                fmi2False,
                fmi2True,
            )
        };
        assert!(!c.is_null());
        unsafe {
            let (def, s) = (stop.is_some() as fmi2Boolean, stop.unwrap_or(0.0));
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, def, s), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        }
        Fmu { c, rec, _cb: cb }
    }
    fn logged(&self, needle: &str) -> bool {
        self.rec
            .lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.3.contains(needle))
    }
    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, fmi2True) }
    }
    fn state(&self) -> MachineState {
        unsafe { glue::instance::<TestUnit>(self.c) }
            .unwrap()
            .machine_state()
    }
    fn time(&self) -> f64 {
        let mut t = f64::NAN;
        let s = unsafe { fmi2GetRealStatus(self.c, fmi2LastSuccessfulTime, &mut t) };
        assert_eq!(s, fmi2OK);
        t
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// FMI 2.0 §4.2.3 / §2.1.6 (fmi2SetupExperiment stopTimeDefined: the slave is not asked past
/// stopTime): a step ending past it is fmi2Error with a logged reason, and changes nothing.
#[test]
fn fmi2_4_2_3_do_step_past_stop_time_is_an_error() {
    let f = Fmu::ready(Some(0.3));
    assert_eq!(f.step(0.0, 0.1), fmi2OK);
    assert_eq!(f.step(0.1, 0.1), fmi2OK);
    assert_eq!(f.step(0.2, 0.2), fmi2Error);
    assert!(f.logged("past the stopTime 3e-1"), "{:?}", f.rec.lines);
    assert_eq!(
        f.state(),
        MachineState::StepComplete,
        "a rejected call changes nothing"
    );
    assert!((f.time() - 0.2).abs() < 1e-15);
    // Ending at stopTime exactly (to round-off) is fine.
    assert_eq!(f.step(0.2, 0.1), fmi2OK);
    // Without a stopTime, no limit.
    let g = Fmu::ready(None);
    assert_eq!(g.step(0.0, 0.5), fmi2OK);
}

/// FMI 2.0 §4.2.3 (fmi2DoStep): a communication step needing more internal steps than
/// `MAX_INTERNAL_STEPS` (1e300 s, say) is refused at once with a logged reason.
#[test]
fn fmi2_4_2_3_huge_step_refused_at_once() {
    let f = Fmu::ready(None);
    let t0 = std::time::Instant::now();
    assert_eq!(f.step(0.0, 1e300), fmi2Error);
    assert_eq!(f.step(0.0, 2.0), fmi2Error, "2 s = 2e6 steps of 1 us");
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    assert!(f.logged("internal steps"), "{:?}", f.rec.lines);
    assert_eq!(f.state(), MachineState::StepComplete);
    assert_eq!(f.time(), 0.0);
    assert_eq!(
        f.step(0.0, 1.0),
        fmi2OK,
        "10^6 internal steps is the limit, allowed"
    );
}

/// FMI 2.0 §2.1.7 (fmi2Get*/fmi2Set*: `vr` and `value` are arrays of `nvr` elements): an nvr
/// larger than the number of variables of that type is refused before the arrays are read.
#[test]
fn fmi2_2_1_7_absurd_nvr_refused() {
    let f = Fmu::ready(None);
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut i = [0i32];
    let mut b = [0 as fmi2Boolean];
    let mut s: [fmi2String; 1] = [null()];
    let hello = cstr("x");
    let sv = [hello.as_ptr()];
    let huge = usize::MAX / 16;
    unsafe {
        assert_eq!(
            fmi2GetReal(f.c, vr.as_ptr(), huge, r.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(fmi2SetReal(f.c, vr.as_ptr(), huge, r.as_ptr()), fmi2Error);
        assert_eq!(
            fmi2GetInteger(f.c, vr.as_ptr(), huge, i.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(
            fmi2GetBoolean(f.c, vr.as_ptr(), huge, b.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(
            fmi2SetBoolean(f.c, vr.as_ptr(), huge, b.as_ptr()),
            fmi2Error
        );
        assert_eq!(
            fmi2GetString(f.c, vr.as_ptr(), huge, s.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(
            fmi2SetString(f.c, vr.as_ptr(), huge, sv.as_ptr()),
            fmi2Error
        );
        // One more than there are Integer variables (1): refused; exactly 1: fine.
        assert_eq!(
            fmi2GetInteger(f.c, vr.as_ptr(), 2, i.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(fmi2GetInteger(f.c, vr.as_ptr(), 1, i.as_mut_ptr()), fmi2OK);
    }
    assert!(f.logged("nvr = "), "{:?}", f.rec.lines);
    assert!(f.logged("larger than the number of Real variables"));
    assert_eq!(f.state(), MachineState::StepComplete);
}
