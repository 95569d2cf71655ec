#!/usr/bin/env python3
"""Tables of docs/studies/loading_rate/README.md from the tests run.sh made.

The rate overstress of a test: the mean, over axial strains 0.5-14%, of its
deviator stress minus that of the slowest test of the same specimen, as a
percentage of the slow test's peak; and the same difference at 1% strain as a
percentage of the slow test's q there (the early, E50 part of the curve).
Also writes curves.csv: q [kPa] of every test at 0.5% steps of strain.
    python3 analyse.py OUT
"""
import csv
import json
import os
import sys

out = sys.argv[1] if len(sys.argv) > 1 else "/tmp/loading_rate"
here = os.path.dirname(os.path.abspath(__file__))


def load(name):
    d = os.path.join(out, name)
    if not os.path.exists(os.path.join(d, "summary.json")):
        return None
    rows = list(csv.DictReader(open(os.path.join(d, "curve.csv"))))
    e = [float(r["axial_strain"]) for r in rows]
    q = [float(r["deviator_stress_kPa"]) for r in rows]
    return e, q, json.load(open(os.path.join(d, "summary.json")))


def at(e, q, x):
    for k in range(1, len(e)):
        if e[k] >= x:
            t = (x - e[k - 1]) / (e[k] - e[k - 1])
            return q[k - 1] + t * (q[k] - q[k - 1])
    return q[-1]


def overstress(run, ref):
    (e, q, _), (er, qr, _) = run, ref
    xs = [0.005 + 0.135 * i / 54 for i in range(55)]
    mean = sum(at(e, q, x) - at(er, qr, x) for x in xs) / len(xs) / max(qr)
    early = (at(e, q, 0.01) - at(er, qr, 0.01)) / at(er, qr, 0.01)
    return 100 * mean, 100 * early


grid = [0.005 * k for k in range(1, 31)]
with open(os.path.join(here, "curves.csv"), "w") as f:
    f.write("test," + ",".join("%.3f" % x for x in grid) + "\n")
    for name in sorted(os.listdir(out)):
        r = load(name)
        if r:
            f.write(name + "," + ",".join("%.2f" % at(r[0], r[1], x) for x in grid) + "\n")

print("| specimen | rate (1/s) | inertial number | loading steps | wall time (s) | overstress, 0.5-14% (% of peak) | at 1% strain (%) |")
print("|---|---|---|---|---|---|---|")
series = [("scale 1, Table 5", ["scale1_table5_I%s" % i for i in
                                ["1.25e-4", "2.5e-4", "5e-4", "8e-4", "1.2e-3", "1.6e-3", "2.4e-3", "3.2e-3"]])]
for s in (1, 2, 3):
    for m in ("table5", "calibrated"):
        series.append(("scale 3, %s, seed %d" % ("Table 5" if m == "table5" else "calibrated", s),
                       ["scale3_%s_s%d_r%s" % (m, s, r) for r in
                        ["0.125", "0.25", "0.5", "0.76", "1.12", "1.5", "2.25", "3.4"]]))
for a in ("0.3", "0.1"):
    series.append(("scale 3, calibrated, damping %s, seed 1" % a,
                   ["scale3_calibrated_damping%s_s1_r%s" % (a, r) for r in ["0.125", "0.76"]]))
for label, names in series:
    runs = [(n, load(n)) for n in names]
    runs = [(n, r) for n, r in runs if r]
    if len(runs) < 2:
        continue
    ref = runs[0][1]
    for n, r in runs:
        s = r[2]
        o = ("reference" if r is ref else "%+.2f | %+.1f" % overstress(r, ref))
        if r is ref:
            o = "reference | reference"
        print("| %s | %.3g | %.2e | %d | %.0f | %s |" % (label, s["strain_rate_per_s"],
              s["max_inertial_number"], s["loading_steps"], s["wall_time_s"], o))
