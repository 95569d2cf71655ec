#!/usr/bin/env bash
# The seed protocol's detection limits checked (issue 30): rolling
# resistance concealed below and above the limit that the seed protocol's
# table gives it (0.047 at scale 3: docs/studies/diagnosis_seed.md "Detection
# limits of the seed protocol"), and a membrane restraint at its bound (5
# kN/m), which the table says is not observable there, in recordings of the seed's 12 tests made at
# the seed's calibrated point, diagnosed there (no calibration: the free
# parameters are projected out by the score test), name step only. The seed
# diagnosis' journal serves the base, chaos and noise-packing runs where they
# are the same. From the repository root, after runs/setup.sh:
#   bash docs/studies/diagnosis_selftest/limit_check/run.sh [below|above|unobservable ...]
#   DEMCAL=path runs another binary
set -euo pipefail
d=docs/studies/diagnosis_selftest/limit_check
# Strength x the effect's typical value: rolling 0.02 and 0.1, membrane 5 kN/m.
declare -A effect=([below]=rolling_resistance [above]=rolling_resistance
  [unobservable]=membrane_restraint)
declare -A strength=([below]=0.2 [above]=1 [unobservable]=2.5)
cases=("$@")
[ ${#cases[@]} -eq 0 ] && cases=(below above unobservable)
for c in "${cases[@]}"; do
  [ -v "strength[$c]" ] || { echo "unknown case '$c' (below, above, unobservable)" >&2; exit 2; }
  e="${effect[$c]}"
  resume=()
  [ -f "$d/$c/$e/diagnose/journal.csv" ] && resume=(--resume)
  "${DEMCAL:-./build/demcal}" diagnose-selftest --params docs/studies/calibration_seed/calibrated.toml \
    --no-calibrate --no-null --concealed "$e" --effects "$e" \
    --max-effects 0 --sigma3 50,100,200 --layers 0,1,2,3 --scale 3 --strength "${strength[$c]}" \
    --reuse-runs docs/studies/diagnosis_seed_s27/journal.csv \
    --cache /tmp/demcal_limit_check_cache --out "$d/$c" "${resume[@]}" || [ $? -eq 3 ]
done
