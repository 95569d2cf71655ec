#!/usr/bin/env bash
# Speed of demcal against LIGGGHTS and Yade on the same consolidated specimen,
# in one invocation. Prints particle-steps per second and the ratios.
#   bash runs/bench_peers.sh [PARTICLES] [STEPS]      (defaults 3000, 2000)
#   REPEATS=N (default 3): every code is run N times, interleaved, and its
#   best and median rate are reported (this machine's speed drifts by 25%
#   and more within minutes; the ratio of best rates is the stable figure).
# demcal times its shear phase with parallel bonds on; the peers run the same
# spheres with a linear contact and no bonds (neither has PFC's parallel bond).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-3000}
STEPS=${2:-2000}
REPEATS=${REPEATS:-3}
MODULUS=4.4e6
for p in yade liggghts openmpi-bin; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="${missing:-} $p"
done
if [ -n "${missing:-}" ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
fi
[ -x build/demcal ] || bash runs/setup.sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
strain_for_steps() {  # loading strain that gives about STEPS steps
  python3 -c "import sys; h=open('$work/packing.txt').readline().split(); m={h[i]:float(h[i+1]) for i in range(1,len(h)-1,2)}; print(max(1e-4, $STEPS*m['timestep']*m['rate']))"
}
echo "demcal: preparing the specimen (~$N particles)..." >&2
./build/demcal bench --particles "$N" --strain 0.0005 --threads 2 --quiet --export-packing "$work/packing.txt" >/dev/null
strain=$(strain_for_steps)
declare -A rate
dem() {  # $1 = threads
  local j
  j=$(./build/demcal bench --particles "$N" --strain "$strain" --threads "$1" --json)
  contacts=$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['contacts_per_particle'])" "$j")
  python3 -c "import json,sys; print(json.loads(sys.argv[1])['particle_steps_per_s'])" "$j"
}
dem 1 >/dev/null  # the contact count, and a warm start
python3 runs/peers/make_peer_inputs.py "$work/packing.txt" "$work" "$STEPS" "$MODULUS" >&2
particles=$(($(wc -l < "$work/packing.txt") - 1))
lig() {  # $1 = processes
  local log="$work/liggghts$1.log"
  # From $work: LIGGGHTS opens log.liggghts in its working folder before it
  # reads "-log none".
  if [ "$1" = 1 ]; then (cd "$work" && liggghts -in in.liggghts -log none) > "$log" 2>&1 || true
  else (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$1" liggghts -in in.liggghts -log none) > "$log" 2>&1 || true; fi
  local t
  t=$(grep -m1 "Loop time of" "$log" | awk '{print $4}')
  if [ -z "$t" ]; then echo "LIGGGHTS failed, see:" >&2; tail -5 "$log" >&2; echo 0; return; fi
  python3 -c "print($particles*$STEPS/$t)"
}
yad() {  # $1 = threads
  local out
  out=$(cd "$work" && yade -n -x -j "$1" "$OLDPWD/runs/peers/yade_bench.py" "$work/packing.txt" "$STEPS" "$MODULUS" 2>&1 | grep YADE_RESULT || true)
  if [ -z "$out" ]; then echo "Yade failed" >&2; echo 0; return; fi
  python3 -c "import sys; w=sys.argv[1].split(); print(int(w[2])*int(w[4])/float(w[6]))" "$out"
}
# Interleaved: each round runs every code once, so a slow spell of the
# machine falls on all of them.
for ((r = 1; r <= REPEATS; r++)); do
  for t in 1 2; do
    rate[demcal$t]+="$(dem $t) "
    rate[liggghts$t]+="$(lig $t) "
    rate[yade$t]+="$(yad $t) "
  done
  echo "round $r of $REPEATS done" >&2
done
python3 - "$particles" "$STEPS" "$contacts" "$REPEATS" "${rate[demcal1]}" "${rate[demcal2]}" "${rate[liggghts1]}" "${rate[liggghts2]}" "${rate[yade1]}" "${rate[yade2]}" <<'PY'
import statistics, sys
n, steps, z, reps = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
runs = [[float(x) for x in a.split()] for a in sys.argv[5:]]
best = [max(r) for r in runs]
med = [statistics.median(r) for r in runs]
d1, d2 = best[0], best[1]
print(f"peer benchmark: {n} particles, {steps} loading steps, demcal {z:.2f} contacts/particle, "
      f"best and median of {reps} interleaved runs each")
print(f"{'code':<28}{'best':>12}{'median':>12}{'demcal / code':>15}{'(medians)':>11}")
names = ["demcal (bonds on), 1 thread", "demcal (bonds on), 2 threads", "LIGGGHTS 3.8, 1 process",
         "LIGGGHTS 3.8, 2 processes", "Yade 2023.02a, 1 thread", "Yade 2023.02a, 2 threads"]
for k, name in enumerate(names):
    two = k % 2
    if name.startswith("demcal"):
        ratio, mratio = "-", "-"
    else:
        ratio = f"{best[two] / best[k]:.2f}" if best[k] > 0 else "failed"
        mratio = f"{med[two] / med[k]:.2f}" if med[k] > 0 else "failed"
    print(f"{name:<28}{best[k]:>12.3e}{med[k]:>12.3e}{ratio:>15}{mratio:>11}")
print(f"demcal 2 threads / 1 thread: {d2 / d1:.2f} (best), {med[1] / med[0]:.2f} (median); "
      f"LIGGGHTS 2 / 1 processes: {best[3] / best[2]:.2f}")
PY
