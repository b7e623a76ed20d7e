//! Values the master makes up itself (linear extrapolation, relaxation, IQN-ILS updates) stay
//! within the declared `min`/`max` of the input they are sent to. On the tiny scene each of
//! these runs was refused by the gas at once before the bound was kept (extrapolation sent a
//! porosity of 1.22 at t = 0; IQN-ILS at h = 2 dt a beta of -32.9 at t = 3.1 ms).

mod common;

use hotbed::run::{run_scene, RunOptions};

fn run(scheme: &str, extrapolate: bool, relaxation: Option<&str>, m: f64) -> Result<(), String> {
    let mut s = common::tiny();
    s.coupling.extrapolate = extrapolate;
    if let Some(r) = relaxation {
        s.coupling.relaxation = r.into();
        s.coupling.tolerance = 1e-5;
    }
    let o = RunOptions {
        scheme: Some(scheme.into()),
        macro_step: Some(m * s.time.dt_fluid),
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-bounds-{scheme}-{}", std::process::id())),
        ),
        ..Default::default()
    };
    let r = run_scene(&s, &o).map_err(|e| e.to_string())?;
    // Whatever was sent, what came back is physical.
    let f = r.last.ok_or("no frame")?;
    assert!(f.porosity.iter().all(|e| *e > 0.0 && *e <= 1.0));
    Ok(())
}

#[test]
fn extrapolated_inputs_stay_within_their_declared_range() {
    for scheme in ["jacobi", "gauss_seidel_gas_first", "gauss_seidel_dem_first"] {
        run(scheme, true, None, 1.0).unwrap_or_else(|e| panic!("{scheme}: {e}"));
    }
}

#[test]
fn quasi_newton_inputs_stay_within_their_declared_range() {
    for m in [1.0, 2.0] {
        run("iterative", false, Some("iqn_ils"), m).unwrap_or_else(|e| panic!("h = {m} dt: {e}"));
    }
}

#[test]
fn links_carry_the_declared_bounds_of_their_inputs() {
    let s = common::tiny();
    let dir = std::env::temp_dir().join(format!("hotbed-bounds-links-{}", std::process::id()));
    let units = hotbed::run::make_units(&s, &dir, true).unwrap();
    let c = hotbed::master::Connections::by_name(&units).unwrap();
    let porosity = c.links.iter().find(|l| l.to_name == "porosity").unwrap();
    assert!(!porosity.bounds.is_empty());
    let mut v = vec![1.05; porosity.bounds.len()];
    v[0] = -0.1;
    porosity.keep_in_bounds(&mut v);
    let (lo, hi) = porosity.bounds[0];
    assert!(v.iter().all(|x| *x <= 1.0), "{v:?}");
    assert!(v[0] >= lo && hi <= 1.0, "({lo}, {hi}) {}", v[0]);
    let beta = c.links.iter().find(|l| l.to_name == "beta").unwrap();
    assert!(beta.bounds.iter().all(|(lo, _)| *lo == 0.0));
}

/// The first macro step has no previous exchange to extrapolate from: with extrapolation it
/// sends the values themselves (it sent 2 v - 0 before, a porosity of 1.22 clamped to 1), so
/// one step of Jacobi with and without extrapolation is the same run, bit for bit.
#[test]
fn the_first_step_is_not_extrapolated_from_nothing() {
    let one_step = |extrapolate: bool| {
        let mut s = common::tiny();
        s.coupling.extrapolate = extrapolate;
        let o = RunOptions {
            scheme: Some("jacobi".into()),
            t_end: Some(s.time.dt_fluid),
            macro_step: Some(s.time.dt_fluid),
            in_process: true,
            quiet: true,
            no_output: true,
            no_checkpoints: true,
            out_dir: Some(std::env::temp_dir().join(format!(
                "hotbed-bounds-first-{extrapolate}-{}",
                std::process::id()
            ))),
            ..Default::default()
        };
        run_scene(&s, &o).unwrap().last.unwrap()
    };
    let (a, b) = (one_step(false), one_step(true));
    assert_eq!(a.porosity, b.porosity);
    assert_eq!(a.t_gas, b.t_gas);
}
