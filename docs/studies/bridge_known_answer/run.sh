#!/usr/bin/env bash
# Reproduces (or, after a stop, continues) the known-answer study of the
# scale bridge. From the repository root, after runs/setup.sh:
#   bash docs/studies/bridge_known_answer/run.sh   # DEMCAL=path: another binary
set -euo pipefail
d=docs/studies/bridge_known_answer
[ -f "$d/lab.csv" ] || "${DEMCAL:-./build/demcal}" synthetic-lab --params "$d/truth.toml" --scale 1.5 \
  --layers 0 --seeds 101 --out "$d/lab.csv" --quiet
resume=()
[ -f "$d/calibration/journal.csv" ] && resume=(--resume)
"${DEMCAL:-./build/demcal}" calibrate --lab "$d/lab.csv" --config "$d/bridge.toml" --out "$d/calibration" \
  --cache /tmp/demcal_bridge_cache "${resume[@]}"
