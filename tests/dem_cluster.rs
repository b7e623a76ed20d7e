//! The DEM decomposed over ranks (`hotbed::dem::cluster`, here ranks as threads joined by
//! channels): the whole state after every communication step, collected on rank 0, is the
//! threaded run's byte for byte (particles, list and springs, gas at the particles, heat
//! rates, wall forces), for 1, 2, 3 and 5 ranks, with and without gas, under both
//! integrators, through rebuilds that re-cut the windows; and so are the coupling fields.

mod common;

use common::lattice::{solver, solver_mix, solver_wide};
use hotbed::dem::cluster::{self, Comm, Session, ThreadComm, Traffic};
use hotbed::dem::{DemFields, DemSolver, GasFields};
use hotbed::scene::Integrator;
use std::sync::Arc;

/// The lattice: one size under Euler, a polydisperse one (every third particle 1.4 d) under
/// velocity Verlet.
fn bed(integrator: Integrator) -> DemSolver {
    match integrator {
        Integrator::Euler => solver(integrator),
        Integrator::VelocityVerlet => solver_mix(integrator, true),
    }
}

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

/// What a step gives: the state's bytes (every third step), the coupling fields, the kinetic
/// energy, mean temperature and enthalpy.
type Step = (Option<Vec<u8>>, Option<DemFields>, [f64; 3]);

/// Whether the state is compared after macro step k (else it stays on the ranks).
fn compared(k: usize) -> bool {
    k % 3 == 2 || k + 1 == STEPS
}

/// Every macro step's [`Step`], stepped on the threads of this process.
fn threaded(integrator: Integrator, with_gas: bool) -> Vec<Step> {
    threaded_on(bed(integrator), with_gas)
}

/// [`threaded`] from the bed `s`.
fn threaded_on(mut s: DemSolver, with_gas: bool) -> Vec<Step> {
    let h = SUB as f64 * s.params.dt;
    let g = gas(s.kernel.grid.cells());
    (0..STEPS)
        .map(|k| {
            let gas = with_gas.then_some(&g);
            s.advance(h, gas).unwrap();
            let f = gas.map(|g| s.coupling_fields(g, h));
            let sums = [s.kinetic_energy(), s.mean_temperature(), s.enthalpy()];
            (
                compared(k).then(|| bincode::serialize(&s).unwrap()),
                f,
                sums,
            )
        })
        .collect()
}

/// The same on `ranks` ranks: rank 0 holds the whole state between steps.
fn decomposed(
    ranks: usize,
    integrator: Integrator,
    with_gas: bool,
) -> (Vec<Step>, [u64; 9], Vec<usize>) {
    decomposed_on(ranks, bed(integrator), with_gas)
}

/// [`decomposed`] from the bed `s`.
fn decomposed_on(
    ranks: usize,
    mut s: DemSolver,
    with_gas: bool,
) -> (Vec<Step>, [u64; 9], Vec<usize>) {
    let mut comms = ThreadComm::group(ranks).into_iter();
    let root: Arc<dyn Comm> = Arc::new(comms.next().unwrap());
    let workers: Vec<_> = comms
        .map(|c| std::thread::spawn(move || cluster::serve(Arc::new(c)).unwrap()))
        .collect();
    let traffic = Arc::new(Traffic::default());
    let mut session = Session::new(root, traffic.clone());
    let h = SUB as f64 * s.params.dt;
    let g = gas(s.kernel.grid.cells());
    let mut chunks = Vec::new();
    let out = (0..STEPS)
        .map(|k| {
            let gas = with_gas.then_some(&g);
            session.advance(&mut s, h, gas, &|| None).unwrap();
            chunks.push(s.list.chunks());
            let f = gas.map(|g| s.coupling_fields(g, h));
            // From the ranks while the state is behind them.
            let [ke, t, e] = session.sums(&s).expect("behind the ranks");
            let sums = [ke, t / s.len() as f64, e];
            let bytes = compared(k).then(|| {
                session.refresh(&mut s);
                bincode::serialize(&s).unwrap()
            });
            (bytes, f, sums)
        })
        .collect();
    session.quit();
    for w in workers {
        w.join().unwrap();
    }
    (out, traffic.snapshot(), chunks)
}

fn check(integrator: Integrator, with_gas: bool) {
    let reference = threaded(integrator, with_gas);
    // 9 ranks: more than chunks, some hold nothing.
    for ranks in [1, 2, 3, 5, 9] {
        let (got, traffic, chunks) = decomposed(ranks, integrator, with_gas);
        for (k, (a, b)) in reference.iter().zip(&got).enumerate() {
            assert!(
                a.0 == b.0,
                "{integrator:?}, gas {with_gas}, {ranks} ranks: the state differs after macro step {k}"
            );
            assert!(
                a.2.map(f64::to_bits) == b.2.map(f64::to_bits),
                "{integrator:?}, gas {with_gas}, {ranks} ranks: kinetic energy, mean temperature \
                 or enthalpy differ after step {k}: {:?} vs {:?}",
                a.2,
                b.2
            );
            assert!(
                a.1 == b.1,
                "{integrator:?}, gas {with_gas}, {ranks} ranks: the coupling fields differ after step {k}"
            );
        }
        let s: DemSolver = bincode::deserialize(got.last().unwrap().0.as_ref().unwrap()).unwrap();
        eprintln!(
            "{integrator:?} gas {with_gas} {ranks} ranks: {} builds, chunks {:?}..{:?}, bytes sent by rank 0 \
             [ghosts, reductions, rebuilds, macro steps] = {:?}",
            s.list.builds,
            chunks.iter().min(),
            chunks.iter().max(),
            &traffic[..4]
        );
        // Rank 0 owns chunks (and sends ghosts) while there are at least as many as ranks.
        if ranks > 1 && ranks <= s.list.chunks() {
            assert!(traffic[0] > 0, "no ghosts were sent");
        }
    }
    let s: DemSolver = bincode::deserialize(reference.last().unwrap().0.as_ref().unwrap()).unwrap();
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

/// A bed wider than tall: sorted with x slowest, its slabs go across the width, and the
/// ranks give the threaded run's bits there too.
#[test]
fn a_bed_wider_than_tall_is_cut_across_its_width() {
    let reference = threaded_on(solver_wide(Integrator::Euler), true);
    let last: DemSolver =
        bincode::deserialize(reference.last().unwrap().0.as_ref().unwrap()).unwrap();
    assert!(
        last.list.chunks() >= 4,
        "only {} chunks",
        last.list.chunks()
    );
    assert!(
        last.list.builds > 3,
        "only {} list builds",
        last.list.builds
    );
    // The sorted order runs across x: the first chunk's particles lie left of the last's.
    let cs = &last.list.chunk_start;
    let x_max = |a: usize, b: usize| (a..b).map(|i| last.particles.x[i][0]).fold(0.0, f64::max);
    let x_min = |a: usize, b: usize| {
        (a..b)
            .map(|i| last.particles.x[i][0])
            .fold(f64::INFINITY, f64::min)
    };
    let m = cs.len() - 1;
    assert!(
        x_max(cs[0] as usize, cs[1] as usize) < x_min(cs[m - 1] as usize, cs[m] as usize),
        "the chunks are not slabs across x"
    );
    for ranks in [2, 3] {
        let (got, _, _) = decomposed_on(ranks, solver_wide(Integrator::Euler), true);
        for (k, (a, b)) in reference.iter().zip(&got).enumerate() {
            assert!(
                a.0 == b.0 && a.1 == b.1,
                "wide bed, {ranks} ranks: the state or fields differ after step {k}"
            );
        }
    }
}

/// A master that goes back: a copy of the state before a step, the step, the copy put back and
/// the step again (and a state restored from its bytes, as a checkpoint is): the windows are
/// handed out anew whenever the state is not the one they hold, and the run stays the threaded
/// one's.
#[test]
fn going_back_to_an_earlier_state_hands_the_windows_out_again() {
    let run = |ranks: Option<usize>| -> Vec<Vec<u8>> {
        let mut s = solver(Integrator::Euler);
        let h = SUB as f64 * s.params.dt;
        let g = gas(s.kernel.grid.cells());
        let mut session = ranks.map(|n| {
            let mut comms = ThreadComm::group(n).into_iter();
            let root: Arc<dyn Comm> = Arc::new(comms.next().unwrap());
            for c in comms {
                std::thread::spawn(move || cluster::serve(Arc::new(c)).unwrap());
            }
            Session::new(root, Arc::new(Traffic::default()))
        });
        let step = |session: &mut Option<Session>, s: &mut DemSolver| {
            match session.as_mut() {
                Some(x) => x.advance(s, h, Some(&g), &|| None).unwrap(),
                None => s.advance(h, Some(&g)).unwrap(),
            }
            let _ = s.coupling_fields(&g, h);
        };
        let mut out = Vec::new();
        for k in 0..12 {
            // A copy is of the whole state: brought up to the ranks first (the unit does).
            if let Some(x) = session.as_mut() {
                x.refresh(&mut s);
            }
            let before = s.clone();
            step(&mut session, &mut s);
            if k % 3 == 1 {
                s = before;
                step(&mut session, &mut s);
            }
            if let Some(x) = session.as_mut() {
                x.refresh(&mut s);
            }
            if k % 4 == 2 {
                s = bincode::deserialize(&bincode::serialize(&s).unwrap()).unwrap();
            }
            out.push(bincode::serialize(&s).unwrap());
        }
        if let Some(x) = session {
            x.quit();
        }
        out
    };
    let reference = run(None);
    for ranks in [2, 3] {
        assert!(
            run(Some(ranks)) == reference,
            "{ranks} ranks went another way"
        );
    }
}
