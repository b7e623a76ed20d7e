//! The MPI message layer of the decomposed DEM (`--features mpi`, rsmpi over the system's MPI
//! library): [`MpiComm`] is [`Comm`] over `MPI_COMM_WORLD`, so `mpirun -n N hotbed run SCENE
//! --in-process` steps the DEM on N ranks ([`crate::dem::cluster`], docs/cluster.md).
//!
//! Every collective moves byte buffers of any length per rank: the lengths go first (a fixed
//! count per rank), then the bytes with those counts (the `v` collectives).

use crate::dem::cluster::Comm;
use mpi::collective::{CommunicatorCollectives, Root};
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::point_to_point::{Destination, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::{Count, Threading};
use std::sync::Mutex;

/// Initialise MPI (`MPI_Init_thread` asking for `MPI_THREAD_SERIALIZED`: the DEM unit may be
/// stepped from another thread than `main`, as the Jacobi scheme does, though never from two at
/// once). Keep the [`Universe`] for the life of the program: dropping it calls `MPI_Finalize`,
/// after which no [`MpiComm`] may be used.
pub fn initialize() -> Result<(Universe, MpiComm), String> {
    let (universe, provided) = mpi::initialize_with_threading(Threading::Serialized)
        .ok_or("MPI: already initialised in this process")?;
    if !matches!(provided, Threading::Serialized | Threading::Multiple) {
        return Err(format!(
            "MPI: the library provides thread support {provided:?}, and the decomposed DEM needs \
             Serialized (its unit may step on another thread than main): use an MPI library \
             built with thread support (Open MPI and MPICH are by default)"
        ));
    }
    let world = universe.world();
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    Ok((
        universe,
        MpiComm {
            world: Mutex::new(world),
            rank,
            size,
        },
    ))
}

/// [`Comm`] over `MPI_COMM_WORLD`.
pub struct MpiComm {
    /// Locked for each collective, so two calls can never overlap (see the SAFETY note below).
    world: Mutex<SimpleCommunicator>,
    rank: usize,
    size: usize,
}

// SAFETY: `SimpleCommunicator` is a handle (a pointer in Open MPI) to `MPI_COMM_WORLD`, not tied
// to the thread that made it. MPI was initialised with `MPI_THREAD_SERIALIZED` (checked in
// [`initialize`]): any thread may call MPI, as long as no two calls run at the same time. The
// calls are serialised twice over: the cluster calls come from one DEM unit's `do_step` at a
// time (a run has one DEM unit; the master never steps a unit from two threads at once, and the
// solver makes its collectives from the stepping thread, between its parallel passes, never
// from rayon's workers), and every call here holds `world`'s lock for its whole length anyway.
unsafe impl Send for MpiComm {}
// SAFETY: as for Send: shared use goes through the lock, one collective at a time.
unsafe impl Sync for MpiComm {}

/// A byte count as MPI's `int`.
fn count(n: usize) -> Count {
    Count::try_from(n).unwrap_or_else(|_| {
        panic!("MPI: a message of {n} bytes is past MPI's int counts (2 GiB); use fewer particles per rank")
    })
}

/// Displacements of consecutive blocks of `counts` bytes, and their total.
fn displacements(counts: &[Count]) -> (Vec<Count>, usize) {
    let mut at = 0usize;
    let displs = counts
        .iter()
        .map(|&c| {
            let d = count(at);
            at += c as usize;
            d
        })
        .collect();
    let _ = count(at); // the total must fit too
    (displs, at)
}

/// `v` with an allocation behind it, even when empty: an empty `Vec<u8>`'s pointer is the
/// dangling 0x1, which is Open MPI's `MPI_IN_PLACE`, so an empty send buffer would turn a
/// collective in place (and its counts into the receive counts).
fn allocated(mut v: Vec<u8>) -> Vec<u8> {
    if v.capacity() == 0 {
        v.reserve_exact(1);
    }
    v
}

/// `buf` cut into blocks of `counts` bytes.
fn split(buf: Vec<u8>, counts: &[Count]) -> Vec<Vec<u8>> {
    let mut at = 0;
    counts
        .iter()
        .map(|&c| {
            let b = buf[at..at + c as usize].to_vec();
            at += c as usize;
            b
        })
        .collect()
}

impl MpiComm {
    fn world(&self) -> std::sync::MutexGuard<'_, SimpleCommunicator> {
        self.world.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn all_to_all(&self, mut to: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(to.len(), self.size, "all_to_all: one buffer per rank");
        // This rank's own part stays here (rank 0's is a whole window at a collection).
        let own = std::mem::take(&mut to[self.rank]);
        let world = self.world();
        let send_counts: Vec<Count> = to.iter().map(|b| count(b.len())).collect();
        let mut recv_counts = vec![0 as Count; self.size];
        world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let (send_displs, _) = displacements(&send_counts);
        let (recv_displs, total) = displacements(&recv_counts);
        let send = allocated(to.concat());
        let mut recv = allocated(vec![0u8; total]);
        {
            let s = Partition::new(&send[..], &send_counts[..], &send_displs[..]);
            let mut r = PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
            world.all_to_all_varcount_into(&s, &mut r);
        }
        let mut got = split(recv, &recv_counts);
        got[self.rank] = own;
        got
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let world = self.world();
        let mut counts = vec![0 as Count; self.size];
        world.all_gather_into(&count(mine.len()), &mut counts[..]);
        let (displs, total) = displacements(&counts);
        let mut all = allocated(vec![0u8; total]);
        let mine = allocated(mine);
        {
            let mut r = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            world.all_gather_varcount_into(&mine[..], &mut r);
        }
        split(all, &counts)
    }

    fn send(&self, to: usize, bytes: Vec<u8>) {
        assert!(
            to < self.size && to != self.rank,
            "send: to rank {to} from {}",
            self.rank
        );
        let world = self.world();
        let bytes = allocated(bytes);
        let _ = count(bytes.len());
        world.process_at_rank(to as i32).send(&bytes[..]);
    }

    fn recv(&self, from: usize) -> Vec<u8> {
        assert!(
            from < self.size && from != self.rank,
            "recv: from rank {from} on {}",
            self.rank
        );
        let world = self.world();
        let (v, _status) = world.process_at_rank(from as i32).receive_vec::<u8>();
        v
    }

    fn broadcast(&self, root: usize, bytes: Vec<u8>) -> Vec<u8> {
        assert!(
            root < self.size,
            "broadcast: root {root} of {} ranks",
            self.size
        );
        let world = self.world();
        let from = world.process_at_rank(root as i32);
        let mut len = if self.rank == root {
            bytes.len() as u64
        } else {
            0
        };
        from.broadcast_into(&mut len);
        let mut buf = if self.rank == root {
            bytes
        } else {
            vec![0u8; usize::try_from(len).expect("a length this machine can hold")]
        };
        let _ = count(buf.len());
        if !buf.is_empty() {
            from.broadcast_into(&mut buf[..]);
        }
        buf
    }
}
