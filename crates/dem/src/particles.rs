//! The particles as a struct of arrays.
//!
//! Particles are kept spatially sorted (re-sorted at neighbour-list rebuilds, see
//! [`crate::neighbour`]); `id` is each particle's permanent number, used in outputs, error
//! messages and as the key of the tangential contact history.

use super::vec3::V3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Permanent particle number (0..N).
    pub id: Vec<u32>,
    /// Centre position \[m\].
    pub x: Vec<V3>,
    /// Velocity \[m/s\].
    pub v: Vec<V3>,
    /// Angular velocity \[rad/s\].
    pub w: Vec<V3>,
    /// Temperature T_a \[K\].
    pub temperature: Vec<f64>,
    /// Diameter d \[m\].
    pub diameter: Vec<f64>,
    /// Density rho_p \[kg/m3\].
    pub density: Vec<f64>,
    /// Fixed particles never move and have no contact forces between each other.
    pub fixed: Vec<bool>,
    /// Cached: mass m = rho_p pi d^3/6 \[kg\].
    pub mass: Vec<f64>,
    /// Cached: 1/m, 0 for fixed particles \[1/kg\].
    pub inv_mass: Vec<f64>,
    /// Cached: 1/I with I = m d^2/10 (solid sphere), 0 for fixed particles \[1/(kg m2)\].
    pub inv_inertia: Vec<f64>,
    /// Total force of the last force evaluation \[N\] (velocity Verlet needs it across steps).
    pub force: Vec<V3>,
    /// Total torque of the last force evaluation \[N m\].
    pub torque: Vec<V3>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle at rest; the cached quantities are filled in.
    pub fn push(&mut self, x: V3, diameter: f64, density: f64, temperature: f64, fixed: bool) {
        let id = self.len() as u32;
        self.id.push(id);
        self.x.push(x);
        self.v.push([0.0; 3]);
        self.w.push([0.0; 3]);
        self.temperature.push(temperature);
        self.diameter.push(diameter);
        self.density.push(density);
        self.fixed.push(fixed);
        self.mass.push(0.0);
        self.inv_mass.push(0.0);
        self.inv_inertia.push(0.0);
        self.force.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.refresh(self.len() - 1);
    }

    /// Recompute the cached mass and inertia of particle `i`.
    pub fn refresh(&mut self, i: usize) {
        let d = self.diameter[i];
        let m = self.density[i] * PI / 6.0 * d * d * d;
        self.mass[i] = m;
        let fixed = self.fixed[i];
        self.inv_mass[i] = if fixed { 0.0 } else { 1.0 / m };
        self.inv_inertia[i] = if fixed { 0.0 } else { 10.0 / (m * d * d) };
    }

    /// Recompute all cached quantities (after loading or editing).
    pub fn refresh_all(&mut self) {
        for i in 0..self.len() {
            self.refresh(i);
        }
    }

    /// Particle volume V_a \[m3\].
    #[inline]
    pub fn volume(&self, i: usize) -> f64 {
        let d = self.diameter[i];
        PI / 6.0 * d * d * d
    }

    /// Reorder every array: new particle `k` is old particle `perm[k]`.
    pub fn permute(&mut self, perm: &[u32]) {
        fn p<T: Copy>(a: &mut Vec<T>, perm: &[u32]) {
            let b: Vec<T> = perm.iter().map(|&k| a[k as usize]).collect();
            *a = b;
        }
        p(&mut self.id, perm);
        p(&mut self.x, perm);
        p(&mut self.v, perm);
        p(&mut self.w, perm);
        p(&mut self.temperature, perm);
        p(&mut self.diameter, perm);
        p(&mut self.density, perm);
        p(&mut self.fixed, perm);
        p(&mut self.mass, perm);
        p(&mut self.inv_mass, perm);
        p(&mut self.inv_inertia, perm);
        p(&mut self.force, perm);
        p(&mut self.torque, perm);
    }

    /// Particles `r` (every array, the cached quantities too).
    pub fn slice(&self, r: std::ops::Range<usize>) -> Particles {
        Particles {
            id: self.id[r.clone()].to_vec(),
            x: self.x[r.clone()].to_vec(),
            v: self.v[r.clone()].to_vec(),
            w: self.w[r.clone()].to_vec(),
            temperature: self.temperature[r.clone()].to_vec(),
            diameter: self.diameter[r.clone()].to_vec(),
            density: self.density[r.clone()].to_vec(),
            fixed: self.fixed[r.clone()].to_vec(),
            mass: self.mass[r.clone()].to_vec(),
            inv_mass: self.inv_mass[r.clone()].to_vec(),
            inv_inertia: self.inv_inertia[r.clone()].to_vec(),
            force: self.force[r.clone()].to_vec(),
            torque: self.torque[r].to_vec(),
        }
    }

    /// Append `other`'s particles (every array) after these.
    pub fn append(&mut self, other: Particles) {
        self.id.extend(other.id);
        self.x.extend(other.x);
        self.v.extend(other.v);
        self.w.extend(other.w);
        self.temperature.extend(other.temperature);
        self.diameter.extend(other.diameter);
        self.density.extend(other.density);
        self.fixed.extend(other.fixed);
        self.mass.extend(other.mass);
        self.inv_mass.extend(other.inv_mass);
        self.inv_inertia.extend(other.inv_inertia);
        self.force.extend(other.force);
        self.torque.extend(other.torque);
    }

    /// Bytes held by the arrays (capacities).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.id.capacity() * 4
            + (self.x.capacity()
                + self.v.capacity()
                + self.w.capacity()
                + self.force.capacity()
                + self.torque.capacity())
                * size_of::<V3>()
            + (self.temperature.capacity()
                + self.diameter.capacity()
                + self.density.capacity()
                + self.mass.capacity()
                + self.inv_mass.capacity()
                + self.inv_inertia.capacity())
                * 8
            + self.fixed.capacity()
    }

    /// Translational + rotational kinetic energy \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                let m = self.mass[i];
                let d = self.diameter[i];
                let inertia = m * d * d / 10.0;
                0.5 * m * super::vec3::norm2(self.v[i])
                    + 0.5 * inertia * super::vec3::norm2(self.w[i])
            })
            .sum()
    }
}
