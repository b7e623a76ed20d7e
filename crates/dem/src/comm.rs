//! What the decomposed DEM needs of a message layer: three collectives on byte buffers, and
//! the bytes they moved. The MPI layer (`hotbed`'s `mpi` feature, rsmpi) and the threads of
//! one process ([`ThreadComm`], for tests and for the default build) both provide it; every
//! rank must call the same collectives in the same order.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Mutex;

/// A group of ranks that exchange bytes. Every call is collective: all ranks make it, in
/// the same order.
pub trait Comm: Send + Sync {
    /// This rank, 0..size.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Rank s gets `to[s]` (`to.len() == size`); returns what every rank sent here, by source.
    fn all_to_all(&self, to: Vec<Vec<u8>>) -> Vec<Vec<u8>>;
    /// Every rank's `mine`, in rank order, on every rank.
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>>;
    /// `root`'s bytes on every rank (the others' `bytes` are ignored).
    fn broadcast(&self, root: usize, bytes: Vec<u8>) -> Vec<u8>;
    /// Send `bytes` to rank `to` (point to point; `to` calls [`Comm::recv`] for it).
    fn send(&self, to: usize, bytes: Vec<u8>);
    /// The next bytes rank `from` sends here.
    fn recv(&self, from: usize) -> Vec<u8>;
}

/// Bytes this rank sent to other ranks (its own part of a collective not counted), by what
/// they carried.
#[derive(Debug, Default)]
pub struct Traffic {
    /// The ghost particles' state after each move of the particles (every DEM step).
    pub ghosts: AtomicU64,
    /// The per-pass reductions (escape, overlap, rebuild flag, stop request).
    pub reductions: AtomicU64,
    /// The windows handed out and collected at neighbour-list rebuilds.
    pub rebuilds: AtomicU64,
    /// Every communication step: the gas fields and porosity out, the heat rates out, the
    /// changed particle state in, the coupling fields' sums in.
    pub macro_steps: AtomicU64,
    /// Whole windows handed out at a communication step whose state the ranks did not hold
    /// (the first, and after a master went back to an earlier state).
    pub handouts: AtomicU64,
    /// The own particles' state sent to rank 0 when it needs the whole state (a checkpoint,
    /// a rollback copy, a snapshot).
    pub refreshes: AtomicU64,
    /// DEM steps taken while counting.
    pub dem_steps: AtomicU64,
    /// Communication steps taken while counting.
    pub comm_steps: AtomicU64,
    /// Time spent inside the collectives \[ns\] (waiting for the slowest rank included).
    pub wait_ns: AtomicU64,
}

impl Traffic {
    pub(crate) fn add(&self, what: &AtomicU64, bytes: usize) {
        what.fetch_add(bytes as u64, Ordering::Relaxed);
    }

    /// (ghosts, reductions, rebuilds, macro steps, DEM steps, communication steps, wait ns,
    /// hand-outs, refreshes).
    pub fn snapshot(&self) -> [u64; 9] {
        [
            &self.ghosts,
            &self.reductions,
            &self.rebuilds,
            &self.macro_steps,
            &self.dem_steps,
            &self.comm_steps,
            &self.wait_ns,
            &self.handouts,
            &self.refreshes,
        ]
        .map(|a| a.load(Ordering::Relaxed))
    }
}

/// Bytes of `to` that leave rank `me`.
pub(crate) fn sent(me: usize, to: &[Vec<u8>]) -> usize {
    to.iter()
        .enumerate()
        .filter(|(s, _)| *s != me)
        .map(|(_, b)| b.len())
        .sum()
}

/// Ranks as threads of one process, joined by channels (one per ordered pair, so messages
/// between two ranks keep their order).
pub struct ThreadComm {
    rank: usize,
    to: Vec<Sender<Vec<u8>>>,
    from: Vec<Mutex<Receiver<Vec<u8>>>>,
}

impl ThreadComm {
    /// `n` connected ranks; hand each to its own thread.
    pub fn group(n: usize) -> Vec<ThreadComm> {
        // chan[s][r]: from s to r.
        let mut tx: Vec<Vec<Option<Sender<Vec<u8>>>>> = (0..n).map(|_| vec![None; n]).collect();
        let mut rx: Vec<Vec<Option<Receiver<Vec<u8>>>>> =
            (0..n).map(|_| (0..n).map(|_| None).collect()).collect();
        for (s, row) in tx.iter_mut().enumerate() {
            for (r, slot) in row.iter_mut().enumerate() {
                let (a, b) = channel();
                *slot = Some(a);
                rx[r][s] = Some(b);
            }
        }
        tx.into_iter()
            .zip(rx)
            .enumerate()
            .map(|(rank, (t, r))| ThreadComm {
                rank,
                to: t.into_iter().map(|s| s.expect("filled")).collect(),
                from: r
                    .into_iter()
                    .map(|s| Mutex::new(s.expect("filled")))
                    .collect(),
            })
            .collect()
    }

    fn recv(&self, s: usize) -> Vec<u8> {
        self.from[s]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .recv()
            .expect("a rank of the thread group ended in the middle of a collective")
    }
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn send(&self, to: usize, bytes: Vec<u8>) {
        assert_ne!(to, self.rank, "send: to this rank itself");
        let _ = self.to[to].send(bytes);
    }

    fn recv(&self, from: usize) -> Vec<u8> {
        assert_ne!(from, self.rank, "recv: from this rank itself");
        ThreadComm::recv(self, from)
    }

    fn size(&self) -> usize {
        self.to.len()
    }

    fn all_to_all(&self, to: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(to.len(), self.size(), "all_to_all: one buffer per rank");
        let mut own = Vec::new();
        for (s, b) in to.into_iter().enumerate() {
            if s == self.rank {
                own = b;
            } else {
                // A closed channel means that rank is gone; its recv side reports it.
                let _ = self.to[s].send(b);
            }
        }
        let mut own = Some(own);
        (0..self.size())
            .map(|s| {
                if s == self.rank {
                    own.take().unwrap_or_default()
                } else {
                    self.recv(s)
                }
            })
            .collect()
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let to = vec![mine; self.size()];
        self.all_to_all(to)
    }

    fn broadcast(&self, root: usize, bytes: Vec<u8>) -> Vec<u8> {
        if self.rank == root {
            for s in (0..self.size()).filter(|&s| s != root) {
                let _ = self.to[s].send(bytes.clone());
            }
            bytes
        } else {
            self.recv(root)
        }
    }
}
