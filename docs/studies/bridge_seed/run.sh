#!/usr/bin/env bash
# The seed data calibrated at the study's resolution: the default stages at
# scale 3, then the bridge to scale 1 (12 tests, at most 5 target
# evaluations = 60 scale-1 runs). Hours on 2 cores; resumes after any stop
# (commit calibration/journal.csv before a session ends). From the repository root,
# after runs/setup.sh:
#   bash docs/studies/bridge_seed/run.sh   # or MPIRUN="mpirun -np N" (calibration.md);
#   DEMCAL=path runs another binary (e.g. a copy, so that a rebuild is safe)
set -euo pipefail
d=docs/studies/bridge_seed
resume=()
[ -f "$d/calibration/journal.csv" ] && resume=(--resume)
${MPIRUN:-} "${DEMCAL:-./build/demcal}" calibrate --stages geogrid,clay,cohesion,interface,validation,bridge \
  --target-scale 1 --out "$d/calibration" --cache /tmp/demcal_bridge_cache "${resume[@]}"
