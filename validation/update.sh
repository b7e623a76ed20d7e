#!/usr/bin/env bash
# Copy the small result files of a campaign's runs into validation/runs (series, summary,
# snapshot PNGs; no VTK, no checkpoints) and regenerate the tables and figures.
#   bash validation/update.sh [CAMPAIGN_DIR]     (default ~/.cache/hotbed/campaign; run it once per
#   campaign folder)
set -euo pipefail
cd "$(dirname "$0")/.."
CAMP=${1:-$HOME/.cache/hotbed/campaign}
for d in "$CAMP"/scene_b_*; do
  # A run still in its first invocation has no summary.json yet: left out until it stops.
  [ -f "$d/series.csv" ] && [ -f "$d/summary.json" ] || continue
  n=$(basename "$d"); mkdir -p "validation/runs/$n"
  cp "$d/series.csv" "validation/runs/$n/"
  for f in summary.json porosity_snapshots.png gas_temperature_snapshots.png \
           particle_temperature_snapshots.png gas_velocity_snapshots.png; do
    [ -f "$d/$f" ] && cp "$d/$f" "validation/runs/$n/"
  done
done
# One campaign state per campaign folder: ~/.cache/hotbed/campaign's as campaign.json, another's
# (e.g. campaign2) as campaign-campaign2.json.
name=$(basename "$CAMP"); dst=campaign.json
[ "$name" = campaign ] || dst="campaign-$name.json"
[ -f "$CAMP/campaign.json" ] && cp "$CAMP/campaign.json" "validation/runs/$dst"
./target/release/hotbed validate validation/runs --out validation
# Where the injected gas goes (validation/gas_balance.csv), from the gas VTK frames that stay in
# the campaign folder; needs numpy (the .venv that .ci/run makes has it).
py=.venv/bin/python
runs=()
for d in "$CAMP"/scene_b_*; do ls "$d"/vtk/gas_*.vtk >/dev/null 2>&1 && runs+=("$d"); done
if [ ${#runs[@]} -gt 0 ] && [ -x "$py" ] && "$py" -c 'import numpy' 2>/dev/null; then
  "$py" validation/gas_balance.py validation/gas_balance.csv "${runs[@]}" > /dev/null
  echo "wrote validation/gas_balance.csv"
fi
