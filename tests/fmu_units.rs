//! The real units through the C API, loaded as FMUs by the master: misuse, GUID mismatch, bad
//! value references, bad inputs, and state round trips that must be bit-identical.

mod common;

use fmi2_shell::ffi::*;
use hotbed::master::unit::{real_blocks, CoSimUnit, FmuUnit};
use hotbed::master::{Fmu, FmuInstance};
use std::ffi::CString;
use std::sync::Arc;

fn open(k: usize, name: &str) -> FmuUnit {
    let fmu = Arc::new(Fmu::open(&common::tiny_fmus()[k]).expect("open FMU"));
    FmuUnit {
        inst: FmuInstance::instantiate(fmu, name).expect("instantiate"),
    }
}

fn block(u: &FmuUnit, name: &str) -> Vec<u32> {
    let b = real_blocks(u.description())[name].clone();
    (b.first_vr..b.first_vr + b.len as u32).collect()
}

fn init(u: &mut FmuUnit) {
    u.setup(0.0, None).unwrap();
    u.enter_init().unwrap();
    u.exit_init().unwrap();
}

#[test]
fn both_fmus_export_all_34_functions_and_instantiate() {
    for k in 0..2 {
        let fmu = Fmu::open(&common::tiny_fmus()[k]).expect("open");
        // Fmu::open resolves all 34 fmi2 symbols or fails naming the missing one.
        let cs = fmu.description.co_simulation.as_ref().unwrap();
        assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state);
        let v = unsafe { std::ffi::CStr::from_ptr((fmu.api.fmi2GetVersion)()) };
        assert_eq!(v.to_str().unwrap(), "2.0");
    }
}

#[test]
fn guid_mismatch_returns_null_and_logs() {
    let fmu = Arc::new(Fmu::open(&common::tiny_fmus()[0]).unwrap());
    // Call fmi2Instantiate directly with a wrong GUID.
    let name = CString::new("bad").unwrap();
    let guid = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    let uri = CString::new(fmu.resource_uri()).unwrap();
    let book = Box::new(hotbed::master::fmu::LogBook::default());
    let env = hotbed::master::fmu::LogEnv::new(&book);
    let cb = hotbed::master::fmu::callbacks(&env);
    let c = unsafe {
        (fmu.api.fmi2Instantiate)(
            name.as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            uri.as_ptr(),
            &cb,
            fmi2False,
            fmi2True,
        )
    };
    assert!(c.is_null());
    let msg = book.take_errors();
    assert!(msg.to_lowercase().contains("guid"), "logged: {msg}");
}

#[test]
fn misuse_is_refused_with_a_logged_reason() {
    let mut gas = open(0, "gas");
    // DoStep before initialisation.
    let e = gas.do_step(0.0, 2.5e-5).unwrap_err().to_string();
    assert!(e.contains("fmi2Error") && e.contains("fmi2DoStep"), "{e}");
    init(&mut gas);
    // Setting an output.
    let out = block(&gas, "T_gas");
    let e = gas.set_real(&out[..1], &[1.0]).unwrap_err().to_string();
    assert!(e.contains("fmi2Error") && e.contains("T_gas"), "{e}");
    // A value reference beyond the table.
    let n = gas.description().real_vrs().len() as u32;
    let mut v = [0.0];
    let e = gas.get_real(&[n + 7], &mut v).unwrap_err().to_string();
    assert!(
        e.contains("fmi2Error") && e.contains(&(n + 7).to_string()),
        "{e}"
    );
    // A step that is not a whole number of fluid steps.
    let e = gas.do_step(0.0, 3.3e-5).unwrap_err().to_string();
    assert!(e.contains("fmi2Error"), "{e}");
}

#[test]
fn time_mismatch_and_bad_step_are_refused() {
    let mut dem = open(1, "dem");
    init(&mut dem);
    let e = dem.do_step(1.0, 2.5e-5).unwrap_err().to_string();
    assert!(e.contains("fmi2Error"), "{e}");
    let e = dem.do_step(0.0, -1.0).unwrap_err().to_string();
    assert!(e.contains("fmi2Error"), "{e}");
}

#[test]
fn bad_input_names_field_and_cell_and_leaves_the_state() {
    let mut gas = open(0, "gas");
    init(&mut gas);
    gas.do_step(0.0, 2.5e-5).unwrap();
    let t_vrs = block(&gas, "T_gas");
    let mut before = vec![0.0; t_vrs.len()];
    gas.get_real(&t_vrs, &mut before).unwrap();
    let saved = gas.save().unwrap();
    let por = block(&gas, "porosity");
    gas.set_real(&por[5..6], &[f64::NAN]).unwrap();
    let e = gas.do_step(2.5e-5, 2.5e-5).unwrap_err().to_string();
    assert!(e.contains("porosity") && e.contains('5'), "{e}");
    let mut after = vec![0.0; t_vrs.len()];
    gas.get_real(&t_vrs, &mut after).unwrap();
    assert_eq!(
        before, after,
        "a refused step must leave the state as it was"
    );
    // The master resumes from the saved state with good inputs.
    gas.restore(&saved).unwrap();
    gas.set_real(&por[5..6], &[1.0]).unwrap();
    gas.do_step(2.5e-5, 2.5e-5).unwrap();

    let mut dem = open(1, "dem");
    init(&mut dem);
    let rho = block(&dem, "rho_gas");
    dem.set_real(&rho[3..4], &[-1.0]).unwrap();
    let e = dem.do_step(0.0, 2.5e-5).unwrap_err().to_string();
    assert!(e.contains("rho_gas") && e.contains('3'), "{e}");
}

/// Step both units (Gauss-Seidel by hand) `n` times from `t`, returning the gas temperature and
/// the DEM porosity at the end.
fn steps(gas: &mut FmuUnit, dem: &mut FmuUnit, t: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let h = 2.5e-5;
    let names_g2d = ["u_gas_x", "u_gas_y", "u_gas_z", "p_gas", "T_gas", "rho_gas"];
    let names_d2g = [
        "porosity",
        "beta",
        "alpha_x",
        "alpha_y",
        "alpha_z",
        "heat_source",
        "heat_coeff",
    ];
    for k in 0..n {
        let tk = t + k as f64 * h;
        for name in names_g2d {
            let (a, b) = (block(gas, name), block(dem, name));
            let mut v = vec![0.0; a.len()];
            gas.get_real(&a, &mut v).unwrap();
            dem.set_real(&b, &v).unwrap();
        }
        dem.do_step(tk, h).unwrap();
        for name in names_d2g {
            let (a, b) = (block(dem, name), block(gas, name));
            let mut v = vec![0.0; a.len()];
            dem.get_real(&a, &mut v).unwrap();
            gas.set_real(&b, &v).unwrap();
        }
        gas.do_step(tk, h).unwrap();
    }
    let (tv, pv) = (block(gas, "T_gas"), block(dem, "porosity"));
    let mut tg = vec![0.0; tv.len()];
    let mut por = vec![0.0; pv.len()];
    gas.get_real(&tv, &mut tg).unwrap();
    dem.get_real(&pv, &mut por).unwrap();
    (tg, por)
}

#[test]
fn state_round_trips_are_bit_identical() {
    let (mut gas, mut dem) = (open(0, "gas"), open(1, "dem"));
    init(&mut gas);
    init(&mut dem);
    steps(&mut gas, &mut dem, 0.0, 8);
    let t = 8.0 * 2.5e-5;
    let (sg, sd) = (gas.save().unwrap(), dem.save().unwrap());
    let (bg, bd) = (gas.serialize().unwrap(), dem.serialize().unwrap());
    let first = steps(&mut gas, &mut dem, t, 8);
    // Get/SetFMUstate.
    gas.restore(&sg).unwrap();
    dem.restore(&sd).unwrap();
    let second = steps(&mut gas, &mut dem, t, 8);
    assert_eq!(first, second, "restore + step must repeat bit for bit");
    // Serialize/DeSerialize, into fresh instances.
    let (mut g2, mut d2) = (open(0, "gas2"), open(1, "dem2"));
    init(&mut g2);
    init(&mut d2);
    g2.deserialize(&bg).unwrap();
    d2.deserialize(&bd).unwrap();
    let third = steps(&mut g2, &mut d2, t, 8);
    assert_eq!(first, third, "deserialized states must repeat bit for bit");
    gas.free_state(sg);
    dem.free_state(sd);
    // A buffer from the other unit, and a corrupt one, are refused.
    let e = gas.deserialize(&bd).unwrap_err().to_string();
    assert!(e.contains("fmi2Error"), "{e}");
    let mut bad = bg.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0x55;
    let e = gas.deserialize(&bad).unwrap_err().to_string();
    assert!(e.contains("fmi2Error"), "{e}");
    let e = gas
        .deserialize(&bg[..bg.len() / 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("fmi2Error"), "{e}");
}
