"""FLIP's unresolved velocity: each particle's own velocity less the grid velocity at it.

    python benchmarks/unresolved_velocity.py RUN CHECKPOINT [STEPS] [KEY=VALUE ...]

Restores CHECKPOINT of the run in folder RUN (its `scene.toml`, with any overrides),
then prints, for the restored state and after each of STEPS CFL steps (default 10): the
fastest particle and the fastest grid velocity at a particle, the rms of the difference,
and how many particles it exceeds 1 m/s at, in air and in liquid cells
(BENCHMARKS.md "FLIP's unresolved velocity at the fringe").
"""
from __future__ import annotations

import sys

import numpy as np

from picin_rs import _core, load_scene

CELL_AIR, CELL_LIQUID = 0, 1


def report(sim: _core.Simulation, label: str) -> str:
    v, u, x = sim.particle_velocities(), sim.grid_velocity_at_particles(), sim.particle_positions()
    n, dx, origin = sim.grid_shape()
    cell = np.floor((x - np.asarray(origin)) / dx).astype(int)
    index = sum(cell[:, a] * int(np.prod(n[:a])) for a in range(len(n)))
    kind = dict(sim.cell_fields())["kind"][index]
    unresolved = np.linalg.norm(v - u, axis=1)
    big = unresolved > 1.0
    fastest = int(np.argmax(np.linalg.norm(v, axis=1)))
    return (f"{label} t = {sim.time:.4f} s: fastest particle {np.linalg.norm(v[fastest]):.2f} m/s at "
            f"{np.round(x[fastest], 3)}, fastest grid velocity {np.linalg.norm(u, axis=1).max():.2f} m/s; "
            f"rms of v - u {np.sqrt(np.mean(unresolved**2)):.3f} m/s; over 1 m/s: "
            f"{int(np.sum(big & (kind == CELL_AIR)))} in air cells, {int(np.sum(big & (kind == CELL_LIQUID)))} in liquid cells")


def main(argv: list[str]) -> None:
    run, checkpoint = argv[0], argv[1]
    steps = int(argv[2]) if len(argv) > 2 and "=" not in argv[2] else 10
    overrides = [a for a in argv[2:] if "=" in a]
    scene = load_scene(f"{run}/scene.toml", overrides)
    sim, _ = _core.Simulation.restore(scene.to_json(), checkpoint, 1)
    print(report(sim, "restored"), flush=True)
    for k in range(steps):
        sim.advance_steps(1)
        print(report(sim, f"step {k + 1}"), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
