#!/usr/bin/env python3
"""Turns demcal's exported consolidated specimen into LIGGGHTS inputs.

Same spheres, density 2650 kg/m^3, linear (Hooke) contact with the kn of two
mean-size spheres under demcal's deformability method, mu 0.3, platens moving
at demcal's loading rate. Written for runs/bench_peers.sh.
"""
import math
import sys

packing, outdir, steps, modulus = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
with open(packing) as f:
    head = f.readline().split()
    meta = {head[i]: float(head[i + 1]) for i in range(1, len(head) - 1, 2)}
    balls = [tuple(map(float, line.split())) for line in f if line.strip()]
zb, h, rw, dt, rate = (meta[k] for k in ("z_bottom", "height", "radius", "timestep", "rate"))
rmean = sum(b[3] for b in balls) / len(balls)
kn = math.pi * rmean * modulus / 2.0  # pi r^2 E* / (2 r)
kt = kn / 1.5
vplaten = 0.5 * rate * h
pad = 2 * max(b[3] for b in balls)
with open(f"{outdir}/data.liggghts", "w") as f:
    f.write(f"demcal specimen\n\n{len(balls)} atoms\n1 atom types\n\n")
    f.write(f"{-rw - pad} {rw + pad} xlo xhi\n{-rw - pad} {rw + pad} ylo yhi\n")
    f.write(f"{zb - pad} {zb + h + pad} zlo zhi\n\nAtoms\n\n")
    for i, (x, y, z, r) in enumerate(balls, 1):
        f.write(f"{i} 1 {2 * r:.12g} 2650 {x:.12g} {y:.12g} {z:.12g}\n")


def square(path, z, half):
    with open(path, "w") as f:
        f.write("solid platen\n")
        for tri in (((-half, -half), (half, -half), (half, half)),
                    ((-half, -half), (half, half), (-half, half))):
            f.write("facet normal 0 0 1\nouter loop\n")
            for (x, y) in tri:
                f.write(f"vertex {x} {y} {z}\n")
            f.write("endloop\nendfacet\n")
        f.write("endsolid platen\n")


square(f"{outdir}/bottom.stl", zb, 1.5 * rw)
square(f"{outdir}/top.stl", zb + h, 1.5 * rw)
with open(f"{outdir}/in.liggghts", "w") as f:
    f.write(f"""# demcal peer benchmark: LIGGGHTS on demcal's consolidated specimen
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data {outdir}/data.liggghts
neighbor {0.4 * min(b[3] for b in balls)} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {modulus}
fix m2 all property/global poissonsRatio peratomtype 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5
fix m4 all property/global coefficientFriction peratomtypepair 1 0.3
fix m5 all property/global kn peratomtypepair 1 {kn}
fix m6 all property/global kt peratomtypepair 1 {kt}
fix m7 all property/global gamman peratomtypepair 1 0.0
fix m8 all property/global gammat peratomtypepair 1 0.0
pair_style gran model hooke/stiffness tangential history
pair_coeff * *
fix cyl all wall/gran model hooke/stiffness tangential history primitive type 1 zcylinder {rw} 0 0
fix bot all mesh/surface file {outdir}/bottom.stl type 1
fix top all mesh/surface file {outdir}/top.stl type 1
fix plates all wall/gran model hooke/stiffness tangential history mesh n_meshes 2 meshes bot top
fix mvb all move/mesh mesh bot linear 0 0 {vplaten}
fix mvt all move/mesh mesh top linear 0 0 {-vplaten}
fix integr all nve/sphere
timestep {dt}
thermo {max(1, steps // 4)}
run {steps}
""")
print(f"kn {kn} kt {kt} dt {dt} vplaten {vplaten} particles {len(balls)}")
