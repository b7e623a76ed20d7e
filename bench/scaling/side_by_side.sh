#!/bin/bash
# Two threads against two MPI ranks (one thread each), alternated, 3 rounds: wall times, stage
# times and whether series.csv is the same. Needs target/release/hotbed (cargo build --release)
# and target/mpi/release/hotbed (cargo build --release --features mpi --target-dir target/mpi).
# Usage: bench/scaling/side_by_side.sh [SCENE] [T_END]   (default: Scene B 3 mm, 200 macro steps)
cd "$(dirname "$0")/../.."
S=${1:-scene_b_d3_t900_f17.55}; T=${2:-0.005}
for r in 1 2 3; do
  rm -rf /tmp/side/t /tmp/side/m; mkdir -p /tmp/side
  RAYON_NUM_THREADS=2 ./target/release/hotbed run $S --in-process --t-end $T --out /tmp/side/t >/dev/null 2>&1
  mpirun --allow-run-as-root --oversubscribe -n 2 -x RAYON_NUM_THREADS=1 ./target/mpi/release/hotbed run $S --in-process --t-end $T --out /tmp/side/m 2>&1 | grep "mpi:" > /tmp/side/traffic.txt
  python3 - <<'PY'
import json
t=json.load(open('/tmp/side/t/summary.json')); m=json.load(open('/tmp/side/m/summary.json'))
st=lambda d,k: d['stages'][k]['seconds']
same=open('/tmp/side/t/series.csv').read()==open('/tmp/side/m/series.csv').read()
print("threads %.2f s, ranks %.2f s, ranks/threads %.3f, series equal %s; force %.2f/%.2f rebuild %.2f/%.2f coupling %.2f/%.2f stencils %.2f/%.2f gas %.2f/%.2f" % (
 t['wall_seconds'], m['wall_seconds'], m['wall_seconds']/t['wall_seconds'], same,
 st(t,'dem_force_pass'), st(m,'dem_force_pass'), st(t,'dem_neighbour_rebuild'), st(m,'dem_neighbour_rebuild'),
 st(t,'dem_coupling_fields'), st(m,'dem_coupling_fields'), st(t,'dem_kernel_stencils'), st(m,'dem_kernel_stencils'), st(t,'gas_step'), st(m,'gas_step')))
PY
  cat /tmp/side/traffic.txt
done
