#!/bin/bash
# How fast a triaxial test can be sheared before the curve moves: plain
# clay at 100 kPa, 0.2% loading ramp, one thread per test.
#   scale 1 (~26,000 particles), Table 5 clay, seed 1, one test per target
#     inertial number (1.25e-4 ... 3.2e-3);
#   scale 3 (~1,000 particles), Table 5 clay and the default calibration's
#     clay (docs/studies/calibration_seed/calibrated.toml), seeds 1-3, one
#     test per strain rate (0.125 ... 3.4 /s);
#   scale 3, the calibrated clay at local damping 0.3 and 0.1 (seed 1).
# Resumable: a finished test is kept. Then: python3 analyse.py OUT
#   bash docs/studies/loading_rate/run.sh [BUILD] [OUT]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
out=${2:-/tmp/loading_rate}
mkdir -p "$out"
cal="$here/../calibration_seed/calibrated.toml"
run() {  # folder, then demcal triaxial options
  local d="$out/$1"
  shift
  [ -f "$d/summary.json" ] && return 0
  "$build/demcal" triaxial --loading-ramp 0.002 --threads 1 --no-plots --quiet --out "$d.part" "$@" >/dev/null
  mv "$d.part" "$d"
}
for I in 3.2e-3 2.4e-3 1.6e-3 1.2e-3 8e-4 5e-4 2.5e-4 1.25e-4; do
  run "scale1_table5_I$I" --scale 1 --inertial-number "$I"
done
for s in 1 2 3; do
  for r in 3.4 2.25 1.5 1.12 0.76 0.5 0.25 0.125; do
    run "scale3_table5_s${s}_r$r" --scale 3 --seed "$s" --rate "$r"
    run "scale3_calibrated_s${s}_r$r" --scale 3 --seed "$s" --rate "$r" --params "$cal"
  done
done
for a in 0.3 0.1; do
  sed "0,/^damping = .*/s//damping = $a/" "$cal" > "$out/calibrated_damping$a.toml"
  for r in 0.76 0.125; do
    run "scale3_calibrated_damping${a}_s1_r$r" --scale 3 --seed 1 --rate "$r" \
      --params "$out/calibrated_damping$a.toml"
  done
done
