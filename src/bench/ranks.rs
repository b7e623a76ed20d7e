//! `hotbed bench ranks`: the DEM decomposed over ranks (threads of this process joined by
//! channels, one core each: [`crate::dem::cluster::ThreadComm`]) against the threaded DEM on as
//! many threads, side by side in one run: the same lattice bed fluidised by a uniform upward gas,
//! the same communication steps with their coupling fields, the same bits (checked). Prints the
//! wall times, the bytes the ranks send per DEM step and per communication step, the time
//! spent waiting in collectives and the particle imbalance between the ranks.

use crate::bench::dem::{bench_height, bench_scene};
use crate::dem::bed::jittered_lattice;
use crate::dem::cluster::{self, Comm, Session, ThreadComm, Traffic};
use crate::dem::solver::{chunk_work, partition_by_work};
use crate::dem::{DemSolver, GasFields};
use std::sync::Arc;
use std::time::Instant;

/// The gas: upward at 1.5 m/s (about 1.5 u_mf of 2 mm glass, 1.04 u_mf of 3 mm), 300 K.
fn gas(cells: usize) -> GasFields {
    GasFields::uniform(
        cells,
        [0.0, 0.0, 1.5],
        101325.0,
        300.0,
        1.18,
        1.8e-5,
        0.026,
        1010.0,
    )
}

/// DEM steps per communication step.
const MACRO: f64 = 10.0;

fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())
}

/// What one side of the comparison gave.
struct Side {
    seconds: f64,
    state: Vec<u8>,
    /// All ranks' counters added.
    traffic: [u64; 9],
    /// Each rank's time in collectives \[s\].
    waits: Vec<f64>,
}

/// `steps` communication steps (10 DEM steps each) on `threads` threads.
fn threaded(bed: &DemSolver, threads: usize, steps: usize) -> Result<Side, String> {
    let mut s = bed.clone();
    let g = gas(s.kernel.grid.cells());
    let h = MACRO * s.params.dt;
    let t = Instant::now();
    pool(threads)?.install(|| -> Result<(), String> {
        for _ in 0..steps {
            s.advance(h, Some(&g)).map_err(|e| e.to_string())?;
            let _ = s.coupling_fields(&g, h);
        }
        Ok(())
    })?;
    let seconds = t.elapsed().as_secs_f64();
    Ok(Side {
        seconds,
        state: bincode::serialize(&s).map_err(|e| e.to_string())?,
        traffic: [0; 9],
        waits: Vec::new(),
    })
}

/// The same on `ranks` ranks of one thread each.
fn decomposed(bed: &DemSolver, ranks: usize, steps: usize) -> Result<Side, String> {
    let mut comms = ThreadComm::group(ranks).into_iter();
    let root: Arc<dyn Comm> = Arc::new(comms.next().ok_or("no ranks")?);
    // Counters per rank.
    let traffic = Arc::new(Traffic::default());
    let workers: Vec<_> = comms
        .map(|c| {
            std::thread::spawn(move || -> Result<[u64; 9], String> {
                let t = Arc::new(Traffic::default());
                pool(1)?.install(|| cluster::serve_counted(Arc::new(c), t.clone()))?;
                Ok(t.snapshot())
            })
        })
        .collect();
    let mut session = Session::new(root, traffic.clone());
    let mut s = bed.clone();
    let g = gas(s.kernel.grid.cells());
    let h = MACRO * s.params.dt;
    let t = Instant::now();
    let r = pool(1)?.install(|| -> Result<(), String> {
        for _ in 0..steps {
            session
                .advance(&mut s, h, Some(&g), &|| None)
                .map_err(|e| e.to_string())?;
            let _ = s.coupling_fields(&g, h);
        }
        Ok(())
    });
    let seconds = t.elapsed().as_secs_f64();
    // The particles come back from the ranks for the comparison (not timed).
    session.refresh(&mut s);
    session.quit();
    let mut all = traffic.snapshot();
    let mut waits = vec![all[6] as f64 * 1e-9];
    for w in workers {
        let t = w.join().map_err(|_| "a rank panicked")??;
        waits.push(t[6] as f64 * 1e-9);
        for (a, b) in all.iter_mut().zip(t) {
            *a += b;
        }
    }
    // Steps are counted on rank 0 only.
    all[4] = traffic.snapshot()[4];
    all[5] = traffic.snapshot()[5];
    r?;
    Ok(Side {
        seconds,
        state: bincode::serialize(&s).map_err(|e| e.to_string())?,
        traffic: all,
        waits,
    })
}

/// The bed of a preset or scene file: its prepared bed (made and cached as `hotbed run` does).
fn scene_bed(name: &str) -> Result<DemSolver, String> {
    let scene = crate::presets::load(name).map_err(|e| e.to_string())?;
    let res = crate::export::dem_resources(&scene).map_err(|e| e.to_string())?;
    let p = match res.iter().find(|(n, _)| n == crate::dem::BED_RESOURCE) {
        Some((_, bytes)) => {
            let tmp = crate::interrupt::TempDir::new("hotbed-bench-ranks-")
                .map_err(|e| format!("cannot make a temporary folder: {e}"))?;
            let f = tmp.path().join("bed.dat");
            std::fs::write(&f, bytes).map_err(|e| format!("{}: {e}", f.display()))?;
            crate::dem::bed::load_bed(&f).map_err(|e| e.to_string())?
        }
        None => crate::dem::bed::build_bed(&scene, None).map_err(|e| e.to_string())?,
    };
    DemSolver::new(&scene, p).map_err(|e| e.to_string())
}

/// `hotbed bench ranks`: for each bed (lattices of `particles`, then the prepared beds of
/// `scenes`), threads then ranks then threads then ranks (the best of two each, so that both
/// see the same machine).
pub fn ranks(
    particles: &[usize],
    scenes: &[String],
    ranks: usize,
    steps: usize,
) -> Result<(), String> {
    println!(
        "DEM ranks bench: upward gas 1.5 m/s, {steps} communication steps of 10 DEM steps \
         with their coupling fields; {ranks} threads vs {ranks} ranks (threads of this process, \
         one core each, joined by channels)"
    );
    let mut beds: Vec<(String, DemSolver)> = Vec::new();
    for &n in particles {
        let scene = bench_scene(bench_height(n));
        let p = jittered_lattice(&scene, n, 7).map_err(|e| e.to_string())?;
        let bed = DemSolver::new(&scene, p).map_err(|e| e.to_string())?;
        beds.push((format!("2 mm lattice of {n}"), bed));
    }
    for name in scenes {
        beds.push((format!("`{name}` prepared bed"), scene_bed(name)?));
    }
    for (label, bed) in beds {
        let (mut a, mut b): (Option<Side>, Option<Side>) = (None, None);
        // One core, for the scaling model's per-core rate.
        let one = threaded(&bed, 1, steps)?;
        for _ in 0..2 {
            let x = threaded(&bed, ranks, steps)?;
            let y = decomposed(&bed, ranks, steps)?;
            if a.as_ref().is_none_or(|a| x.seconds < a.seconds) {
                a = Some(x);
            }
            if b.as_ref().is_none_or(|b| y.seconds < b.seconds) {
                b = Some(y);
            }
        }
        let (a, b) = (a.ok_or("no run")?, b.ok_or("no run")?);
        let end: DemSolver = bincode::deserialize(&a.state).map_err(|e| e.to_string())?;
        let parts = partition_by_work(&end.list.chunk_start, ranks, &chunk_work(&end.list));
        let owned: Vec<usize> = parts.iter().map(|p| p.own.len()).collect();
        let cw = chunk_work(&end.list);
        let work: Vec<u64> = parts
            .iter()
            .map(|p| cw[p.chunks.clone()].iter().sum())
            .collect();
        let mean = work.iter().sum::<u64>() as f64 / ranks as f64;
        let imbalance = *work.iter().max().unwrap_or(&0) as f64 / mean - 1.0;
        let t = b.traffic;
        let (dem_steps, comm_steps) = (t[4].max(1) as f64, t[5].max(1) as f64);
        let psteps = end.len() as f64 * dem_steps;
        println!(
            "{label}, {} particles: 1 thread {:.3} s ({:.3e} p-steps/s); {ranks} threads {:.3} s ({:.3e} p-steps/s), {ranks} ranks {:.3} s \
             ({:.3e} p-steps/s), ranks/threads {:.2}; same bits: {}",
            end.len(),
            one.seconds,
            psteps / one.seconds,
            a.seconds,
            psteps / a.seconds,
            b.seconds,
            psteps / b.seconds,
            b.seconds / a.seconds,
            a.state == b.state && one.state == a.state
        );
        println!(
            "          the ranks sent {:.0} B per DEM step (ghosts {:.0}, reductions {:.0}), {:.0} B \
             per communication step (gas and heat rates out), {:.0} B in the first hand-out, {:.0} B \
             in rebuilds ({} builds); \
             the ranks waited {:?} % of the wall time in collectives (busy {:.1} % above the \
             mean at most); {} chunks cut by work (list entries and particles): owned {:?} \
             particles, work {:.1} % above the mean at most",
            (t[0] + t[1]) as f64 / dem_steps,
            t[0] as f64 / dem_steps,
            t[1] as f64 / dem_steps,
            t[3] as f64 / comm_steps,
            t[7],
            t[2],
            end.list.builds,
            b.waits
                .iter()
                .map(|w| (1000.0 * w / b.seconds).round() / 10.0)
                .collect::<Vec<_>>(),
            {
                let busy: Vec<f64> = b.waits.iter().map(|w| b.seconds - w).collect();
                let mean = busy.iter().sum::<f64>() / busy.len().max(1) as f64;
                100.0 * (busy.iter().cloned().fold(0.0, f64::max) / mean - 1.0)
            },
            end.list.chunks(),
            owned,
            100.0 * imbalance
        );
    }
    Ok(())
}
