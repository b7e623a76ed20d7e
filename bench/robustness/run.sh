#!/usr/bin/env bash
# Count how a hotbed binary handles the bad scene values of tests/scene_robustness.rs and
# non-ASCII preset names: refused at parse time naming key and value / refused otherwise
# (late, or an unrelated message) / accepted and run to the end / panic or abort / hang.
#
#   HOTBED_DUMP_BAD_SCENES=/tmp/bad cargo test --release --test scene_robustness every_bad
#   bash bench/robustness/run.sh target/release/hotbed /tmp/bad [timeout_s]
set -uo pipefail
BIN=$(realpath "$1"); DIR=$(realpath "$2"); T=${3:-60}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
clean=0; other=0; ran=0; panic=0; hang=0
classify() { # name rc stderr-file key value
  local name=$1 rc=$2 err=$3 key=$4 value=$5
  if [ "$rc" = 124 ]; then hang=$((hang+1)); echo "HANG   $name";
  elif [ "$rc" = 101 ] || [ "$rc" -ge 128 ] || grep -q "panicked" "$err"; then panic=$((panic+1)); echo "PANIC  $name rc=$rc: $(grep -m1 -o 'panicked.*' "$err")";
  elif [ "$rc" = 0 ]; then ran=$((ran+1)); echo "RAN    $name";
  elif grep -qF -- "$key" "$err" && grep -qF -- "$value" "$err"; then clean=$((clean+1)); echo "CLEAN  $name";
  else other=$((other+1)); echo "OTHER  $name: $(tail -c 300 "$err" | tr '\n' ' ')"; fi
}
while IFS=$'\t' read -r case key value; do
  [ "$case" = case ] && continue
  ( cd "$work" && timeout "$T" "$BIN" run "$DIR/$case.toml" --out "$work/$case" >/dev/null 2>"$work/$case.err" ); rc=$?
  classify "$case" "$rc" "$work/$case.err" "$key" "$value"
done < "$DIR/cases.tsv"
for name in scene_bé scene_b_dé scene_b_d2_t700_fé scene_b_ü scene_b_x9; do
  ( cd "$work" && timeout "$T" "$BIN" scene "$name" >/dev/null 2>"$work/p.err" ); rc=$?
  classify "preset:$name" "$rc" "$work/p.err" "$name" "$name"
done
echo "tried $((clean+other+ran+panic+hang)): clean error naming key and value $clean, other error $other, accepted and ran $ran, panic/abort $panic, hang (> ${T} s) $hang"
