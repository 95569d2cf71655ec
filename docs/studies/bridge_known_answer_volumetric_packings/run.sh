#!/usr/bin/env bash
# The scale bridge's known answer with the volume change recorded and each
# target evaluation the mean of two packings (docs/studies/
# bridge_known_answer.md, "The volume change and two packings"). The
# volumetric study's recordings and the runs of both earlier studies (the
# clay stage, the target runs on packings 1 to 4 where the parameters are
# the same) are reused. From the repository root, after runs/setup.sh; runs,
# resumes or replays:
#   bash docs/studies/bridge_known_answer_volumetric_packings/run.sh   # DEMCAL=path: another binary
set -euo pipefail
d=docs/studies/bridge_known_answer_volumetric_packings
v=docs/studies/bridge_known_answer_volumetric
resume=()
[ -f "$d/calibration/journal.csv" ] && resume=(--resume)
"${DEMCAL:-./build/demcal}" calibrate --lab "$v/lab.csv" --config "$d/bridge.toml" \
  --out "$d/calibration" --cache /tmp/demcal_bridge_cache \
  --reuse-runs "$v/calibration/journal.csv" --reuse-runs docs/studies/bridge_known_answer_packings/calibration/journal.csv \
  "${resume[@]}"
