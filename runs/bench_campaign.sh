#!/usr/bin/env bash
# Dispatch overhead of the campaign runner for 5-second runs: a campaign of
# runs that only sleep 5 s (the ishigami test kind with sleep_s), run by the
# local pool and by 3 MPI ranks (2 workers). Overhead = wall time over the
# ideal runs * 5 s / workers, minus one.
#   bash runs/bench_campaign.sh [RUNS]     (default 8)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-8}
[ -x build/demcal ] || bash runs/setup.sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/c.toml" <<TOML
[test]
kind = "ishigami"
sleep_s = 5.0
[design]
method = "lhs"
runs = $RUNS
[[parameter]]
name = "x1"
lower = -3.14159
upper = 3.14159
[[parameter]]
name = "x2"
lower = -3.14159
upper = 3.14159
[[parameter]]
name = "x3"
lower = -3.14159
upper = 3.14159
TOML
measure() {  # $1 = label, rest = command
  local label=$1; shift
  local t0 t1 out
  t0=$(date +%s.%N)
  out=$("$@" 2>/dev/null | grep -o "in [0-9.]* s on" | head -1 | awk '{print $2}')
  t1=$(date +%s.%N)
  python3 -c "
w=$t1-$t0; r=float('$out' or 'nan'); ideal=$RUNS*5.0/2
print(f'$label: {r:.3f} s inside the runner, {w:.3f} s with process start-up, for $RUNS runs of 5 s on 2 workers (ideal {ideal:.1f} s): dispatch overhead {100*(r/ideal-1):.3f}%, with start-up {100*(w/ideal-1):.3f}%')"
}
measure "local pool (2 workers)" ./build/demcal campaign "$work/c.toml" --quiet --no-report --workers 2 --out "$work/pool"
measure "MPI, 3 ranks (2 workers)" mpirun --allow-run-as-root --oversubscribe -np 3 ./build/demcal campaign "$work/c.toml" --quiet --no-report --out "$work/mpi"
