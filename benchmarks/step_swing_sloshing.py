"""The long sloshing (`cases/stiff/long_sloshing.toml`) stepped three ways, to see what the
step's swing does to its energy: landing on every 0.1 s as a run does, at a constant step
H (below the smallest CFL step, so every step is H), or free at the CFL step without
landing anywhere. Prints the energy above rest as period means over the first period's
(the first mode's, 1.319 s), every 2 s, its largest and its value at the end.

    python benchmarks/step_swing_sloshing.py T_END landing|constant=H|free [KEY=VALUE ...]

e.g. `... 10 landing simulation.integrator=leapfrog simulation.surface_backtrace=cubic`.
The energy is tests/test_stiff.py's `mean_height_and_energy`: each sample's velocities
paired with the positions a step ahead.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from picin_rs import _core as core  # noqa: E402
from picin_rs import load_scene  # noqa: E402
from test_stiff import (  # noqa: E402
    CASES,
    SLOSHING_AREA,
    SLOSHING_REST_ENERGY,
    G,
    first_mode_period,
    mean_height_and_energy,
    period_means,
)

t_end, mode = float(sys.argv[1]), sys.argv[2]
scene = load_scene(CASES / "long_sloshing.toml", [f"simulation.t_end={t_end}", *sys.argv[3:]])
times = np.round(np.arange(0.0, t_end + 1e-9, 0.1), 10)
steps: list[int] = []
if mode == "free":
    # The CFL step, landing nowhere: sampled every step, read at 0.02 s.
    sim = core.Simulation(scene.to_json(), 2)
    s = scene.data["simulation"]
    mass = scene.data["fluid"]["density"] * s["dx"] ** 2 / s["particles_per_cell"]
    t, e = [], []
    while sim.time <= t_end + 0.1:
        ahead = sim.particle_positions()[:, 1] + sim.particle_velocities()[:, 1] * sim.last_dt
        t.append(sim.time)
        e.append(mass * G * float(ahead.sum()) + dict(sim.diagnostics())["fluid.kinetic_energy"])
        sim.advance_steps(1)
    steps.append(sim.steps)
    times = np.round(np.arange(0.0, t_end + 1e-9, 0.02), 10)
    samples = np.interp(times, t, e)
else:
    step = float(mode.split("=")[1]) if mode.startswith("constant=") else None
    targets = np.round(np.arange(0.0, t_end + 1e-9, step), 10) if step else times
    _, values, _ = mean_height_and_energy(scene, targets, lambda sim: steps.append(sim.steps))
    samples = np.interp(times, targets, values)
above = samples - SLOSHING_REST_ENERGY
means = period_means(times, above, first_mode_period(1.0, SLOSHING_AREA))
means /= means[np.isfinite(means)][0]
every_2s = [i for i in range(len(times)) if np.isclose(times[i] % 2, 0) and np.isfinite(means[i])]
print(f"{' '.join(sys.argv[1:])}: {steps[-1]} steps; period means: largest {np.nanmax(means):.4f} at "
      f"{times[np.nanargmax(means)]:.1f} s, {means[-1]:.4f} at the end; every 2 s "
      + " ".join(f"{means[i]:.3f}" for i in every_2s))
