"""Liquid volume drift and particles-per-cell statistics of a 2D scene, on 2 threads.

usage: python benchmarks/volume_drift.py SCENE T_END EVERY [KEY=VALUE ...]
e.g.   python benchmarks/volume_drift.py cases/dam_break_2d.toml 4 0.5 simulation.volume_correction=true

Prints, every EVERY s: the volume change, the most particles in one cell, the
5/50/95th percentiles of the count in interior liquid cells (all four neighbours
liquid), how many interior cells are empty and the share holding 8 or more.
"""
import sys
import time

import numpy as np

import picin_rs
from picin_rs._core import Simulation

path, t_end, every = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
ov = [f"simulation.t_end={t_end}"] + sys.argv[4:]
scene = picin_rs.load_scene(path, ov)
sim = Simulation(scene.to_json(), 2)
n, dx, lo = sim.grid_shape()
def stats():
    d = dict(sim.diagnostics())
    x = sim.particle_positions()
    ij = np.floor((x - np.array(lo)) / dx).astype(int)
    flat = np.ravel_multi_index(ij.T[::-1], n[::-1])
    cnt = np.bincount(flat, minlength=int(np.prod(n)))
    occ = cnt[cnt > 0]
    kind = dict(sim.cell_fields())["kind"]
    # interior liquid cells: liquid with all 4 neighbours liquid
    k = kind.reshape(n[::-1])
    inner = (k[1:-1,1:-1] == 1) & (k[:-2,1:-1]==1) & (k[2:,1:-1]==1) & (k[1:-1,:-2]==1) & (k[1:-1,2:]==1)
    c2 = cnt.reshape(n[::-1])[1:-1,1:-1][inner]
    return d["fluid.volume"], occ.max(), np.percentile(c2, [5, 50, 95]) if c2.size else [0,0,0], (c2 == 0).sum(), (c2 >= 8).mean() if c2.size else 0
v0 = stats()[0]
t0 = time.time()
t = 0.0
print(f"{'t':>6} {'vol/v0-1 %':>10} {'max ppc':>7} {'p5/p50/p95 inner':>18} {'empty inner':>11} {'frac>=8':>7}")
worst = 0.0
while t < t_end - 1e-9:
    t = min(t + every, t_end)
    sim.advance_to(t)
    v, mx, pc, empty, dense = stats()
    worst = max(worst, abs(v / v0 - 1))
    print(f"{t:6.2f} {100*(v/v0-1):10.2f} {mx:7d} {str(pc):>18} {empty:11d} {dense:7.3f}", flush=True)
wall = time.time() - t0
print("steps", sim.steps, "wall", round(wall, 1), "s/step", wall / sim.steps, "worst drift %", 100 * worst)
print("phases", [(k, round(v, 2)) for k, v in sim.phases()])
