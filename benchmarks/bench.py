"""Speed as a fraction of the machine: particle-steps per second, the phase split,
and the memory-traffic bound, in one run (issue 14, item 1).

For each bench (the 2D dam break of about 100k particles and the 3D one of about 1M,
as ``picin-bench`` runs them; ``cases/falling_object_3d.toml``; ``cases/caisson.toml``)
it takes a few warm-up steps, then a fixed number of steps at the stable step, and
prints the wall time per step, the particle-steps per second, the share of each phase,
and that speed as a fraction of the bound set by this machine's memory bandwidth,
measured in the same run (a STREAM triad over arrays of 256 MiB):

    bound = bandwidth / bytes a step streams per particle (``rust/src/bench.rs``)

The bytes count the particle arrays only (248 B in 2D, 368 B in 3D), not the grid's
passes, so the fraction is how near the step is to streaming its particles once a
phase. Seconds differ up to 3x between machines of one kind; the fraction holds.

Usage: ``python benchmarks/bench.py [--steps N] [--threads T] [--only NAME ...]``
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

from picin_rs import Scene, load_scene
from picin_rs import _core as core

CASES = Path(__file__).resolve().parents[1] / "cases"


def dam_break(dimension: int, dx: float) -> Scene:
    """The dam-break column of ``picin-bench`` (``rust/src/bin/bench.rs``)."""
    if dimension == 2:
        domain, column = ([0, 0], [1.6, 0.8]), ([0, 0], [0.3, 0.6])
    else:
        domain, column = ([0, 0, 0], [1.2, 0.3, 0.8]), ([0, 0, 0], [0.3, 0.3, 0.6])
    return Scene.from_dict({
        "simulation": {"dimension": dimension, "dx": dx, "t_end": 10.0},
        "domain": {"min": domain[0], "max": domain[1]},
        "fluid": {"region": [{"box": {"min": column[0], "max": column[1]}}]},
    })


@dataclass
class Bench:
    """One bench: its scene, warm-up steps and timed steps."""

    name: str
    scene: Scene
    warm: int
    steps: int


def benches(steps: int) -> list[Bench]:
    """The four benches of issue 14, each a fixed number of steps."""
    return [
        Bench("2d dam break", dam_break(2, 0.00268), 10, steps),
        Bench("3d dam break", dam_break(3, 0.00756), 3, max(2, steps // 4)),
        Bench("falling object 3d", load_scene(CASES / "falling_object_3d.toml"), 3, max(2, steps // 4)),
        Bench("caisson", load_scene(CASES / "caisson.toml"), 10, steps),
    ]


def measure(bench: Bench, threads: int, bandwidth: float) -> None:
    """Run one bench and print its figures."""
    sim = core.Simulation(bench.scene.to_json(), threads)
    sim.advance_steps(bench.warm)
    before = dict(sim.phases())
    t0 = time.perf_counter()
    sim.advance_steps(bench.steps)
    wall = time.perf_counter() - t0
    n = sim.num_particles
    rate = n * bench.steps / wall
    bound = bandwidth / core.particle_bytes_per_step(sim.dimension)
    print(f"{bench.name}: {n:,} particles, {sim.num_cells:,} cells, {threads or 'all'} thread(s): "
          f"{1e3 * wall / bench.steps:.1f} ms/step, {rate / 1e6:.3f} M particle-steps/s, "
          f"{rate / bound:.1%} of the memory-traffic bound ({bound / 1e6:.1f} M)")
    for phase, total in sim.phases():
        share = (total - before.get(phase, 0.0)) / wall
        if share > 0.0005:
            print(f"    {phase:<12} {1e3 * (total - before.get(phase, 0.0)) / bench.steps:9.2f} ms/step  {share:6.1%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20, help="timed steps of the 2D benches (3D: a quarter)")
    parser.add_argument("--threads", type=int, default=0, help="threads (0: all cores)")
    parser.add_argument("--only", nargs="*", default=None, help="run only benches whose name contains one of these")
    args = parser.parse_args()
    bandwidth = core.stream_triad(1 << 25, args.threads, 5)
    print(f"memory bandwidth (STREAM triad, 3 x 256 MiB, {args.threads or 'all'} thread(s)): {bandwidth / 1e9:.2f} GB/s")
    for bench in benches(args.steps):
        if args.only is None or any(o in bench.name for o in args.only):
            measure(bench, args.threads, bandwidth)


if __name__ == "__main__":
    main()
