#!/usr/bin/env bash
# The seed data's detection limits at the study's resolution (issues 29 and
# 30): the bridged parameters of docs/studies/bridge_seed at scale 1, the
# residuals and noise at scale 1 (noise packings 2-4), the fingerprints at
# scale 3 (docs/diagnosis.md "Multi-fidelity fingerprints"). The base runs
# come from the bridge's journal beside calibrated.toml; 36 noise runs at
# scale 1 (~3 h on 2 cores) and ~40 min of scale-3 fingerprints. Resumes
# after any stop (commit journal.csv before a session ends). From the
# repository root, after runs/setup.sh and after the bridge has finished:
#   bash docs/studies/diagnosis_seed_scale1/run.sh
#   DEMCAL=path runs another binary (e.g. a copy, so that a rebuild is safe)
set -euo pipefail
d=docs/studies/diagnosis_seed_scale1
params=docs/studies/bridge_seed/calibration/calibrated.toml
grep -q '"target_dem_runs"' docs/studies/bridge_seed/calibration/summary.json ||
  { echo "the bridge has not finished: run docs/studies/bridge_seed/run.sh first" >&2; exit 2; }
resume=()
[ -f "$d/out/journal.csv" ] && resume=(--resume)
"${DEMCAL:-./build/demcal}" diagnose --params "$params" --scale 1 --loading-ramp 0.002 \
  --fingerprint-scale 3 --noise-seeds 2,3,4 --limits-only --cache /tmp/demcal_bridge_cache \
  --out "$d/out" "${resume[@]}"
