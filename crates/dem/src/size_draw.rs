//! The random draws a bed starts from: [`Rng`] (splitmix64, deterministic) and the diameters
//! of a scene's size distribution with their mean volume; shared by the lattice fill
//! ([`super::bed`]) and the deposition ([`super::deposit`]).

use hotbed_model::scene::Scene;

/// splitmix64: a tiny deterministic generator for the jitter and the size draw.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Diameters of `n` particles from the scene's size distribution (number fractions).
pub(crate) fn diameters(scene: &Scene, n: usize, rng: &mut Rng) -> Vec<f64> {
    let dist = &scene.particles.size_distribution;
    let total: f64 = dist.iter().map(|p| p[1]).sum();
    if dist.is_empty() || total <= 0.0 {
        return vec![scene.particles.diameter; n];
    }
    (0..n)
        .map(|_| {
            let mut u = rng.uniform() * total;
            for p in dist {
                if u < p[1] {
                    return p[0];
                }
                u -= p[1];
            }
            dist[dist.len() - 1][0]
        })
        .collect()
}

/// Mean particle volume of the scene's size distribution \[m3\].
pub(crate) fn mean_volume(scene: &Scene) -> f64 {
    let v = |d: f64| std::f64::consts::PI / 6.0 * d * d * d;
    let dist = &scene.particles.size_distribution;
    let total: f64 = dist.iter().map(|p| p[1]).sum();
    if dist.is_empty() || total <= 0.0 {
        v(scene.particles.diameter)
    } else {
        dist.iter().map(|p| p[1] * v(p[0])).sum::<f64>() / total
    }
}
