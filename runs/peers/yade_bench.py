# demcal peer benchmark for Yade: run as
#   yade -n -x -j THREADS yade_bench.py PACKING STEPS MODULUS
# Same spheres and density as demcal, linear Cundall-Strack contact with
# kn = 2 E R1 R2/(R1+R2) = pi r E*/2 for equal spheres (demcal's deformability
# kn), ks/kn = 1/1.5, mu 0.3, local damping 0.7, platens moving at demcal's
# rate inside a fixed facet cylinder.
import math
import sys
import time

from yade import geom, utils

packing, steps, modulus = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
with open(packing) as f:
    head = f.readline().split()
    meta = {head[i]: float(head[i + 1]) for i in range(1, len(head) - 1, 2)}
    balls = [tuple(map(float, line.split())) for line in f if line.strip()]
zb, h, rw = meta["z_bottom"], meta["height"], meta["radius"]
mat = O.materials.append(FrictMat(young=math.pi * modulus / 2, poisson=1 / 1.5,
                                  frictionAngle=math.atan(0.3), density=2650))
for (x, y, z, r) in balls:
    O.bodies.append(utils.sphere((x, y, z), r, material=mat))
bottom = O.bodies.append(utils.wall((0, 0, zb), axis=2, sense=1, material=mat))
top = O.bodies.append(utils.wall((0, 0, zb + h), axis=2, sense=-1, material=mat))
O.bodies.append(geom.facetCylinder((0, 0, zb + h / 2), rw, 1.2 * h, segmentsNumber=48,
                                   wallMask=4, material=mat))
v = 0.5 * meta["rate"] * h
O.bodies[bottom].state.vel = (0, 0, v)
O.bodies[top].state.vel = (0, 0, -v)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb(), Bo1_Facet_Aabb()],
                          verletDist=0.4 * min(b[3] for b in balls)),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom(),
                     Ig2_Facet_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.7),
]
O.dt = meta["timestep"]
O.run(20, True)  # warm-up: first collision detection
t0 = time.time()
O.run(steps, True)
el = time.time() - t0
print("YADE_RESULT particles %d steps %d seconds %.4f threads %d" %
      (len(balls), steps, el, O.numThreads))
