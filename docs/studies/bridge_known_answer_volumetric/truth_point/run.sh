#!/usr/bin/env bash
# The known answer's truth run as a point (docs/studies/bridge_known_answer.md,
# "With the volume change recorded"): its objective on this study's
# recordings at the cheap scale 3 and at the target scale 1.5, on the
# calibration's packing 1 (3 runs each; ~1 min and ~12 min on 2 cores).
# From the repository root, after runs/setup.sh:
#   bash docs/studies/bridge_known_answer_volumetric/truth_point/run.sh
set -euo pipefail
d=docs/studies/bridge_known_answer_volumetric
for s in 3 1.5; do
  "${DEMCAL:-./build/demcal}" calibrate --lab "$d/lab.csv" \
    --params docs/studies/bridge_known_answer/truth.toml --config "$d/truth_point/scale$s.toml" \
    --out "results/truth_point_scale$s" --cache /tmp/demcal_bridge_cache --quiet --no-plots
  cp "results/truth_point_scale$s/summary.json" "$d/truth_point/summary_scale$s.json"
done
