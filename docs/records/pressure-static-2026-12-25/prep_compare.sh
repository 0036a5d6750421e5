#!/usr/bin/env bash
# Pi with and without the preparation flow before the final FIRE relaxation, same placements.
set -euo pipefail
# Usage: docs/records/pressure-static-2026-12-25/prep_compare.sh (from the repository root; writes into the current folder)
worker=${JAMFLOW_WORKER:-build/worker/jamflow-worker}  # from the repository root
for H in 50; do for phi0 in 0.83 0.84 0.86; do for seed in 1 2 3; do
  for prep in false true; do
    name="H${H}_phi${phi0}_s${seed}_prep${prep}"
    echo "{\"phi0\": $phi0, \"H\": $H, \"L\": 100, \"f\": 0, \"seed\": $seed, \"stop\": {\"rule\": \"static\", \"prepare\": $prep}}" > "$name.scene.json"
    nice "$worker" run "$name.scene.json" --out "$name.result.json" 2>/dev/null
  done
done; done; done
echo finished
