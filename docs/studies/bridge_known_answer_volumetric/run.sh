#!/usr/bin/env bash
# The scale bridge's known answer with the volume change recorded
# (docs/studies/bridge_known_answer.md, "With the volume change"): the same
# truth, packing and scales as ../bridge_known_answer, the three drained
# tests' volumetric strain recorded too (noise s.d. 1e-4) and fitted with q.
# From the repository root, after runs/setup.sh; runs, resumes or replays:
#   bash docs/studies/bridge_known_answer_volumetric/run.sh   # DEMCAL=path: another binary
set -euo pipefail
d=docs/studies/bridge_known_answer_volumetric
[ -f "$d/lab.csv" ] || "${DEMCAL:-./build/demcal}" synthetic-lab \
  --params docs/studies/bridge_known_answer/truth.toml --scale 1.5 --layers 0 --seeds 101 \
  --volumetric --out "$d/lab.csv" --cache /tmp/demcal_bridge_cache --quiet
resume=()
[ -f "$d/calibration/journal.csv" ] && resume=(--resume)
"${DEMCAL:-./build/demcal}" calibrate --lab "$d/lab.csv" --config docs/studies/bridge_known_answer/bridge.toml \
  --out "$d/calibration" --cache /tmp/demcal_bridge_cache "${resume[@]}"
