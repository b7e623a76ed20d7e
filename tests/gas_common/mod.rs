//! Scene building for the gas tests.
#![allow(dead_code)]

use hotbed::scene::Scene;

/// A scene from its `[time]`, `[domain]` and `[gas]` sections; the particle section is a
/// placeholder (the gas tests prescribe the coupling fields directly).
pub fn scene(sections: &str) -> Scene {
    let text = format!(
        "name = \"gas-test\"\n{sections}\n[particles]\ndiameter = 0.002\ndensity = 2500\ncp = 840\ntemperature = 300\ne_n = 0.9\nbeta_0 = 0.33\nk_n = 1000\n[particles.bed]\nkind = \"fill\"\nheight = 0.001\n"
    );
    Scene::from_toml(&text, "test").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Ergun beta \[kg/(m3 s)\] for porosity `eps`, interstitial slip `u`, MODEL.md section 2.
pub fn ergun_beta(eps: f64, mu: f64, rho: f64, d: f64, u: f64) -> f64 {
    150.0 * (1.0 - eps).powi(2) * mu / (eps * d * d) + 1.75 * (1.0 - eps) * rho * u.abs() / d
}
