#!/usr/bin/env python3
"""A cost model of the decomposed DEM (hotbed::dem::cluster) from figures measured on one
machine, for the 1 mm Scene B bed and a 10^7-particle 3-D bed on 1, 8, 64 and 512 cores.

Every measured input names the command and date it came from (docs/benchmarks.md#mpi); the
network figures are assumptions, stated below. Run: python3 bench/scaling/model.py
"""
import math

# --- Measured on this 2-vCPU machine (2026-12-23) ---------------------------------------
# DEM work per particle-step on one core, all DEM stages in (force pass, mapping, stencils,
# interpolation, rebuilds): Scene B 3 mm (48,128 particles) in process on 2 threads,
# master_dem_do_step 13.69 s for 2,000 DEM steps -> 7.0e6 particle-steps/s, 3.5e6 a core.
R1 = 3.5e6
# Share of that work in the contact jobs (what a rank repeats for its ghost chunk): force pass
# 12.05 s of 13.69 s.
CONTACT_SHARE = 0.88
# Bytes a rank sends a neighbour per DEM step per ghost particle (x, v, w, T): 60,200 B for
# the 752 particles of one Scene B 3 mm chunk (mpirun -n 2 traffic line).
GHOST_BYTES = 80.0
# Neighbour-list rebuild on the ranks: 0.43 s for 13 rebuilds of 24,064 particles per rank
# (mpirun -n 2, Scene B 3 mm, 2,000 DEM steps: one rebuild every 154 DEM steps).
REBUILD_PER_PARTICLE = 0.43 / 13 / 24064
STEPS_PER_REBUILD = 154.0
# Bytes per particle a rebuild moves between ranks (records of the particles that change
# rank or are ghosts: state, gas at the particle, old entries).
RECORD_BYTES = 250.0
# Gas step on rank 0, one thread, per cell per communication step: 0.507 s for 200 steps of
# 4,800 cells (mpirun -n 2 run above).
GAS_PER_CELL = 0.507 / 200 / 4800
# Thread efficiency inside a rank (hotbed bench dem, 1 -> 2 threads: 1.94x-2.00x).
THREAD_EFF = 0.95
DEM_STEPS_PER_COMM = 10

# --- Assumed network ---------------------------------------------------------------------
# One node (8 cores): shared memory. Several nodes: an InfiniBand HDR-class fabric.
NET = {
    "node": dict(alpha=0.5e-6, beta=10e9),
    "fabric": dict(alpha=2.0e-6, beta=12e9),
}
CORES_PER_NODE = 8


def chunks(n, n_layer):
    """Chunk count and length as neighbour::chunk_starts cuts them: a chunk is longer than the
    longest pair (about 1.5 bin layers of particles, the Scene B 3 mm beds' measured 64
    chunks of 752 for 460 particles per layer) and at least 512."""
    span = 1.5 * n_layer
    most = int(n // max(span + 1, 512))
    m = 1 if most <= 1 else 2 if most <= 3 else most - most % 4
    return m, n / m


def per_comm_step(case, cores):
    """Seconds per communication step (10 DEM steps and one gas step) on `cores` cores."""
    n, cells = case["n"], case["cells"]
    m, c = chunks(n, case["n_layer"])
    net = NET["node" if cores <= CORES_PER_NODE else "fabric"]
    a, b = net["alpha"], net["beta"]
    # Slabs: a rank needs at least one chunk; more cores become threads of the ranks.
    ranks = min(cores, m)
    threads = cores // ranks
    eff = THREAD_EFF ** math.log2(threads) if threads > 1 else 1.0
    rate = R1 * threads * eff
    own = math.ceil(m / ranks) * c
    ghost_job = (c * CONTACT_SHARE) if ranks > 1 else 0.0
    lg = math.log2(ranks) if ranks > 1 else 0.0
    dem = (own + ghost_job) / rate
    halo = (2 * (a + GHOST_BYTES * c / b)) if ranks > 1 else 0.0
    reduce = lg * a  # one reduction per DEM step (the stop request rides on it)
    rebuild = (own + 2 * c) * REBUILD_PER_PARTICLE / (threads * eff) / STEPS_PER_REBUILD
    rebuild += (7 * lg * a + ranks * a + 2 * c * RECORD_BYTES / b) / STEPS_PER_REBUILD if ranks > 1 else 0.0
    step = dem + halo + reduce + rebuild
    # Per communication step: the gas on rank 0 (its threads too), the gas fields out and the
    # coupling sums in (7 values a cell), while the other ranks wait.
    gas = cells * GAS_PER_CELL / (threads * eff)
    exchange = (lg * (a + 56 * cells / b) + ranks * a + 56 * cells / b) if ranks > 1 else 0.0
    total = DEM_STEPS_PER_COMM * step + gas + exchange
    parts = dict(
        ranks=ranks,
        threads=threads,
        dem=DEM_STEPS_PER_COMM * dem,
        comm=DEM_STEPS_PER_COMM * (halo + reduce) + exchange,
        rebuild=DEM_STEPS_PER_COMM * rebuild,
        gas=gas,
    )
    return total, parts


CASES = [
    # 1 mm Scene B: 722k particles in 0.21 x 0.01 m, bed about 0.30 m at rest, bins of
    # 1.15 mm: about 2,770 particles a bin layer; 30 x 2 x 80 cells; 0.6 s = 24,000 steps.
    dict(name="Scene B 1 mm (722k particles, 4,800 cells)", n=722_000, n_layer=2770,
         cells=4800, steps=24_000, what="the 0.6 s run"),
    # A 3-D bed: 0.3 x 0.3 m, 2 mm glass, 10^7 particles (0.78 m at rest), bins of 2.3 mm:
    # about 29,500 particles a layer; cells of 10 mm (5 d) over 1.56 m: 30 x 30 x 156.
    dict(name="3-D bed (10^7 particles, 140k cells)", n=10_000_000, n_layer=29_500,
         cells=140_400, steps=40_000, what="1 s simulated"),
]

if __name__ == "__main__":
    for case in CASES:
        m, c = chunks(case["n"], case["n_layer"])
        print(f"{case['name']}: {m} chunks of {c:,.0f} particles")
        t1, _ = per_comm_step(case, 1)
        print("  cores  ranks x threads  s/comm step  speedup  efficiency  "
              f"{case['what']}  shares: DEM / comm / rebuild / gas")
        for cores in [1, 8, 64, 512]:
            t, p = per_comm_step(case, cores)
            wall = t * case["steps"]
            print(f"  {cores:5d}  {p['ranks']:5d} x {p['threads']:<7d}  {t:11.4f}  {t1 / t:7.1f}"
                  f"  {t1 / t / cores:10.1%}  {wall / 3600:7.2f} h"
                  f"  {p['dem'] / t:.0%} / {p['comm'] / t:.0%} / {p['rebuild'] / t:.0%}"
                  f" / {p['gas'] / t:.0%}")
