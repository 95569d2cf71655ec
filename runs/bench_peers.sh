#!/usr/bin/env bash
# Speed of demcal against LIGGGHTS and Yade on the same consolidated specimen,
# in one invocation. Prints particle-steps per second and the ratios.
#   bash runs/bench_peers.sh [PARTICLES] [STEPS]      (defaults 3000, 2000)
# demcal times its shear phase with parallel bonds on; the peers run the same
# spheres with a linear contact and no bonds (neither has PFC's parallel bond).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-3000}
STEPS=${2:-2000}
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
for t in 1 2; do
  j=$(./build/demcal bench --particles "$N" --strain "$strain" --threads $t --json)
  rate[demcal$t]=$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['particle_steps_per_s'])" "$j")
  contacts=$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['contacts_per_particle'])" "$j")
done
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
rate[liggghts1]=$(lig 1)
rate[liggghts2]=$(lig 2)
rate[yade1]=$(yad 1)
rate[yade2]=$(yad 2)
python3 - "$particles" "$STEPS" "$contacts" "${rate[demcal1]}" "${rate[demcal2]}" "${rate[liggghts1]}" "${rate[liggghts2]}" "${rate[yade1]}" "${rate[yade2]}" <<'PY'
import sys
n, steps, z = sys.argv[1], sys.argv[2], float(sys.argv[3])
d1, d2, l1, l2, y1, y2 = map(float, sys.argv[4:])
print(f"peer benchmark: {n} particles, {steps} loading steps, demcal {z:.2f} contacts/particle")
print(f"{'code':<28}{'particle-steps/s':>18}{'demcal / code':>16}")
for name, r in [("demcal (bonds on), 1 thread", d1), ("demcal (bonds on), 2 threads", d2),
                ("LIGGGHTS 3.8, 1 process", l1), ("LIGGGHTS 3.8, 2 processes", l2),
                ("Yade 2023.02a, 1 thread", y1), ("Yade 2023.02a, 2 threads", y2)]:
    same = d2 if "2" in name.split(",")[-1] else d1
    ratio = "-" if name.startswith("demcal") else (f"{same / r:.2f}" if r > 0 else "failed")
    print(f"{name:<28}{r:>18.3e}{ratio:>16}")
print(f"demcal 2 threads / 1 thread: {d2 / d1:.2f}")
PY
