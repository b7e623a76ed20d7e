#!/usr/bin/env bash
# LIGGGHTS 3.8 peer benchmark for the hotbed DEM (see README.md).
#
# For each bed size N: time LIGGGHTS on 1 and 2 MPI processes and `hotbed bench dem` on 1 and 2
# threads, on the same dense settled bed of 2 mm glass, and print particle-steps/s side by side.
#
# Env knobs (defaults in brackets):
#   SIZES ["50000 130000"]  STEPS [3000]  REPEAT [2] (best of REPEAT)  PROCS ["1 2"]
#   WORK  [bench/liggghts/out]  (beds, logs)
#   BED_SOURCE [auto]  auto: the bed hotbed's bench uses, exported as a LIGGGHTS data file when the
#                      CLI offers it, else LIGGGHTS settles its own (in.settle);
#                      liggghts: always in.settle;  hotbed: require the hotbed export
#   SKIP_HOTBED [0]    1: LIGGGHTS only
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
SIZES="${SIZES:-50000 130000}"
STEPS="${STEPS:-3000}"
REPEAT="${REPEAT:-2}"
PROCS="${PROCS:-1 2}"
WORK="${WORK:-$here/out}"
BED_SOURCE="${BED_SOURCE:-auto}"
SKIP_HOTBED="${SKIP_HOTBED:-0}"
# Settling in.settle: 0.15 s damped + 0.05 s undamped at dt 1e-5.
SETTLE_STEPS="${SETTLE_STEPS:-15000}"
RELAX_STEPS="${RELAX_STEPS:-5000}"

die() { echo "run.sh: $*" >&2; exit 1; }

if ! command -v liggghts >/dev/null 2>&1; then
    die "liggghts not found. Install LIGGGHTS 3.8 (Debian/Ubuntu): apt-get update && apt-get install -y liggghts openmpi-bin"
fi
if ! command -v mpirun >/dev/null 2>&1; then
    die "mpirun not found (the Debian liggghts binary is an MPI build). Install: apt-get install -y openmpi-bin"
fi
# LIGGGHTS 3.x parallelises by MPI domain decomposition only (no OpenMP): "2 threads" = 2 MPI ranks.
MPIRUN=(mpirun --oversubscribe --bind-to none)
if [ "$(id -u)" = 0 ]; then MPIRUN+=(--allow-run-as-root); fi

mkdir -p "$WORK"
cp "$here/params.in" "$here/contact.in" "$here/in.settle" "$here/in.bench" "$WORK/"
cd "$WORK"

hotbed() { (cd "$root" && cargo run --release --quiet -- "$@"); }

hotbed_can() { # hotbed_can <flag>: does `hotbed bench dem --help` list this flag?
    [ "$SKIP_HOTBED" = 1 ] && return 1
    hotbed bench dem --help 2>/dev/null | grep -q -- "$1"
}

# The hotbed flag that writes the bench bed as a LIGGGHTS data file (src/dem/bench.rs
# write_liggghts_data): the first `--...liggghts...` or `--write-bed` option `hotbed bench dem --help` lists.
hotbed_bed_flag() {
    [ "$SKIP_HOTBED" = 1 ] && return 1
    hotbed bench dem --help 2>/dev/null | grep -o -E -- '--[a-z-]*(liggghts|write-bed)[a-z-]*' | head -n 1
}

# make_bed N: produce bed_N.data (2 atom types: 1 glass, 2 wall material).
make_bed() {
    local n=$1 bed="bed_$1.data" flag=""
    [ -s "$bed" ] && return 0
    if [ "$BED_SOURCE" != liggghts ]; then flag=$(hotbed_bed_flag || true); fi
    if [ -n "$flag" ]; then
        echo "# bed $n: written by hotbed bench dem $flag" >&2
        hotbed bench dem --particles "$n" --threads 1 --steps 0 "$flag" "$WORK/$bed" >&2
        [ -s "$bed" ] || die "hotbed bench dem $flag did not write $WORK/$bed"
        # Walls use atom type 2 in contact.in; a one-type file gets a second (empty) type.
        sed -i 's/^\([[:space:]]*\)1 atom types/\12 atom types/' "$bed"
    elif [ "$BED_SOURCE" = hotbed ]; then
        die "BED_SOURCE=hotbed but 'hotbed bench dem --help' lists no LIGGGHTS-export option"
    else
        echo "# bed $n: settling in LIGGGHTS (in.settle, $SETTLE_STEPS + $RELAX_STEPS steps, 2 procs)" >&2
        "${MPIRUN[@]}" -np 2 liggghts -var N "$n" -var out "$bed" -var settle_steps "$SETTLE_STEPS" \
            -var relax_steps "$RELAX_STEPS" -in in.settle -log "settle_$n.log" -screen none >/dev/null
        [ -s "$bed" ] || die "settling N=$n failed, see $WORK/settle_$n.log"
    fi
}

# liggghts_rate N P: best particle-steps/s over REPEAT runs of in.bench on P ranks.
liggghts_rate() {
    local n=$1 p=$2 best=0 r log line t atoms steps rate builds
    for r in $(seq "$REPEAT"); do
        log="bench_${n}_np${p}_r${r}.log"
        "${MPIRUN[@]}" -np "$p" liggghts -var bed "bed_$n.data" -var steps "$STEPS" -in in.bench \
            -log "$log" -screen none >/dev/null || die "liggghts failed, see $WORK/$log"
        # Last "Loop time of X on P procs for S steps with N atoms" = the timed run (first is warm-up).
        line=$(grep '^Loop time of' "$log" | tail -n 1)
        [ -n "$line" ] || die "no 'Loop time' line in $WORK/$log"
        t=$(awk '{print $4}' <<<"$line"); steps=$(awk '{print $9}' <<<"$line"); atoms=$(awk '{print $12}' <<<"$line")
        rate=$(awk -v a="$atoms" -v s="$steps" -v t="$t" 'BEGIN{printf "%.0f", a*s/t}')
        builds=$(grep '^Neighbor list builds' "$log" | tail -n 1 | awk '{print $5}')
        echo "#   liggghts N=$atoms np=$p run $r: $steps steps in $t s -> $rate particle-steps/s, $builds rebuilds ($(uptime | sed 's/.*load/load/'))" >&2
        best=$(awk -v a="$best" -v b="$rate" 'BEGIN{print (b>a)?b:a}')
    done
    echo "$best"
}

# hotbed_rate N T: best particle-steps/s of `hotbed bench dem`, or "-" when unavailable.
# Parses the print_bench table row "particles threads time p-steps/s ..." (4th column).
hotbed_rate() {
    local n=$1 t=$2 best=0 r out row rate
    hotbed_can --particles || { echo "-"; return 0; }
    for r in $(seq "$REPEAT"); do
        out=$(hotbed bench dem --particles "$n" --threads "$t" --steps "$STEPS" 2>&1) \
            || { echo "# hotbed bench dem failed: $out" >&2; echo "-"; return 0; }
        row=$(grep -E '^[[:space:]]*[0-9]+[[:space:]]+[0-9]+[[:space:]]+[0-9.]+[[:space:]]+[0-9.]+([eE][+-]?[0-9]+)?' <<<"$out" | tail -n 1)
        rate=$(awk '{printf "%.0f", $4}' <<<"$row")
        [ -n "$row" ] && [ -n "$rate" ] || { echo "# cannot parse hotbed output: $out" >&2; echo "-"; return 0; }
        echo "#   hotbed: $row  (run $r, $(uptime | sed 's/.*load/load/'))" >&2
        best=$(awk -v a="$best" -v b="$rate" 'BEGIN{print (b>a)?b:a}')
    done
    echo "$best"
}

ratio() { awk -v a="$1" -v b="$2" 'BEGIN{ if (a=="-"||b=="-"||b==0) print "-"; else printf "%.2f", a/b }'; }

if [ "$SKIP_HOTBED" != 1 ] && ! hotbed_can --particles; then
    echo "# NOTE: 'hotbed bench dem --particles N --threads T --steps S' not available yet; hotbed columns are '-'" >&2
fi
echo "# $(uptime)" >&2
rows=()
for n in $SIZES; do
    make_bed "$n"
    declare -A L=() Hb=()
    for p in $PROCS; do L[$p]=$(liggghts_rate "$n" "$p"); Hb[$p]=$(hotbed_rate "$n" "$p"); done
    rows+=("$(printf '%8s | %12s %12s %6s | %12s %12s %6s | %7s %7s' "$n" \
        "${L[1]:--}" "${L[2]:--}" "$(ratio "${L[2]:--}" "${L[1]:--}")" \
        "${Hb[1]:--}" "${Hb[2]:--}" "$(ratio "${Hb[2]:--}" "${Hb[1]:--}")" \
        "$(ratio "${Hb[1]:--}" "${L[1]:--}")" "$(ratio "${Hb[2]:--}" "${L[2]:--}")")")
    unset L Hb
done
echo "# $(uptime)" >&2
echo
echo "particle-steps/s, best of $REPEAT, $STEPS steps, dt 2.5e-6 s (LIGGGHTS: MPI ranks; hotbed: threads)"
printf '%8s | %12s %12s %6s | %12s %12s %6s | %7s %7s\n' N "LIGGGHTS 1" "LIGGGHTS 2" "1->2" "hotbed 1" "hotbed 2" "1->2" "hb/L 1" "hb/L 2"
for row in "${rows[@]}"; do echo "$row"; done
