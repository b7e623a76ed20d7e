#!/usr/bin/env bash
# Where a DEM step's time goes, counted rather than timed: instructions, data references and
# simulated cache misses per particle-step of hotbed's force pass (contacts, walls, gravity and
# the fused integration: DemSolver::forces_then_with) and of LIGGGHTS 3.8's time loop
# (Verlet::run: pair, walls, gravity, nve/sphere), on the same settled bed, side by side, under
# valgrind's callgrind. This VM exposes no hardware counters (perf stat shows none), so the
# cache figures are callgrind's simulation of the host's D1 and last-level caches. Valgrind
# emulates no AVX-512, so hotbed runs (and this counts) its scalar contact path, not the lanes
# of src/dem/batch.rs (same bits; `hotbed bench dem --contacts both` times the two).
#
#   bench/liggghts/instructions.sh            # N=50000 STEPS=40: about 5 minutes
#   N=130000 STEPS=20 bench/liggghts/instructions.sh
#
# Needs valgrind and liggghts (apt-get install -y valgrind liggghts openmpi-bin) and a release
# build (HOTBED, default target/release/hotbed).
# Counted steps: hotbed's bench runs 2 warm-up communication steps of 10 DEM steps, then STEPS
# rounded up to whole communication steps (src/dem/bench.rs); in.bench runs 100 warm-up steps
# then STEPS. Both integrate with velocity Verlet (LIGGGHTS's nve/sphere).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
N="${N:-50000}"
STEPS="${STEPS:-40}"
HOTBED="${HOTBED:-$root/target/release/hotbed}"
WORK="${WORK:-$here/out}"
die() { echo "instructions.sh: $*" >&2; exit 1; }
command -v valgrind >/dev/null || die "valgrind not found (apt-get install -y valgrind)"
command -v liggghts >/dev/null || die "liggghts not found (apt-get install -y liggghts openmpi-bin)"
[ -x "$HOTBED" ] || die "no hotbed binary at $HOTBED (cargo build --release, or set HOTBED)"
mkdir -p "$WORK"
cp "$here/params.in" "$here/contact.in" "$here/in.bench" "$WORK/"
cd "$WORK"

bed="bed_$N.data"
if [ ! -s "$bed" ]; then
    RAYON_NUM_THREADS=1 "$HOTBED" bench dem --particles "$N" --threads 1 --steps 1 --liggghts-data "$WORK" >&2
    [ -s "$bed" ] || die "hotbed bench dem --liggghts-data did not write $WORK/$bed"
    sed -i 's/^\([[:space:]]*\)1 atom types/\12 atom types/' "$bed"
fi

# summary FILE KEY: the number after "KEY" in a valgrind summary (commas dropped).
summary() { grep -E "== $2" "$1" | head -n 1 | sed -E 's/.*: *([0-9,]+).*/\1/' | tr -d ,; }

echo "# hotbed under callgrind ($N particles, $STEPS steps + 20 warm-up)" >&2
RAYON_NUM_THREADS=1 valgrind --tool=callgrind --cache-sim=yes \
    --toggle-collect='*forces_then_with*' --callgrind-out-file=cg_hotbed.out \
    "$HOTBED" bench dem --particles "$N" --threads 1 --steps "$STEPS" \
    --integrator velocity_verlet > cg_hotbed.stdout 2> cg_hotbed.txt \
    || die "hotbed under valgrind failed, see $WORK/cg_hotbed.txt"
n_h=$(awk '$1 ~ /^[0-9]+$/ && NF > 5 {n = $1} END {print n}' cg_hotbed.stdout)
steps_h=$(( 20 + (STEPS + 9) / 10 * 10 ))

echo "# LIGGGHTS under callgrind ($STEPS steps + 100 warm-up)" >&2
valgrind --tool=callgrind --cache-sim=yes \
    --toggle-collect='LAMMPS_NS::Verlet::run*' --callgrind-out-file=cg_liggghts.out \
    liggghts -var bed "$bed" -var steps "$STEPS" -in in.bench -log cg_liggghts.log -screen none \
    > /dev/null 2> cg_liggghts.txt || die "liggghts under valgrind failed, see $WORK/cg_liggghts.txt"
n_l=$(grep "^Loop time of .* for $STEPS steps" cg_liggghts.log | tail -n 1 | awk '{print $12}')
steps_l=$(( 100 + STEPS ))

printf '%-34s %14s %14s %10s\n' "per particle-step" "hotbed" "LIGGGHTS" "ratio"
for k in "I   refs" "D   refs" "D1  misses" "LLd misses"; do
    h=$(summary cg_hotbed.txt "$k"); l=$(summary cg_liggghts.txt "$k")
    awk -v k="$k" -v h="$h" -v l="$l" -v nh="$n_h" -v sh="$steps_h" -v nl="$n_l" -v sl="$steps_l" \
        'BEGIN {a = h / (nh * sh); b = l / (nl * sl);
                printf "%-34s %14.4g %14.4g %10s\n", k, a, b, (a > 0 && b > 0 ? sprintf("%.2fx", b / a) : "-")}'
done
echo "(instructions: I refs; data references: D refs; callgrind's D1 and last-level misses, simulated)"
