//! A random packing built by sequential deposition ("drop and roll", Visscher & Bolsterli,
//! Nature 239 (1972) 504; Jodrey & Tory 1979), the fast start of a `fill` bed with
//! `packing = "deposition"`.
//!
//! Spheres are placed one at a time. Each starts above the bed at a random (x, y), falls
//! vertically until it touches a sphere or the floor, then rolls quasi-statically and without
//! friction under gravity: on one sphere along the great circle of steepest descent, in the
//! groove of two supports (spheres or walls) along their circle of contact, until the supports
//! can carry its weight with non-negative contact forces (three supports, two at the bottom of
//! their groove, or the floor) or it rolls off one (a support's force would turn negative) and
//! goes on. Every motion is along a line or a circle, so each event (touching a new sphere or
//! wall, a support letting go, the bottom of a groove) is a root of `K + A cos t + B sin t`:
//! exact, with no time step. A placed sphere never moves again. Where a groove support's force
//! only touches zero (rolling on alone, the sphere would at once press into it again), the
//! sphere keeps to the groove; without that rule about 0.5 % of the spheres would stop there,
//! not at rest.
//!
//! The result is a random loose packing (solid fraction 0.585 away from the walls, the
//! literature's 0.582) of spheres at rest touching their supports with zero overlap, built in
//! about 10 us per sphere. It is a frictionless packing: under the DEM's gravity, with friction
//! 0.1, it still compacts by about 6 % of its height (3 mm preset: top 0.335 -> 0.316 m, the
//! kinetic energy under the settling threshold after ~0.13 s of bed time), so settling it costs
//! about what dropping the lattice does, and the bed it gives stays looser than the lattice's
//! once fluidised (see README, *How a `fill` bed starts*).

use super::particles::Particles;
use super::size_draw::{diameters, Rng};
use super::vec3::{add, cross, dot, norm, scale, sub, V3};
use super::DemError;
use hotbed_model::scene::Scene;
use std::f64::consts::TAU;

const UP: V3 = [0.0, 0.0, 1.0];

/// What a sphere being placed rests on.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Support {
    /// A placed sphere (its index).
    Sphere(usize),
    /// A box face: 0 floor, 1 x_min, 2 x_max, 3 y_min, 4 y_max.
    Plane(usize),
}

/// A circle P(t) = o + rho (cos t u + sin t v), t >= 0 descending at t = 0.
struct Circle {
    o: V3,
    rho: f64,
    u: V3,
    v: V3,
}

impl Circle {
    fn at(&self, t: f64) -> V3 {
        add(
            self.o,
            add(
                scale(self.u, self.rho * t.cos()),
                scale(self.v, self.rho * t.sin()),
            ),
        )
    }
    /// (K, A, B) of dot(w, P(t)) + k0 = (dot(w, o) + k0) + A cos t + B sin t.
    fn affine(&self, w: V3, k0: f64) -> [f64; 3] {
        [
            dot(w, self.o) + k0,
            self.rho * dot(w, self.u),
            self.rho * dot(w, self.v),
        ]
    }
}

/// The smallest t in [0, t_max] where K + A cos t + B sin t falls through zero (None: none).
fn first_fall(kab: [f64; 3], t_max: f64) -> Option<f64> {
    let [k, a, b] = kab;
    let r0 = a.hypot(b);
    if r0 <= 1e-300 || k.abs() > r0 {
        return None;
    }
    // f = K + r0 cos(t - alpha) falls through zero where sin(t - alpha) > 0.
    let alpha = b.atan2(a);
    let mut t = alpha + (-k / r0).acos();
    t = t.rem_euclid(TAU);
    // A root within rounding of the start: the motion heads into it now.
    if t > TAU - 1e-9 {
        t = 0.0;
    }
    (t <= t_max).then_some(t)
}

/// The placed spheres in cells of side 2 r_max (a sphere touching a point's sphere has its
/// centre within 2 r_max of that point).
struct Placed {
    x: Vec<V3>,
    r: Vec<f64>,
    cell: f64,
    n: [usize; 3],
    head: Vec<u32>,
    next: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl Placed {
    fn new(size: V3, r_max: f64) -> Self {
        let cell = 2.0 * r_max;
        let n: [usize; 3] = std::array::from_fn(|a| ((size[a] / cell).ceil() as usize).max(1));
        Placed {
            x: Vec::new(),
            r: Vec::new(),
            cell,
            n,
            head: vec![NONE; n[0] * n[1] * n[2]],
            next: Vec::new(),
        }
    }
    fn coord(&self, a: usize, x: f64) -> usize {
        ((x / self.cell).floor().max(0.0) as usize).min(self.n[a] - 1)
    }
    fn insert(&mut self, x: V3, r: f64) {
        let c = self.coord(0, x[0])
            + self.n[0] * (self.coord(1, x[1]) + self.n[1] * self.coord(2, x[2]));
        self.next.push(self.head[c]);
        self.head[c] = self.x.len() as u32;
        self.x.push(x);
        self.r.push(r);
    }
    /// Every placed sphere with a centre in the cells that overlap [lo, hi].
    fn for_each_in(&self, lo: V3, hi: V3, mut f: impl FnMut(usize)) {
        let a: [usize; 3] = std::array::from_fn(|k| self.coord(k, lo[k]));
        let b: [usize; 3] = std::array::from_fn(|k| self.coord(k, hi[k]));
        for kz in a[2]..=b[2] {
            for ky in a[1]..=b[1] {
                for kx in a[0]..=b[0] {
                    let mut i = self.head[kx + self.n[0] * (ky + self.n[1] * kz)];
                    while i != NONE {
                        f(i as usize);
                        i = self.next[i as usize];
                    }
                }
            }
        }
    }
}

/// Where a sphere of radius `r` dropped at `p` first touches, straight down: the height of its
/// centre then and what it touches (the floor, or a sphere).
fn drop(placed: &Placed, p: V3, r: f64, r_max: f64) -> (f64, Support) {
    let mut best = (r, Support::Plane(0));
    if placed.x.is_empty() {
        return best;
    }
    let reach = r + r_max;
    let top = placed.coord(2, p[2]);
    // Layers from the top down; a layer's spheres lie below its upper face, so once that
    // face plus the longest contact distance is under the best contact, no lower one wins.
    for kz in (0..=top).rev() {
        let face = (kz + 1) as f64 * placed.cell;
        if face + reach <= best.0 {
            break;
        }
        let zc = (kz as f64 + 0.5) * placed.cell;
        placed.for_each_in(
            [p[0] - reach, p[1] - reach, zc],
            [p[0] + reach, p[1] + reach, zc],
            |k| {
                let c = placed.x[k];
                // Level or above: the fall moves away from it (the support just rolled off).
                if c[2] >= p[2] - 1e-9 * r {
                    return;
                }
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let s = r + placed.r[k];
                let h2 = dx * dx + dy * dy;
                if h2 < s * s {
                    let z = c[2] + (s * s - h2).sqrt();
                    if z > best.0 && z <= p[2] + 1e-12 {
                        best = (z, Support::Sphere(k));
                    }
                }
            },
        );
    }
    best
}

/// The box faces as planes dot(n, P) >= s for a centre of a sphere of radius `r`.
fn plane(size: V3, r: f64, k: usize) -> (V3, f64) {
    match k {
        0 => ([0.0, 0.0, 1.0], r),
        1 => ([1.0, 0.0, 0.0], r),
        2 => ([-1.0, 0.0, 0.0], r - size[0]),
        3 => ([0.0, 1.0, 0.0], r),
        _ => ([0.0, -1.0, 0.0], r - size[1]),
    }
}

/// One sphere's descent: where it comes to rest, from its start above the bed.
struct Descent<'a> {
    placed: &'a Placed,
    size: V3,
    r: f64,
    r_max: f64,
}

impl Descent<'_> {
    /// Unit normal of support `s` at centre `p` (the direction it pushes).
    fn normal(&self, s: Support, p: V3) -> V3 {
        match s {
            Support::Sphere(k) => {
                let d = sub(p, self.placed.x[k]);
                scale(d, 1.0 / norm(d))
            }
            Support::Plane(k) => plane(self.size, self.r, k).0,
        }
    }

    /// The circle along which a centre at `p` moves while keeping both supports, descending.
    /// None: the circle is degenerate or `p` sits at its bottom (horizontal circle).
    fn groove(&self, a: Support, b: Support, p: V3) -> Option<Circle> {
        let (o, axis, rho2) = match (a, b) {
            (Support::Sphere(j), Support::Sphere(k)) => {
                let (cj, ck) = (self.placed.x[j], self.placed.x[k]);
                let (rj, rk) = (self.r + self.placed.r[j], self.r + self.placed.r[k]);
                let d = sub(ck, cj);
                let l = norm(d);
                if l < 1e-12 * self.r {
                    return None;
                }
                let axis = scale(d, 1.0 / l);
                let along = (rj * rj - rk * rk + l * l) / (2.0 * l);
                (add(cj, scale(axis, along)), axis, rj * rj - along * along)
            }
            (Support::Sphere(j), Support::Plane(k)) | (Support::Plane(k), Support::Sphere(j)) => {
                let (n, s) = plane(self.size, self.r, k);
                let cj = self.placed.x[j];
                let rj = self.r + self.placed.r[j];
                let off = s - dot(n, cj);
                (add(cj, scale(n, off)), n, rj * rj - off * off)
            }
            _ => return None,
        };
        let rho = rho2.max(0.0).sqrt();
        let w = sub(p, o);
        let radial = sub(w, scale(axis, dot(w, axis)));
        let lr = norm(radial);
        if rho < 1e-12 * self.r || lr < 1e-15 {
            return None;
        }
        let u = scale(radial, 1.0 / lr);
        let mut v = cross(axis, u);
        if v[2] > 0.0 {
            v = scale(v, -1.0);
        }
        // Horizontal there: the bottom of the groove (or a horizontal circle).
        if v[2] > -1e-12 {
            return None;
        }
        Some(Circle { o, rho, u, v })
    }

    /// Contact forces (per unit weight) of supports `s` at `p` carrying the weight, for two
    /// supports: the weight's part in the plane of their normals.
    fn two_forces(&self, a: Support, b: Support, p: V3) -> [f64; 2] {
        let (na, nb) = (self.normal(a, p), self.normal(b, p));
        let c = dot(na, nb);
        let den = (1.0 - c * c).max(1e-300);
        [(na[2] - c * nb[2]) / den, (nb[2] - c * na[2]) / den]
    }

    /// The affine (K, A, B) of support `s`'s force-direction part along circle `c`: for a
    /// sphere, dot(w, n(t)) with n(t) = (P(t) - centre) / R; for a plane, constant.
    fn normal_affine(&self, s: Support, c: &Circle, w: V3) -> [f64; 3] {
        match s {
            Support::Sphere(k) => {
                let rk = self.r + self.placed.r[k];
                let [k0, a, b] = c.affine(w, -dot(w, self.placed.x[k]));
                [k0 / rk, a / rk, b / rk]
            }
            Support::Plane(k) => [dot(w, plane(self.size, self.r, k).0), 0.0, 0.0],
        }
    }

    /// The first event along circle `c` from `p`, with supports `sup`: (t, what happens).
    fn events(&self, c: &Circle, sup: &[Support], t_max: f64, hold: f64) -> (f64, Event) {
        let mut best = (t_max, Event::Bottom);
        // Touching a sphere: |P(t) - c_k|^2 - (r + r_k)^2 falls through 0.
        let reach = c.rho + self.r + self.r_max;
        let (lo, hi) = (
            [c.o[0] - reach, c.o[1] - reach, c.o[2] - reach],
            [c.o[0] + reach, c.o[1] + reach, c.o[2] + reach],
        );
        self.placed.for_each_in(lo, hi, |k| {
            if sup.contains(&Support::Sphere(k)) {
                return;
            }
            let ck = self.placed.x[k];
            let s = self.r + self.placed.r[k];
            let d = sub(c.o, ck);
            let kab = [
                dot(d, d) + c.rho * c.rho - s * s,
                2.0 * c.rho * dot(d, c.u),
                2.0 * c.rho * dot(d, c.v),
            ];
            if let Some(t) = first_fall(kab, best.0) {
                if t < best.0 {
                    best = (t, Event::Touch(Support::Sphere(k)));
                }
            }
        });
        // Touching a box face.
        for k in 0..5 {
            if sup.contains(&Support::Plane(k)) {
                continue;
            }
            let (n, s) = plane(self.size, self.r, k);
            if let Some(t) = first_fall(c.affine(n, -s), best.0) {
                if t < best.0 {
                    best = (t, Event::Touch(Support::Plane(k)));
                }
            }
        }
        // A support letting go: its force falls through 0.
        match *sup {
            [s] => {
                if let Some(t) = first_fall(self.normal_affine(s, c, UP), best.0) {
                    if t < best.0 {
                        best = (t, Event::Release(0));
                    }
                }
            }
            [a, b] => {
                // f_a proportional to n_a.z - (n_a . n_b) n_b.z, with n_a . n_b fixed on the
                // circle.
                let cab = dot(self.normal(a, c.at(0.0)), self.normal(b, c.at(0.0)));
                let (za, zb) = (self.normal_affine(a, c, UP), self.normal_affine(b, c, UP));
                for (i, (x, y)) in [(za, zb), (zb, za)].into_iter().enumerate() {
                    let f = [x[0] - cab * y[0], x[1] - cab * y[1], x[2] - cab * y[2]];
                    if let Some(t) = first_fall(f, best.0) {
                        if t < best.0 && t >= hold {
                            best = (t, Event::Release(i));
                        }
                    }
                }
            }
            _ => {}
        }
        best
    }

    /// The direction a centre at `p` starts to move in while keeping the supports `s`
    /// (gravity's part along their common tangent), with the supports' forces; None where `s`
    /// cannot carry the sphere (a force would be negative). A zero direction: at rest.
    fn motion(&self, s: &[Support], p: V3, tol: f64, rng: &mut Rng) -> Option<V3> {
        match *s {
            [] => Some([0.0, 0.0, -1.0]),
            // A vertical wall alone carries nothing: the sphere falls along it.
            [Support::Plane(k)] if k > 0 => Some([0.0, 0.0, -1.0]),
            [a] => {
                let n = self.normal(a, p);
                if n[2] <= -tol {
                    return None;
                }
                // Steepest descent on the support: -z less its normal part.
                let v = sub(scale(n, n[2]), UP);
                let lv = norm(v);
                if lv < 1e-9 {
                    // Dead on top: it rolls off some way.
                    let phi = TAU * rng.uniform();
                    return Some([phi.cos(), phi.sin(), 0.0]);
                }
                Some(scale(v, 1.0 / lv))
            }
            [a, b] => {
                let f = self.two_forces(a, b, p);
                if f[0] < -tol || f[1] < -tol {
                    return None;
                }
                Some(self.groove(a, b, p).map_or([0.0; 3], |c| c.v))
            }
            _ => {
                let n: Vec<V3> = s.iter().map(|&x| self.normal(x, p)).collect();
                let det = dot(n[0], cross(n[1], n[2]));
                if det.abs() < 1e-12 {
                    return None;
                }
                let f = [
                    dot(UP, cross(n[1], n[2])) / det,
                    dot(n[0], cross(UP, n[2])) / det,
                    dot(n[0], cross(n[1], UP)) / det,
                ];
                f.iter().all(|&x| x >= -tol).then_some([0.0; 3])
            }
        }
    }

    /// Which of the touching supports `touching` carry the sphere at `p` (frictionless
    /// contacts: the subset whose forces are non-negative and whose motion does not press into
    /// the others; unique for up to three contacts), and the direction it moves in then (zero:
    /// at rest). None: no subset does, to round-off (then it stays where it is).
    fn active(&self, touching: &[Support], p: V3, rng: &mut Rng) -> Option<(Vec<Support>, V3)> {
        if touching.contains(&Support::Plane(0)) {
            return Some((vec![Support::Plane(0)], [0.0; 3]));
        }
        let m = touching.len();
        let mut subsets: Vec<Vec<Support>> = Vec::new();
        if m == 3 {
            subsets.push(touching.to_vec());
        }
        for a in 0..m {
            for b in a + 1..m {
                subsets.push(vec![touching[a], touching[b]]);
            }
        }
        subsets.extend(touching.iter().map(|&a| vec![a]));
        subsets.push(Vec::new());
        // Exact first; where the answer sits on the border between two subsets (a force and a
        // parting speed both ~0), round-off can refuse both: then within 1e-6.
        for tol in [0.0, 1e-6] {
            for s in &subsets {
                let Some(d) = self.motion(s, p, tol, rng) else {
                    continue;
                };
                let frees = touching.iter().filter(|x| !s.contains(x));
                if frees
                    .map(|&x| dot(d, self.normal(x, p)))
                    .all(|dn| dn >= -1e-12 - tol)
                {
                    return Some((s.clone(), d));
                }
            }
        }
        None
    }

    /// Place the sphere that starts at `p` (above the bed); `rng` turns a sphere landing dead
    /// on top of another.
    fn settle(&self, mut p: V3, rng: &mut Rng) -> V3 {
        let mut touching: Vec<Support> = Vec::with_capacity(4);
        // The support let go last, and whether the next move keeps it (see below).
        let (mut released, mut keep) = (None, false);
        for _ in 0..200 {
            let chosen = if keep && touching.len() == 2 {
                // A sphere that lets go of a support at zero force and at once meets it again
                // (rolling on, it would press into it) is in fact rolling on in the groove, its
                // force touching zero there without turning negative: it goes on in the groove,
                // not letting go of either support for a short way.
                self.groove(touching[0], touching[1], p)
                    .map(|c| (touching.clone(), c.v))
            } else {
                self.active(&touching, p, rng)
            };
            let hold = if keep { 1e-6 } else { 0.0 };
            keep = false;
            let Some((sup, d)) = chosen else {
                return p;
            };
            if d == [0.0; 3] {
                return p;
            }
            if sup.iter().all(|s| matches!(s, Support::Plane(_))) {
                let (z, s) = drop(self.placed, p, self.r, self.r_max);
                p[2] = z;
                touching = vec![s];
                continue;
            }
            let (c, t_max) = match *sup {
                [Support::Sphere(j)] => {
                    let cj = self.placed.x[j];
                    let rj = self.r + self.placed.r[j];
                    let u = scale(sub(p, cj), 1.0 / rj);
                    (
                        Circle {
                            o: cj,
                            rho: rj,
                            u,
                            v: d,
                        },
                        TAU,
                    )
                }
                [a, b] => {
                    let Some(c) = self.groove(a, b, p) else {
                        return p;
                    };
                    // Down to the bottom of the groove at the most.
                    let t_low = (c.v[2].atan2(c.u[2]) + std::f64::consts::PI).rem_euclid(TAU);
                    (c, t_low)
                }
                _ => return p,
            };
            let (t, e) = self.events(&c, &sup, t_max, hold);
            p = c.at(t);
            touching = sup;
            match e {
                Event::Touch(s) => {
                    keep = t < 1e-9 && released == Some(s);
                    touching.push(s);
                }
                Event::Release(i) => {
                    released = Some(touching.remove(i));
                }
                Event::Bottom => return p,
            }
        }
        p
    }
}

#[derive(Clone, Copy, Debug)]
enum Event {
    Touch(Support),
    Release(usize),
    Bottom,
}

/// `n` spheres from the scene's size distribution deposited into the box from the floor up
/// (see the module notes), ids in the order placed. An error if they do not fit in the box.
pub fn deposit(scene: &Scene, n: usize, seed: u64) -> Result<Particles, DemError> {
    let size = [scene.domain.lx, scene.domain.ly, scene.domain.lz];
    let r_max = 0.5 * scene.max_diameter();
    if size[0] < 2.0 * r_max || size[1] < 2.0 * r_max {
        return Err(DemError::Setup(format!(
            "cannot deposit spheres of d = {} m in a box {} x {} m wide",
            2.0 * r_max,
            size[0],
            size[1]
        )));
    }
    let mut rng = Rng(seed ^ 0xDE9051);
    let ds = diameters(scene, n, &mut rng);
    let mut placed = Placed::new(size, r_max);
    let mut z_top: f64 = 0.0;
    for &d in &ds {
        let r = 0.5 * d;
        let start = [
            r + (size[0] - 2.0 * r) * rng.uniform(),
            r + (size[1] - 2.0 * r) * rng.uniform(),
            z_top + 2.0 * r_max + r,
        ];
        let descent = Descent {
            placed: &placed,
            size,
            r,
            r_max,
        };
        let p = descent.settle(start, &mut rng);
        if p[2] + r > size[2] {
            return Err(DemError::Setup(format!(
                "cannot deposit {n} particles of d = {d} m: the bed reaches the box top lz = {} m after {} particles",
                size[2],
                placed.x.len()
            )));
        }
        z_top = z_top.max(p[2] + r);
        placed.insert(p, r);
    }
    let sp = &scene.particles;
    let mut p = Particles::default();
    for (x, d) in placed.x.iter().zip(&ds) {
        p.push(*x, *d, sp.density, sp.temperature, false);
    }
    Ok(p)
}
