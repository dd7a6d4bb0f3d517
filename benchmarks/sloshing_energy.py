"""Energy and volume of the long sloshing run, with or without the volume correction.

usage: python benchmarks/sloshing_energy.py [KEY=VALUE ...]
e.g.   python benchmarks/sloshing_energy.py simulation.volume_correction=true simulation.cfl=0.25

Runs cases/stiff/long_sloshing.toml (L = 1 m, mean depth 0.3 m, surface tilted
+-0.05 m) on 2 threads and prints, as tests/test_stiff.py measures them: the
largest and final fluid.volume drift, the lowest mean particle height over the
rest state's, the sloshing energy above rest (the particles' potential energy
one step ahead plus fluid.kinetic_energy, less the rest state's) over its
initial value, and, every 4 s, that ratio, the mean height and the amplitude of
the left-minus-right wall elevation (level-set zero crossing in the first and
last columns) over its initial 0.1 m (TILT): mostly the first mode, the rest level
cancels out. Last the cost per step and its
`volume` phase.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from picin_rs import load_scene
from picin_rs._core import Simulation

CASE = Path(__file__).resolve().parents[1] / "cases" / "stiff" / "long_sloshing.toml"
RHO, G = 1000.0, 9.81
AREA = 0.5 * (0.25 + 0.35) * 1.0     # m^2 per m
REST_HEIGHT = AREA / 1.0 / 2         # mean particle height at rest, m
TILT = 0.35 - 0.25                   # initial left-minus-right elevation, m
SAMPLE = 0.1                         # s between wall samples
WINDOW = 4.0                         # s per amplitude window

overrides = sys.argv[1:]
scene = load_scene(CASE, overrides)
s, d = scene.data["simulation"], scene.data["domain"]
sim = Simulation(scene.to_json(), 2)
n, dx, lo = sim.grid_shape()
g = np.array(d["gravity"], dtype=float)
up = -g / np.linalg.norm(g)
m = scene.data["fluid"]["density"] * dx ** s["dimension"] / s["particles_per_cell"]


def wall_elevations() -> tuple[float, float]:
    phi = dict(sim.cell_fields())["level_set"].reshape(n[::-1])
    out = []
    for col in (0, n[0] - 1):
        c = phi[:, col]
        j = np.where(c < 0)[0].max()
        out.append(lo[1] + (j + 0.5) * dx + dx * c[j] / (c[j] - c[j + 1]))
    return out[0], out[1]


height, energy, volume, walls = [], [], [], []
start = time.time()
per_window = round(WINDOW / SAMPLE)
for k in range(round(s["t_end"] / SAMPLE) + 1):
    t = k * SAMPLE
    if k > 0:
        sim.advance_to(t)
    walls.append(wall_elevations())
    if k % round(1.0 / SAMPLE):
        continue
    x = sim.particle_positions()
    diag = dict(sim.diagnostics())
    height.append((x @ up).mean())
    ahead = (x + sim.particle_velocities() * sim.last_dt) @ up
    energy.append(m * G * ahead.sum() + diag["fluid.kinetic_energy"])
    volume.append(diag["fluid.volume"])
wall = time.time() - start
height, energy, volume, walls = map(np.array, (height, energy, volume, walls))
e = energy - RHO * AREA * G * REST_HEIGHT
diff = walls[:, 0] - walls[:, 1]
amplitude = [0.5 * np.ptp(diff[i:i + per_window]) / TILT for i in range(0, len(diff) - 1, per_window)]
drift = volume / volume[0] - 1
phases = dict(sim.phases())
print(f"{CASE.name} {' '.join(overrides)}: {sim.steps} steps, {wall:.1f} s wall")
print(f"volume drift: largest {100 * np.abs(drift).max():.2f}%, final {100 * drift[-1]:+.2f}%")
print(f"lowest mean height {height.min() / REST_HEIGHT:.4f} of rest")
print(f"sloshing energy above rest: at most {e.max() / e[0]:.4f} of the initial (t = {e.argmax():.0f} s), "
      f"{e[-1] / e[0]:+.3f} at the end")
print(f"every {WINDOW:.0f} s, energy / initial:    " + " ".join(f"{v:6.3f}" for v in (e / e[0])[::round(WINDOW)]))
print(f"every {WINDOW:.0f} s, mean height / rest - 1 (1e-3): " + " ".join(f"{1e3 * (v / REST_HEIGHT - 1):6.2f}" for v in height[::round(WINDOW)]))
print(f"each {WINDOW:.0f} s window, wall-difference amplitude / initial: " + " ".join(f"{a:.3f}" for a in amplitude))
print(f"cost: {1e3 * sum(phases.values()) / sim.steps:.2f} ms/step, volume phase "
      f"{1e3 * phases.get('volume', 0.0) / sim.steps:.2f} ms/step")
