#!/usr/bin/env bash
# The 1 mm Table 4 runs (900 K and 300 K at 17.55 kg/(m2 s)) in the background, across sessions:
#   bash validation/campaign_1mm.sh start    resume where it stopped (or start), nice 19 (its autogroup too), 2 threads
#   bash validation/campaign_1mm.sh status   what has run, and whether it is running now
#   bash validation/campaign_1mm.sh stop     SIGTERM: the run writes a final checkpoint, then exits
# Only the build that started a run can resume its checkpoints (the FMUs' saved states are tied to
# their build), so the campaign runs a copy of the binaries under $CACHE/bin/<commit>/ and records
# that folder in $OUT/binary. Where the folder holds no campaign yet, `start` builds the work tree
# (named after HEAD's commit) and copies it there first. Where the recorded copy is gone (a fresh machine with an old campaign folder),
# it refuses, rather than start over on top of runs that no build here can resume.
set -euo pipefail
cd "$(dirname "$0")/.."
CACHE=${HOTBED_HOME:-$HOME/.cache/hotbed}
OUT=${HOTBED_CAMPAIGN_OUT:-$CACHE/campaign7}
LOG=$CACHE/logs/$(basename "$OUT").log
ARGS=(campaign table4 --sizes 1 --fluxes 17.55 --temperatures 900,300 --out "$OUT")

# The run's own command line (ARGS, joined as the process shows it) tells it from other campaigns.
running() { pgrep -f -- "${ARGS[*]}" || true; }

binary() {
  if [ -f "$OUT/binary" ]; then
    local b
    b=$(cat "$OUT/binary")
    if [ ! -x "$b/hotbed" ]; then
      echo "campaign_1mm: $OUT/binary names $b, which holds no hotbed binary; the runs in $OUT" \
        "can only be resumed by that build. Move $OUT aside to start over." >&2
      exit 1
    fi
    echo "$b"
  elif ls -d "$OUT"/scene_b_* >/dev/null 2>&1; then
    echo "campaign_1mm: $OUT holds runs but no record of the build that made them ($OUT/binary);" \
      "write the folder of that build's hotbed and *.so into it, or move $OUT aside." >&2
    exit 1
  else
    local c b
    c=$(git rev-parse --short=7 HEAD)
    b=$CACHE/bin/$c
    cargo build --release --workspace >&2
    mkdir -p "$b" "$OUT"
    cp target/release/hotbed target/release/*.so "$b/"
    echo "$b" > "$OUT/binary"
    echo "$b"
  fi
}

case "${1:-status}" in
  start)
    p=$(running)
    if [ -n "$p" ]; then
      echo "campaign_1mm: already running (pid $p); log: $LOG"
      exit 0
    fi
    b=$(binary)
    mkdir -p "$(dirname "$LOG")"
    cd "$CACHE"
    # Nothing of this shell's stays open in the run (a pipe after `start` ends when it does).
    RAYON_NUM_THREADS=2 setsid nohup nice -n 19 "$b/hotbed" "${ARGS[@]}" >> "$LOG" 2>&1 < /dev/null &
    sleep 2
    p=$(running)
    # setsid puts the run in an autogroup of its own, where the scheduler (autogroup enabled, as
    # on Debian's kernels) weighs nice only within the group: against other work the run would
    # have nice 0. The group's own nice is what ranks it.
    for q in $p; do
      [ -w "/proc/$q/autogroup" ] && echo 19 > "/proc/$q/autogroup" 2>/dev/null || true
    done
    echo "campaign_1mm: started $b/hotbed (pid $p; $(cat "/proc/${p%% *}/autogroup" 2>/dev/null || echo "no autogroup")); log: $LOG"
    ;;
  stop)
    p=$(running)
    if [ -z "$p" ]; then
      echo "campaign_1mm: not running"
      exit 0
    fi
    # A run paused with SIGSTOP (while timing something) would not see the SIGTERM.
    kill -CONT $p
    kill -TERM $p
    # The run finishes its macro step and writes a final checkpoint (a few seconds at 1 mm).
    for _ in $(seq 120); do
      p=$(running)
      [ -z "$p" ] && break
      sleep 1
    done
    if [ -n "$p" ]; then
      echo "campaign_1mm: still running after 120 s (pid $p)" >&2
      exit 1
    fi
    tail -n 3 "$LOG"
    ;;
  status)
    if [ ! -f "$OUT/binary" ] && ! ls -d "$OUT"/scene_b_* >/dev/null 2>&1; then
      echo "campaign_1mm: no campaign in $OUT yet (\`start\` begins one)"
      exit 0
    fi
    b=$(binary)
    "$b/hotbed" "${ARGS[@]}" --status
    p=$(running)
    if [ -n "$p" ]; then
      echo "running (pid $p): $(grep '^progress' "$LOG" | tail -n 1)"
    else
      echo "not running"
    fi
    ;;
  *)
    echo "usage: bash validation/campaign_1mm.sh start|status|stop" >&2
    exit 2
    ;;
esac
