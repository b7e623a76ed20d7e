//! Bad scene input gets an error naming the file, the key and the value.

use hotbed::presets;
use hotbed::scene::Scene;

fn default_with(from: &str, to: &str) -> String {
    assert!(
        presets::DEFAULT.contains(from),
        "fixture: `{from}` not in the default scene"
    );
    presets::DEFAULT.replacen(from, to, 1)
}

fn err(text: &str) -> String {
    Scene::from_toml(text, "my_scene.toml")
        .expect_err("the scene must be rejected")
        .to_string()
}

#[test]
fn presets_parse_and_validate() {
    for name in [
        "default",
        "scene_a",
        "scene_b",
        "scene_b_d1_t900_f11.7",
        "scene_b_d3_t300",
    ] {
        let s = presets::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Round trip through TOML (what an FMU carries in its resources).
        let again = Scene::from_toml(&s.to_toml(), "round trip").expect("round trip");
        assert_eq!(again.to_toml(), s.to_toml());
    }
    let b = presets::load("scene_b_d2_t900_f17.55").unwrap();
    // Table 2(b): 17.55 kg/(m2 s) at 0.3901 kg/m3 is 44.99 m/s, printed as 45.0 (3 digits).
    approx::assert_abs_diff_eq!(b.gas.nozzles[0].velocity[2], 45.0, epsilon = 0.05);
    assert!(presets::load("scene_b_d4").is_err());
}

#[test]
fn wrong_key_is_named() {
    let e = err(&default_with("e_n = 0.97", "e_N = 0.97"));
    assert!(e.contains("my_scene.toml") && e.contains("e_N"), "{e}");
}

#[test]
fn wrong_unit_is_named() {
    let e = err(&default_with("diameter = \"3 mm\"", "diameter = \"3 kg\""));
    assert!(
        e.contains("my_scene.toml") && e.contains("3 kg") && e.contains("length"),
        "{e}"
    );
}

#[test]
fn negative_diameter_is_named() {
    let e = err(&default_with("diameter = \"3 mm\"", "diameter = \"-3 mm\""));
    assert!(
        e.contains("particles.diameter") && e.contains("-0.003"),
        "{e}"
    );
}

#[test]
fn grid_that_does_not_fit_the_box() {
    // 480 cells over 0.36 m are 0.75 mm, smaller than a 3 mm particle.
    let e = err(&default_with("cells = [9, 2, 48]", "cells = [9, 2, 480]"));
    assert!(e.contains("domain.cells[2]") && e.contains("480"), "{e}");
    let e = err(&default_with("cells = [9, 2, 48]", "cells = [9, 0, 48]"));
    assert!(e.contains("domain.cells[1]"), "{e}");
}

#[test]
fn nozzle_outside_its_face() {
    let e = err(&default_with(
        "span_a = [0.056, 0.070]",
        "span_a = [0.05, 0.13]",
    ));
    assert!(
        e.contains("gas.nozzles[0].span_a") && e.contains("0.13"),
        "{e}"
    );
}

#[test]
fn macro_step_must_be_a_multiple() {
    let e = err(&default_with(
        "macro_step = \"2.5e-5 s\"",
        "macro_step = \"3e-5 s\"",
    ));
    assert!(
        e.contains("coupling.macro_step") && e.contains("0.00003"),
        "{e}"
    );
}

#[test]
fn missing_file_is_named() {
    let e = Scene::load(std::path::Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/scene.toml"));
}
