"""What a scene pays for: the phase split of summary.json as features are added.

Runs one 2D dam break five ways (plain; + gauges and probes; + viscosity; + one
floating body; + a caisson-like set of structures: a foundation, a piston paddle,
an absorber and a sliding caisson with friction) for the same simulated time and
prints the wall time per phase, in ms per step, as a Markdown table.

Usage: ``python benchmarks/scene_costs.py [--t-end 0.5] [--dx 0.01] [--threads 0]``

Each run's step count differs a little (the body and the paddle change the
adaptive step), so the table is per step. A phase the scene does not need is
printed as a dash: it is absent from summary.json.
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

from picin_rs import Scene, run

#: Phases in the order of the step (DESIGN.md), then the output side.
ORDER = ("advect", "structures", "sort", "p2g", "levelset", "forces", "viscosity",
         "pressure", "extrapolate", "g2p", "diagnostics", "probes", "output")


def base(dx: float, t_end: float) -> dict[str, Any]:
    """A 0.6 x 0.4 m column at the left of a 3 x 0.8 m flume, 0.15 m of water downstream."""
    return {
        "simulation": {"dimension": 2, "dx": dx, "t_end": t_end, "seed": 0},
        "domain": {"min": [0.0, 0.0], "max": [3.0, 0.8]},
        "fluid": {"region": [{"box": {"min": [0.3, 0.0], "max": [0.9, 0.4]}},
                             {"box": {"min": [0.9, 0.0], "max": [3.0, 0.15]}}]},
        "output": {"interval": 0.01},
    }


def variants(dx: float, t_end: float) -> dict[str, dict[str, Any]]:
    """The five scenes, each the plain one plus one feature."""
    plain = base(dx, t_end)
    probes = copy.deepcopy(plain)
    probes["gauge"] = [{"name": "g1", "x": 1.2}, {"name": "g2", "x": 2.0}]
    probes["probe"] = [{"name": "p1", "position": [1.2, 0.05]}, {"name": "p2", "position": [2.9, 0.05]}]
    viscous = copy.deepcopy(plain)
    viscous["fluid"]["viscosity"] = 1e-6   # water
    body = copy.deepcopy(plain)
    body["body"] = [{"name": "box", "box": {"size": [0.2, 0.1]}, "center": [2.0, 0.14], "density": 500.0}]
    caisson = copy.deepcopy(plain)
    # The paddle needs water at its face: the downstream layer runs back to the wall.
    caisson["fluid"]["region"].append({"box": {"min": [0.1, 0.0], "max": [0.3, 0.15]}})
    caisson["solid"] = [{"name": "foundation", "polygon": [[2.2, 0.0], [2.8, 0.0], [2.7, 0.05], [2.3, 0.05]]}]
    caisson["paddle"] = [{"name": "paddle", "kind": "piston", "x": 0.1,
                          "wave": {"height": 0.05, "period": 1.0}, "ramp": 0.5}]
    caisson["absorber"] = [{"x_min": 2.85, "x_max": 3.0}]
    caisson["body"] = [{"name": "caisson", "box": {"size": [0.2, 0.2]}, "center": [2.5, 0.15],
                        "density": 1440.0, "dofs": ["x"],
                        "friction": {"against": "foundation", "static": 0.6, "dynamic": 0.5}}]
    return {"plain dam break": plain, "+ gauges and probes": probes, "+ viscosity": viscous,
            "+ one floating body": body, "+ caisson-like structures": caisson}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=0.5, help="simulated time per run, s")
    ap.add_argument("--dx", type=float, default=0.01, help="cell size, m")
    ap.add_argument("--threads", type=int, default=0, help="worker threads (0: all cores)")
    args = ap.parse_args()
    results = {}
    for name, d in variants(args.dx, args.t_end).items():
        r = run(Scene.from_dict(d), threads=args.threads)
        results[name] = r.summary
        print(f"{name}: {r.summary['steps']} steps, {r.summary['particles']} particles, "
              f"{r.summary['wall_s']:.2f} s", flush=True)
    names = list(results)
    print("\n| phase (ms/step) | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    seen = [p for p in ORDER if any(p in s["phases"] for s in results.values())]
    seen += sorted({p for s in results.values() for p in s["phases"]} - set(seen))
    for phase in [*seen, "total"]:
        cells = []
        for s in results.values():
            secs = sum(s["phases"].values()) if phase == "total" else s["phases"].get(phase)
            cells.append("-" if secs is None else f"{1e3 * secs / max(s['steps'], 1):.3f}")
        print(f"| {phase} | " + " | ".join(cells) + " |")
    print("| steps | " + " | ".join(str(s["steps"]) for s in results.values()) + " |")


if __name__ == "__main__":
    main()
