#!/usr/bin/env bash
# The machine's own two-thread ceiling (see scaling_probe.cpp), for reading
# demcal's 2-thread ratio in docs/performance.md against it.
#   bash runs/machine/scaling_probe.sh [MEGABYTES ...]   (default 2 20)
set -euo pipefail
cd "$(dirname "$0")"
bin=$(mktemp)
trap 'rm -f "$bin"' EXIT
g++ -O3 -fopenmp scaling_probe.cpp -o "$bin"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(2 20)
for mb in "${sizes[@]}"; do "$bin" "$mb"; done
