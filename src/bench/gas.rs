//! Gas solver benchmarks (printed; the `hotbed bench gas` command calls [`bench`]).

use crate::gas::{DemFields, GasSolver};
use crate::scene::Scene;
use std::time::Instant;

/// A bubble-bed scene (seed Section 5, d = 2 mm column): 0.21 x 0.015 x 0.6 m, 30 x 2 x 80,
/// background air 1.1 m/s at 300 K from the bottom, a 1.4 cm central nozzle with a 45 m/s jet
/// at 900 K, pressure outlet at the top, free-slip side walls; no particle bed (see
/// [`fixed_bed`]).
pub fn bubble_scene(dt: f64, cells: [usize; 3], size: [f64; 3]) -> Scene {
    // The seed's 1.4 cm nozzle as whole cells (a nozzle blows through the cells whose centre
    // lies in its span), as near the middle as the grid allows.
    let dx = size[0] / cells[0] as f64;
    let n_noz = ((0.014 / dx).round() as usize).max(1);
    let a0 = ((cells[0] - n_noz) / 2) as f64 * dx;
    let text = format!(
        r#"
name = "gas-bench"
[time]
t_end = 1.0
dt_fluid = {dt:e}
dem_substeps = 10
[domain]
lx = {lx}
ly = {ly}
lz = {lz}
cells = [{nx}, {ny}, {nz}]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "free_slip" }}
y_max = {{ kind = "free_slip" }}
z_min = {{ kind = "inflow", velocity = [0, 0, 1.1], temperature = 300 }}
z_max = {{ kind = "pressure_outlet" }}
[[gas.nozzles]]
face = "z_min"
span_a = [{a0}, {a1}]
span_b = [0, {ly}]
velocity = [0, 0, 45]
temperature = 900
switch_time = 0.18
velocity_after = [0, 0, 1.1]
temperature_after = 300
[particles]
diameter = "2 mm"
density = 2526
cp = 840
temperature = 300
e_n = 0.97
beta_0 = 0.33
k_n = 10000
# The gas solver sees the particles only through the coupling fields (`fixed_bed`): one
# sphere keeps the scene valid on any grid (a 0.3 m fill of the 0.64 m cube would be 1.8e7).
[particles.bed]
kind = "cubic_lattice"
count = [1, 1, 1]
spacing = 0.002
origin = [0.1, 0.005, 0.3]
"#,
        lx = size[0],
        ly = size[1],
        lz = size[2],
        nx = cells[0],
        ny = cells[1],
        nz = cells[2],
        a0 = a0,
        a1 = a0 + n_noz as f64 * dx,
    );
    Scene::from_toml(&text, "gas-bench").expect("bench scene")
}

/// Coupling of a fixed bed: porosity 0.4 and Ergun beta in the lower half (d = 2 mm, air).
pub fn fixed_bed(gas: &GasSolver, d: f64) -> DemFields {
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    let (mu, rho) = (1.8e-5, 1.17);
    for cell in 0..g.cells() {
        let (_, _, k) = g.ijk(cell);
        if k < g.n[2] / 2 {
            let e: f64 = 0.4;
            let u = 1.1 / e;
            c.porosity[cell] = e;
            c.beta[cell] =
                150.0 * (1.0 - e).powi(2) * mu / (e * d * d) + 1.75 * (1.0 - e) * rho * u / d;
        }
    }
    c
}

/// Time `steps` fluid steps; returns (seconds per step, mean ICCG iterations per solve of
/// energy, momentum, pressure, mean pressure loops).
fn time_steps(gas: &mut GasSolver, steps: usize) -> Result<(f64, [f64; 4]), String> {
    let dt = gas.dt_fluid();
    let mut it = [0.0; 4];
    let mut nmom: f64 = 0.0;
    let t0 = Instant::now();
    for _ in 0..steps {
        let st = gas.step(dt).map_err(|e| e.to_string())?;
        if let Some(e) = st.energy {
            it[0] += e.iterations as f64;
        }
        for m in st.momentum.iter().flatten() {
            it[1] += m.iterations as f64;
            nmom += 1.0;
        }
        it[2] += st.pressure.iterations as f64 / st.pressure_loops as f64;
        it[3] += st.pressure_loops as f64;
    }
    let el = t0.elapsed().as_secs_f64() / steps as f64;
    let n = steps as f64;
    Ok((el, [it[0] / n, it[1] / nmom.max(1.0), it[2] / n, it[3] / n]))
}

/// Largest stable fluid step on the bubble grid: the step is doubled from 2.5e-5 s while
/// `sim_time` of the jet scene runs without a solver failure or non-finite field and the peak
/// velocity stays below twice the jet speed.
pub fn largest_stable_dt(sim_time: f64) -> (f64, Vec<(f64, String)>) {
    let mut dt = 2.5e-5;
    let mut best = 0.0;
    let mut log = Vec::new();
    while dt <= 6.4e-3 {
        let scene = bubble_scene(dt, [30, 2, 80], [0.21, 0.015, 0.6]);
        let mut gas = GasSolver::new(&scene).expect("scene");
        let c = fixed_bed(&gas, 0.002);
        gas.set_coupling(&c).expect("coupling");
        let n = (sim_time / dt).ceil() as usize;
        let mut verdict = String::from("stable");
        for _ in 0..n {
            match gas.step(dt) {
                Err(e) => {
                    verdict = format!("failed: {e}");
                    break;
                }
                Ok(_) => {
                    let umax = (0..3)
                        .flat_map(|a| gas.velocity(a))
                        .fold(0.0f64, |m, v| m.max(v.abs()));
                    if umax > 90.0 {
                        verdict = format!("unstable: |u| = {umax:.1} m/s");
                        break;
                    }
                }
            }
        }
        let ok = verdict == "stable";
        log.push((dt, verdict));
        if !ok {
            break;
        }
        best = dt;
        dt *= 2.0;
    }
    (best, log)
}

/// Time the jet scene with a fixed bed on one grid and print the figures.
pub fn bench_grid(cells: [usize; 3], size: [f64; 3], dt: f64, steps: usize) {
    let scene = bubble_scene(dt, cells, size);
    let mut gas = GasSolver::new(&scene).expect("scene");
    let c = fixed_bed(&gas, 0.002);
    gas.set_coupling(&c).expect("coupling");
    let n = cells.iter().product::<usize>() as f64;
    if let Err(e) = time_steps(&mut gas, 20) {
        println!("{cells:?}: warm-up failed: {e}");
        return;
    }
    match time_steps(&mut gas, steps) {
        Ok((t, it)) => println!(
            "{}x{}x{} ({} cells): {:.3} ms/step, {:.3} us/cell/step; ICCG iterations per solve: energy {:.1}, momentum {:.1}, pressure {:.1}; pressure loops/step {:.2}",
            cells[0], cells[1], cells[2], n, t * 1e3, t * 1e6 / n, it[0], it[1], it[2], it[3]
        ),
        Err(e) => println!("{cells:?}: failed: {e}"),
    }
}

/// Print time per fluid step, microseconds per cell and step, and ICCG iterations per solve
/// on the paper's 30 x 2 x 80 grid (`steps` steps) and on 64^3 (a tenth of them, at least 3),
/// then (with `stability`) the largest stable fluid step of the jet scene.
pub fn bench(steps: usize, stability: bool) {
    println!("gas solver benchmark (after 20 warm-up steps per case)");
    bench_grid([30, 2, 80], [0.21, 0.015, 0.6], 2.5e-5, steps);
    bench_grid(
        [64, 64, 64],
        [0.64, 0.64, 0.64],
        2.5e-5,
        steps.div_ceil(10).max(3),
    );
    if stability {
        let (best, log) = largest_stable_dt(0.02);
        for (dt, v) in &log {
            println!("  dt = {dt:.3e} s over 0.02 s: {v}");
        }
        println!("largest stable fluid step on 30x2x80 with the 45 m/s, 900 K jet: {best:.3e} s");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both grids of `hotbed bench gas` make a valid scene and a solver (the 64^3 cube once
    /// failed the scene's memory check with a 0.3 m particle fill it never uses).
    #[test]
    fn bench_scenes_are_valid_on_both_grids() {
        for (cells, size) in [
            ([30, 2, 80], [0.21, 0.015, 0.6]),
            ([64, 64, 64], [0.64, 0.64, 0.64]),
        ] {
            let scene = bubble_scene(2.5e-5, cells, size);
            let gas = GasSolver::new(&scene).expect("solver");
            assert_eq!(gas.grid().cells(), cells.iter().product::<usize>());
        }
    }
}
