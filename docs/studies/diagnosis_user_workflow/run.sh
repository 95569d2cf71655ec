#!/usr/bin/env bash
# Issue 30's user workflow, as a new user would run it: three plain curves
# (sigma3 50, 100, 200 kPa, q only, 1 kPa noise) made by demcal with a
# concealed effect at about a third of its range, `demcal calibrate --stages
# clay` on them, then `demcal diagnose` with its defaults. Four cases:
# rolling resistance, membrane restraint, suction cohesion, none; and
# rolling_volume, the rolling case's recordings with the volume change. About an
# hour a case on 2 cores; every step resumes from its journal after a stop.
# From the repository root, after runs/setup.sh:
#   bash docs/studies/diagnosis_user_workflow/run.sh [CASE...]
#   DEMCAL=path runs another binary (e.g. a copy, so that a rebuild is safe)
#   HOLD_OUT=sigma3=200 cross-validates: calibrate and diagnose --hold-out it,
#   in CASE_holdout_sigma3_200/ (the recordings are the case's own)
set -euo pipefail
d=docs/studies/diagnosis_user_workflow
bin="${DEMCAL:-./build/demcal}"
cache=/tmp/demcal_user_workflow_cache
declare -A effect=(
  [rolling]="rolling_resistance:friction=0.3"
  [rolling_volume]="rolling_resistance:friction=0.3"
  [membrane]="membrane_restraint:modulus_thickness=1500"
  [suction]="suction_cohesion:suction=300000"
  [none]=""
)
cases=("$@")
[ ${#cases[@]} -eq 0 ] && cases=(rolling membrane suction none)
for c in "${cases[@]}"; do
  [ -v "effect[$c]" ] || { echo "unknown case '$c' (rolling, rolling_volume, membrane, suction, none)" >&2; exit 2; }
  o="$d/$c"
  mkdir -p "$o"
  hold=()
  if [ -n "${HOLD_OUT:-}" ]; then
    hold=(--hold-out "$HOLD_OUT")
    o="$d/${c}_holdout_$(echo "$HOLD_OUT" | tr '=,' '__')"
    mkdir -p "$o"
    [ -f "$o/lab.csv" ] || { [ -f "$d/$c/lab.csv" ] && cp "$d/$c/lab.csv" "$o/lab.csv"; }
  fi
  if [ ! -f "$o/lab.csv" ]; then
    args=()
    [ -n "${effect[$c]}" ] && args=(--effect "${effect[$c]}")
    # The volume change recorded too, as the rolling case's diagnosis advises.
    [ "$c" = rolling_volume ] && args+=(--volumetric)
    "$bin" synthetic-lab --sigma3 50,100,200 --layers 0 --noise 1 "${args[@]}" \
      --cache "$cache" --out "$o/lab.csv.part"
    mv "$o/lab.csv.part" "$o/lab.csv"
  fi
  resume=()
  [ -f "$o/calibration/journal.csv" ] && resume=(--resume)
  # A finished calibration replays from its journal in seconds.
  "$bin" calibrate --lab "$o/lab.csv" --stages clay --cache "$cache" --out "$o/calibration" \
    "${hold[@]}" "${resume[@]}"
  resume=()
  [ -f "$o/diagnose/journal.csv" ] && resume=(--resume)
  "$bin" diagnose --params "$o/calibration/calibrated.toml" --lab "$o/lab.csv" --cache "$cache" \
    --out "$o/diagnose" "${hold[@]}" "${resume[@]}"
done
