//! The DEM decomposed over ranks (`hotbed::dem::cluster`, here ranks as threads joined by
//! channels): the whole state after every communication step, collected on rank 0, is the
//! threaded run's byte for byte (particles, list and springs, gas at the particles, heat
//! rates, wall forces), for 1, 2, 3 and 5 ranks, with and without gas, under both
//! integrators, through rebuilds that re-cut the windows; and so are the coupling fields.

mod common;

use common::lattice::solver;
use hotbed::dem::cluster::{self, Comm, ThreadComm, Traffic};
use hotbed::dem::{DemFields, DemSolver, GasFields};
use hotbed::scene::Integrator;
use std::sync::Arc;

/// Macro steps and DEM steps per macro step.
const STEPS: usize = 30;
const SUB: usize = 10;

/// Upward gas strong enough to move the bed (the 2 mm glass minimum fluidisation is ~1 m/s).
fn gas(cells: usize) -> GasFields {
    GasFields::uniform(
        cells,
        [0.1, 0.0, 1.6],
        101325.0,
        400.0,
        0.88,
        1.8e-5,
        0.026,
        1010.0,
    )
}

/// (state bytes, coupling fields) after every macro step, stepped on the threads of this process.
fn threaded(integrator: Integrator, with_gas: bool) -> Vec<(Vec<u8>, Option<DemFields>)> {
    let mut s = solver(integrator);
    let h = SUB as f64 * s.params.dt;
    let g = gas(s.kernel.grid.cells());
    (0..STEPS)
        .map(|_| {
            let gas = with_gas.then_some(&g);
            s.advance(h, gas).unwrap();
            let f = gas.map(|g| s.coupling_fields(g, h));
            (bincode::serialize(&s).unwrap(), f)
        })
        .collect()
}

/// The same on `ranks` ranks: rank 0 holds the whole state between steps.
fn decomposed(
    ranks: usize,
    integrator: Integrator,
    with_gas: bool,
) -> (Vec<(Vec<u8>, Option<DemFields>)>, [u64; 7], Vec<usize>) {
    let mut comms = ThreadComm::group(ranks).into_iter();
    let root: Arc<dyn Comm> = Arc::new(comms.next().unwrap());
    let workers: Vec<_> = comms
        .map(|c| std::thread::spawn(move || cluster::serve(Arc::new(c)).unwrap()))
        .collect();
    let traffic = Arc::new(Traffic::default());
    let mut s = solver(integrator);
    let h = SUB as f64 * s.params.dt;
    let g = gas(s.kernel.grid.cells());
    let mut chunks = Vec::new();
    let out = (0..STEPS)
        .map(|_| {
            let gas = with_gas.then_some(&g);
            cluster::advance_on(&mut s, &root, &traffic, h, gas, &|| None).unwrap();
            chunks.push(s.list.chunks());
            let f = gas.map(|g| s.coupling_fields(g, h));
            (bincode::serialize(&s).unwrap(), f)
        })
        .collect();
    cluster::quit(&*root);
    for w in workers {
        w.join().unwrap();
    }
    (out, traffic.snapshot(), chunks)
}

fn check(integrator: Integrator, with_gas: bool) {
    let reference = threaded(integrator, with_gas);
    for ranks in [1, 2, 3, 5] {
        let (got, traffic, chunks) = decomposed(ranks, integrator, with_gas);
        for (k, (a, b)) in reference.iter().zip(&got).enumerate() {
            assert!(
                a.0 == b.0,
                "{integrator:?}, gas {with_gas}, {ranks} ranks: the state differs after macro step {k}"
            );
            assert!(
                a.1 == b.1,
                "{integrator:?}, gas {with_gas}, {ranks} ranks: the coupling fields differ after step {k}"
            );
        }
        let s: DemSolver = bincode::deserialize(&got.last().unwrap().0).unwrap();
        eprintln!(
            "{integrator:?} gas {with_gas} {ranks} ranks: {} builds, chunks {:?}..{:?}, bytes sent by rank 0 \
             [ghosts, reductions, rebuilds, macro steps] = {:?}",
            s.list.builds,
            chunks.iter().min(),
            chunks.iter().max(),
            &traffic[..4]
        );
        if ranks > 1 {
            assert!(traffic[0] > 0, "no ghosts were sent");
        }
    }
    let s: DemSolver = bincode::deserialize(&reference.last().unwrap().0).unwrap();
    // The lattice must be lively: rebuilds re-cut the windows, and several chunks exist.
    assert!(s.list.builds > 3, "only {} list builds", s.list.builds);
    assert!(s.list.chunks() >= 4, "only {} chunks", s.list.chunks());
}

#[test]
fn euler_without_gas_is_the_threaded_run_on_any_number_of_ranks() {
    check(Integrator::Euler, false);
}

#[test]
fn euler_with_gas_is_the_threaded_run_on_any_number_of_ranks() {
    check(Integrator::Euler, true);
}

#[test]
fn velocity_verlet_with_gas_is_the_threaded_run_on_any_number_of_ranks() {
    check(Integrator::VelocityVerlet, true);
}
