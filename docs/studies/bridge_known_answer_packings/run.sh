#!/usr/bin/env bash
# The scale bridge's known answer, each target evaluation the mean of two
# packings (docs/studies/bridge_known_answer.md, "Two packings per
# evaluation"). The q-only study's recordings and its journal's runs (the
# clay stage, the target runs on packings 1 and 2) are reused. From the
# repository root, after runs/setup.sh; runs, resumes or replays:
#   bash docs/studies/bridge_known_answer_packings/run.sh   # DEMCAL=path: another binary
set -euo pipefail
d=docs/studies/bridge_known_answer_packings
k=docs/studies/bridge_known_answer
resume=()
[ -f "$d/calibration/journal.csv" ] && resume=(--resume)
"${DEMCAL:-./build/demcal}" calibrate --lab "$k/lab.csv" --config "$d/bridge.toml" \
  --out "$d/calibration" --cache /tmp/demcal_bridge_cache \
  --reuse-runs "$k/calibration/journal.csv" "${resume[@]}"
