//! Scenes that ship with hotbed: the embedded default (a small Scene B), Scene A (seed
//! Section 4) and the Scene B family of seed Section 5 / Table 2.

use crate::scene::{Scene, SceneError};

/// The embedded default scene (TOML).
pub const DEFAULT: &str = include_str!("../scenes/default.toml");
/// Scene A, the packed bed heated by hot water.
pub const SCENE_A: &str = include_str!("../scenes/scene_a.toml");

/// Names accepted by [`preset`].
pub const NAMES: [&str; 3] = [
    "default",
    "scene_a",
    "scene_b[_d<1|2|3>][_t<300|500|700|900>][_f<17.55|11.7>][_h<fill m>][_seed<N>]",
];

/// Scene B of the seed for particle size `d_mm` (1, 2 or 3), injection temperature `t_inj`
/// (300, 500, 700 or 900 K) and nozzle mass flux (17.55 or 11.7 kg/(m2 s)), from Table 2.
/// The filled bed height is not printed in the seed: 0.3 m is used (stated in the summary).
pub fn scene_b(d_mm: u32, t_inj: u32, flux: f64) -> Result<Scene, String> {
    scene_b_fill(d_mm, t_inj, flux, SCENE_B_FILL)
}

/// The Scene B presets' filled bed height \[m\] (an assumption: the seed does not print it).
pub const SCENE_B_FILL: f64 = 0.3;

/// [`scene_b`] filled to `fill` m instead of [`SCENE_B_FILL`] (the fill-height sensitivity); its
/// name ends in `_h<fill>` (`scene_b_d2_t900_f17.55_h0.2`).
pub fn scene_b_fill(d_mm: u32, t_inj: u32, flux: f64, fill: f64) -> Result<Scene, String> {
    scene_b_bed(d_mm, t_inj, flux, fill, SCENE_B_SEED)
}

/// The Scene B presets' bed: the fill's lattice jitter drawn with this seed.
pub const SCENE_B_SEED: u64 = 1;

/// [`scene_b_fill`] on another realisation of the same bed: the fill's lattice jitter drawn with
/// `seed` instead of [`SCENE_B_SEED`] (the same spheres, fill, settling and preparation). Its name
/// ends in `_seed<seed>` (`scene_b_d3_t700_f17.55_seed2`, `..._h0.2_seed2`); the preset with
/// the other beds gives the run-to-run scatter of a bed realisation.
pub fn scene_b_bed(
    d_mm: u32,
    t_inj: u32,
    flux: f64,
    fill: f64,
    seed: u64,
) -> Result<Scene, String> {
    if !(fill > 0.0 && fill <= 0.45) {
        return Err(format!(
            "scene B: fill height {fill} m must lie in (0, 0.45] m (the column is 0.6 m tall \
             and the bed expands)"
        ));
    }
    // The presets keep their names and text; a variant says its height in both.
    let (mut suffix, mut filled) = if fill == SCENE_B_FILL {
        (String::new(), String::new())
    } else {
        (format!("_h{fill}"), format!(", filled to {fill} m"))
    };
    if seed != SCENE_B_SEED {
        suffix += &format!("_seed{seed}");
        filled += &format!(", bed jitter seed {seed}");
    }
    // Table 2(c): u_bg, k_n, k_t, depth, grid.
    let (u_bg, k_n, k_t, depth, nx) = match d_mm {
        1 => (0.6, 7000.0, 2248.9, 0.010, 30),
        2 => (1.1, 10000.0, 3212.7, 0.015, 30),
        3 => (1.45, 19000.0, 6104.1, 0.018, 15),
        _ => {
            return Err(format!(
                "scene B: particle size {d_mm} mm is not in Table 2 (1, 2 or 3)"
            ))
        }
    };
    // Table 2(b): the densities follow from the gas law at 1 atm; u = flux / rho.
    let rho = match t_inj {
        300 => 1.1700,
        500 => 0.7020,
        700 => 0.5014,
        900 => 0.3901,
        _ => {
            return Err(format!(
                "scene B: injection temperature {t_inj} K is not in Table 2"
            ))
        }
    };
    if !((flux - 17.55).abs() < 1e-9 || (flux - 11.7).abs() < 1e-9) {
        return Err(format!(
            "scene B: mass flux {flux} kg/(m2 s) is not in Table 2 (17.55 or 11.7)"
        ));
    }
    let u_inj = flux / rho;
    let text = format!(
        r#"
name = "scene_b_d{d_mm}_t{t_inj}_f{flux}{suffix}"
description = "seed Scene B: {d_mm} mm glass, {t_inj} K injection at {flux} kg/(m2 s){filled}"
[time]
t_end = 0.6
dt_fluid = 2.5e-5
dem_substeps = 10
[domain]
lx = 0.21
ly = {depth}
lz = 0.6
cells = [{nx}, 2, 80]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010.0
molar_mass = 0.02896
pressure = 101325.0
temperature = 300.0
initial_velocity = [0.0, 0.0, {u_bg}]
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "no_slip" }}
y_max = {{ kind = "no_slip" }}
z_min = {{ kind = "inflow", velocity = [0.0, 0.0, {u_bg}], temperature = 300.0 }}
z_max = {{ kind = "pressure_outlet", pressure = 101325.0 }}
[[gas.nozzles]]
face = "z_min"
span_a = [0.098, 0.112]
span_b = [0.0, {depth}]
velocity = [0.0, 0.0, {u_inj}]
temperature = {t_inj}.0
switch_time = 0.18
velocity_after = [0.0, 0.0, {u_bg}]
temperature_after = 300.0
[particles]
diameter = {d}
density = 2526.0
cp = 840.0
temperature = 300.0
e_n = 0.97
beta_0 = 0.33
friction = 0.1
k_n = {k_n}
k_t = {k_t}
bed = {{ kind = "fill", height = {fill}, seed = {seed} }}
[coupling]
scheme = "gauss_seidel_dem_first"
[preparation]
fluidize = true
dt_fluid = 1e-4
[output]
dir = "out/scene_b_d{d_mm}_t{t_inj}{suffix}"
vtk_interval = 0.05
series_interval = 0.0025
snapshot_times = [0.1, 0.2, 0.3, 0.4, 0.5]
"#,
        d = d_mm as f64 * 1e-3
    );
    Scene::from_toml(&text, "scene B preset").map_err(|e| e.to_string())
}

/// A preset by name: `default`, `scene_a`, `scene_b_d2_t700_f17.55` (parts optional:
/// d2, t700 and f17.55 are the defaults).
pub fn preset(name: &str) -> Option<Result<Scene, SceneError>> {
    match name {
        "default" => Some(Scene::from_toml(DEFAULT, "scenes/default.toml (embedded)")),
        "scene_a" => Some(Scene::from_toml(SCENE_A, "scenes/scene_a.toml (embedded)")),
        n if n.starts_with("scene_b") => {
            let (mut d, mut t, mut f, mut h, mut seed) =
                (2u32, 700u32, 17.55f64, SCENE_B_FILL, SCENE_B_SEED);
            for part in n["scene_b".len()..].split('_').filter(|p| !p.is_empty()) {
                let bad = || SceneError::Invalid {
                    file: "(preset)".into(),
                    key: "name".into(),
                    value: n.to_string(),
                    why: format!(
                        "cannot read `{part}`: use d1|d2|d3, t300|t500|t700|t900, f17.55|f11.7, \
                         h<fill height in m>, seed<bed jitter seed>"
                    ),
                };
                // Split after the first character, not the first byte: a name may hold any
                // Unicode (`scene_bé`) and must be refused, not panic.
                if let Some(v) = part.strip_prefix("seed") {
                    match v.parse() {
                        Ok(x) => seed = x,
                        Err(_) => return Some(Err(bad())),
                    }
                    continue;
                }
                let Some(k) = part.chars().next() else {
                    continue;
                };
                let v = &part[k.len_utf8()..];
                let parsed = match k {
                    'd' => v.parse().map(|x| d = x).is_ok(),
                    't' => v.parse().map(|x| t = x).is_ok(),
                    'f' => v.parse::<f64>().map(|x| f = x).is_ok(),
                    'h' => v.parse::<f64>().map(|x| h = x).is_ok(),
                    _ => false,
                };
                if !parsed {
                    return Some(Err(bad()));
                }
            }
            Some(
                scene_b_bed(d, t, f, h, seed).map_err(|why| SceneError::Invalid {
                    file: "(preset)".into(),
                    key: "name".into(),
                    value: n.to_string(),
                    why,
                }),
            )
        }
        _ => None,
    }
}

/// Load a scene from a preset name or a TOML file path.
pub fn load(name_or_path: &str) -> Result<Scene, SceneError> {
    if let Some(s) = preset(name_or_path) {
        return s;
    }
    Scene::load(std::path::Path::new(name_or_path))
}
