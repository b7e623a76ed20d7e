#!/usr/bin/env bash
# LIGGGHTS 3.8 peer benchmark for the hotbed DEM (see README.md).
#
# For each bed size N: time LIGGGHTS on 1 and 2 MPI processes and `hotbed bench dem` on 1 and 2
# threads, on the same dense settled bed of 2 mm glass, and print particle-steps/s side by side.
#
# Env knobs (defaults in brackets):
#   SIZES ["50000 130000"]  STEPS [3000]  PROCS ["1 2"]
#   REPEAT [2]         rounds; each round times both codes on every P back to back (LIGGGHTS first in
#                      odd rounds, hotbed first in even ones). The table gives each code's best of the
#                      rounds and the median [min-max] of the rounds' own ratios hotbed / LIGGGHTS: the
#                      host's speed drifts by 10-20 % over minutes, and a ratio of two runs a minute
#                      apart drifts less than two bests taken at different times
#   WORK  [bench/liggghts/out]  (beds, logs)
#   BED_SOURCE [auto]  auto: the bed hotbed's bench uses, exported as a LIGGGHTS data file when the
#                      CLI offers it, else LIGGGHTS settles its own (in.settle);
#                      liggghts: always in.settle;  hotbed: require the hotbed export
#   SKIP_HOTBED [0]    1: LIGGGHTS only
#   INTEGRATORS ["velocity_verlet euler"]  hotbed integrators to time, one table row each
#                      (velocity_verlet is what LIGGGHTS's fix nve/sphere does; euler is the seed's
#                      scheme and hotbed's default); an entry INTEGRATOR+TANGENTIAL also sets
#                      hotbed's tangential model, e.g. velocity_verlet+liggghts_history: the model
#                      LIGGGHTS runs here (contact.in: tangential history), against hotbed's
#                      default rescaled spring
#   HOTBED [cargo run --release --quiet --]   e.g. HOTBED=target/release/hotbed
#   PIN [0]            1: run the 1-thread / 1-rank timings pinned to CPU 0 (taskset), both codes
#                      (on a 2-vCPU AMD EPYC VM interleaved pinned and free runs were the same within
#                      the host's drift)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
SIZES="${SIZES:-50000 130000}"
STEPS="${STEPS:-3000}"
REPEAT="${REPEAT:-2}"
PROCS="${PROCS:-1 2}"
PIN="${PIN:-0}"
WORK="${WORK:-$here/out}"
BED_SOURCE="${BED_SOURCE:-auto}"
SKIP_HOTBED="${SKIP_HOTBED:-0}"
INTEGRATORS="${INTEGRATORS:-velocity_verlet euler}"
# Settling in.settle: 0.15 s damped (x N/50000) + 0.05 s undamped at dt 1e-5.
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
cp "$here/params.in" "$here/contact.in" "$here/in.settle" "$here/in.relax" "$here/in.bench" "$WORK/"
cd "$WORK"

# HOTBED: how to call the hotbed CLI (default: cargo run --release in the repository root).
# PIN_NOW: a command prefix from `pinned` (see PIN), empty for none.
hotbed() {
    local pre
    read -r -a pre <<<"${PIN_NOW:-}"
    if [ -n "${HOTBED:-}" ]; then "${pre[@]}" $HOTBED "$@"; else (cd "$root" && "${pre[@]}" cargo run --release --quiet -- "$@"); fi
}

hotbed_can() { # hotbed_can <flag>: does `hotbed bench dem --help` list this flag?
    [ "$SKIP_HOTBED" = 1 ] && return 1
    hotbed bench dem --help 2>/dev/null | grep -q -- "$1"
}

# make_bed N: print the bed file to time (2 atom types: 1 glass, 2 wall material). Preferred: the very
# bed hotbed's bench times, exported by `hotbed bench dem --liggghts-data DIR` (DIR/bed_N.data);
# otherwise one settled by LIGGGHTS (liggghts_bed_N.data). Existing files are reused.
make_bed() {
    local n=$1 bed="bed_$1.data" own="liggghts_bed_$1.data" cache="${TMPDIR:-/tmp}/hotbed_dem_bench_$1.dat"
    if [ "$BED_SOURCE" != liggghts ] && { [ -s "$bed" ] || [ -s "$cache" ] || hotbed_can --liggghts-data; }; then
        if [ ! -s "$bed" ] && [ -s "$cache" ]; then
            # hotbed's bench caches its settled bed (src/dem/bed.rs text format, version 1: "hotbed-bed 1",
            # "count N", "# id x y z vx vy vz wx wy wz diameter density temperature fixed"); convert it.
            echo "# bed $n: converted from hotbed's cached bench bed $cache" >&2
            awk -v H=0.6 'NR==1 && $1!="hotbed-bed" {exit 1} /^#/ || NR<=2 {next}
                {n++; line[n]=sprintf("%d 1 %s %s %s %s %s", $1+1, $11, $12, $2, $3, $4)}
                END {print "LIGGGHTS data file converted from a hotbed bench bed\n"; print n " atoms\n2 atom types\n";
                     print "0 0.21 xlo xhi\n0 0.015 ylo yhi\n0 " H " zlo zhi\n\nAtoms\n";
                     for (i=1;i<=n;i++) print line[i]}' "$cache" > "$bed" || { rm -f "$bed"; die "cannot read $cache"; }
        fi
        if [ ! -s "$bed" ]; then
            echo "# bed $n: exported by hotbed bench dem --liggghts-data" >&2
            hotbed bench dem --particles "$n" --threads 1 --steps 1 --liggghts-data "$WORK" >&2
            [ -s "$bed" ] || die "hotbed bench dem --liggghts-data did not write $WORK/$bed"
            # Walls use atom type 2 in contact.in; hotbed's one-type file gets a second (empty) type.
            sed -i 's/^\([[:space:]]*\)1 atom types/\12 atom types/' "$bed"
        fi
        echo "$bed"
    elif [ "$BED_SOURCE" = hotbed ]; then
        die "BED_SOURCE=hotbed but 'hotbed bench dem --help' lists no --liggghts-data option"
    else
        if [ ! -s "$own" ]; then
            # The damped fall takes longer for a taller column: scale the damped phase with N.
            local settle=$(( SETTLE_STEPS * n / 50000 > SETTLE_STEPS ? SETTLE_STEPS * n / 50000 : SETTLE_STEPS ))
            echo "# bed $n: settling in LIGGGHTS (in.settle, $settle + $RELAX_STEPS steps of 1e-5 s, 2 procs)" >&2
            "${MPIRUN[@]}" -np 2 liggghts -var N "$n" -var out "$own" -var settle_steps "$settle" \
                -var relax_steps "$RELAX_STEPS" -in in.settle -log "settle_$n.log" -screen none >/dev/null
            [ -s "$own" ] || die "settling N=$n failed, see $WORK/settle_$n.log"
            # rms speed from the last thermo line (KE [J], particle mass 1.0581e-5 kg).
            awk -v n="$n" '$1 ~ /^[0-9]+$/ && $2 == n {ke=$3} END {v=sqrt(2*ke/(n*1.0581e-5));
                printf "# bed %d: final rms speed %.2g m/s%s\n", n, v, (v > 0.01 ? " (NOT settled: rerun with in.relax or larger SETTLE_STEPS)" : "")}' \
                "settle_$n.log" >&2
        fi
        echo "$own"
    fi
}

# pinned T: the command prefix that pins a T-thread run (PIN=1 and T=1: CPU 0; else nothing).
pinned() {
    if [ "$PIN" = 1 ] && [ "$1" = 1 ]; then echo "taskset -c 0"; fi
}

# liggghts_rate N P BED R: particle-steps/s of one run (round R) of in.bench on P ranks.
liggghts_rate() {
    local n=$1 p=$2 bedfile=$3 r=$4 log line t atoms steps rate builds coord cpu cpurate
    local pin
    read -r -a pin <<<"$(pinned "$p")"
    log="bench_${n}_np${p}_r${r}.log"
    # bash `time` reports the CPU of all ranks (children of mpirun): a load-insensitive cross-check.
    cpu=$( { TIMEFORMAT='%U %S'; time "${pin[@]}" "${MPIRUN[@]}" -np "$p" liggghts -var bed "$bedfile" \
        -var steps "$STEPS" -in in.bench -log "$log" -screen none >/dev/null; } 2>&1 ) \
        || die "liggghts failed, see $WORK/$log"
    # "Loop time of X on P procs for S steps with N atoms" of the timed run (not the warm-up / run 0).
    line=$(grep "^Loop time of .* for $STEPS steps" "$log" | tail -n 1)
    [ -n "$line" ] || die "no 'Loop time' line in $WORK/$log"
    t=$(awk '{print $4}' <<<"$line"); steps=$(awk '{print $9}' <<<"$line"); atoms=$(awk '{print $12}' <<<"$line")
    rate=$(awk -v a="$atoms" -v s="$steps" -v t="$t" 'BEGIN{printf "%.0f", a*s/t}')
    builds=$(grep '^Neighbor list builds' "$log" | sed -n 2p | awk '{print $5}')
    coord=$(grep '^bed: coordination' "$log" | awk '{print $3}')
    # CPU-based rate: N (S + 100 warm-up) / (CPU of all ranks / P); includes read_data, so a lower bound.
    cpurate=$(awk -v a="$atoms" -v s="$steps" -v c="$(tail -n 1 <<<"$cpu")" -v p="$p" \
        'BEGIN{split(c, u, " "); printf "%.0f", a*(s+100)/((u[1]+u[2])/p)}')
    echo "#   liggghts N=$atoms np=$p run $r: $steps steps in $t s -> $rate particle-steps/s (CPU-based $cpurate), $builds rebuilds, coordination $coord ($(uptime | sed 's/.*load/load/'))" >&2
    echo "$rate"
}

# hotbed_rate N T G R: particle-steps/s of one run (round R) of `hotbed bench dem` with integrator
# G, or "-" when unavailable. Parses the print_bench table row "particles threads time p-steps/s ..."
# (4th column).
hotbed_rate() {
    local n=$1 t=$2 g=$3 r=$4 out row rate
    hotbed_can --particles || { echo "-"; return 0; }
    local flag=() pin_now tang=""
    case "$g" in *+*) tang=${g#*+}; g=${g%%+*} ;; esac
    hotbed_can --integrator && flag=(--integrator "$g")
    # This script times its own peer: no host-ceiling run beside each 2-thread one.
    hotbed_can --no-ceiling && flag+=(--no-ceiling)
    if [ -n "$tang" ]; then
        hotbed_can --tangential || { echo "# hotbed bench dem has no --tangential" >&2; echo "-"; return 0; }
        flag+=(--tangential "$tang")
    fi
    pin_now=$(pinned "$t")
    out=$(PIN_NOW="$pin_now" hotbed bench dem --particles "$n" --threads "$t" --steps "$STEPS" "${flag[@]}" 2>&1) \
        || { echo "# hotbed bench dem failed: $out" >&2; echo "-"; return 0; }
    row=$(grep -E '^[[:space:]]*[0-9]+[[:space:]]+[0-9]+[[:space:]]+[0-9.]+[[:space:]]+[0-9.]+([eE][+-]?[0-9]+)?' <<<"$out" | tail -n 1)
    rate=$(awk '{printf "%.0f", $4}' <<<"$row")
    [ -n "$row" ] && [ -n "$rate" ] || { echo "# cannot parse hotbed output: $out" >&2; echo "-"; return 0; }
    echo "#   hotbed ($g${tang:++$tang}): $row  (run $r, $(uptime | sed 's/.*load/load/'))" >&2
    echo "$rate"
}

ratio() { awk -v a="$1" -v b="$2" 'BEGIN{ if (a=="-"||b=="-"||b==0) print "-"; else printf "%.2f", a/b }'; }
# best: the largest number of the lines on stdin ("-" if none is a number).
best() { awk '$1 != "-" {if (!n || $1 > b) b = $1; n++} END {if (n) print b; else print "-"}'; }
# paired: median [min-max] of the ratios A/B of the lines "A B" on stdin ("-" if no line has both).
paired() {
    awk '$1 != "-" && $2 != "-" && $2 > 0 {r[++n] = $1 / $2}
        END {if (!n) {print "-"; exit}
             for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (r[j] < r[i]) {t = r[i]; r[i] = r[j]; r[j] = t}
             m = (n % 2) ? r[(n + 1) / 2] : (r[n / 2] + r[n / 2 + 1]) / 2
             printf "%.2f [%.2f-%.2f]", m, r[1], r[n]}'
}

# One line per round of the current size: LIGGGHTS on P ranks (lig_rounds P), hotbed with G on
# P threads (hb_rounds G P), and their paired ratio (pair_ratio G P).
lig_rounds() { local r; for r in $(seq "$REPEAT"); do echo "${L[$1,$r]:--}"; done; }
hb_rounds() { local r; for r in $(seq "$REPEAT"); do echo "${Hb[$1,$2,$r]:--}"; done; }
pair_ratio() { paste -d ' ' <(hb_rounds "$1" "$2") <(lig_rounds "$2") | paired; }

if [ "$SKIP_HOTBED" != 1 ] && ! hotbed_can --particles; then
    echo "# NOTE: 'hotbed bench dem --particles N --threads T --steps S' not available yet; hotbed columns are '-'" >&2
fi
echo "# $(uptime)" >&2
rows=()
for n in $SIZES; do
    bedfile=$(make_bed "$n")
    echo "# N=$n: timing on $bedfile" >&2
    declare -A L=() Hb=()
    # Rounds of both codes back to back on every P, the order swapped each round, so that a
    # change in the machine's load hits both codes alike.
    for r in $(seq "$REPEAT"); do
        order="liggghts hotbed"
        [ $((r % 2)) = 0 ] && order="hotbed liggghts"
        for p in $PROCS; do
            for code in $order; do
                if [ "$code" = liggghts ]; then
                    L[$p,$r]=$(liggghts_rate "$n" "$p" "$bedfile" "$r")
                else
                    for g in $INTEGRATORS; do Hb[$g,$p,$r]=$(hotbed_rate "$n" "$p" "$g" "$r"); done
                fi
            done
        done
    done
    declare -A B=()
    for p in $PROCS; do
        B[L,$p]=$(lig_rounds "$p" | best)
        for g in $INTEGRATORS; do B[$g,$p]=$(hb_rounds "$g" "$p" | best); done
    done
    for g in $INTEGRATORS; do
        rows+=("$(printf '%8s | %12s %12s %6s | %-15s %12s %12s %6s | %7s %7s | %18s %18s' "$n" \
            "${B[L,1]:--}" "${B[L,2]:--}" "$(ratio "${B[L,2]:--}" "${B[L,1]:--}")" "$g" \
            "${B[$g,1]:--}" "${B[$g,2]:--}" "$(ratio "${B[$g,2]:--}" "${B[$g,1]:--}")" \
            "$(ratio "${B[$g,1]:--}" "${B[L,1]:--}")" "$(ratio "${B[$g,2]:--}" "${B[L,2]:--}")" \
            "$(pair_ratio "$g" 1)" "$(pair_ratio "$g" 2)")")
    done
    unset L Hb B
done
echo "# $(uptime)" >&2
echo
echo "particle-steps/s, best of $REPEAT rounds, $STEPS steps, dt 2.5e-6 s (LIGGGHTS: MPI ranks; hotbed: threads)$( [ "$PIN" = 1 ] && echo ", 1 thread / 1 rank pinned to CPU 0")"
echo "paired hb/L: median [min-max] over the rounds of each round's own ratio (both codes back to back)"
printf '%8s | %12s %12s %6s | %-15s %12s %12s %6s | %7s %7s | %18s %18s\n' N "LIGGGHTS 1" "LIGGGHTS 2" "1->2" "hotbed integr." "hotbed 1" "hotbed 2" "1->2" "hb/L 1" "hb/L 2" "paired hb/L 1" "paired hb/L 2"
for row in "${rows[@]}"; do echo "$row"; done
