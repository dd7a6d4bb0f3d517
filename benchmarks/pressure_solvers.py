"""Pressure-solve time of picin's solvers against SciPy's splu and PyAMG-CG.

The system is the one picin built at the last step of a dam break (2D at about
100k particles, 3D at about 1M), so every solver sees the same matrix.

    pip install scipy pyamg
    python benchmarks/pressure_solvers.py [2d|3d|all|crossover]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from picin_rs import Scene
from picin_rs._core import Simulation


def dam_break(dimension: int, refine: float = 1.0) -> Scene:
    if dimension == 2:
        domain = {"min": [0.0, 0.0], "max": [1.6, 0.8]}
        column, dx = {"min": [0.0, 0.0], "max": [0.3, 0.6]}, 0.00268 * refine
    else:
        domain = {"min": [0.0, 0.0, 0.0], "max": [1.2, 0.3, 0.8]}
        column, dx = {"min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.6]}, 0.00756 * refine
    return Scene.from_dict({"simulation": {"dimension": dimension, "dx": dx, "t_end": 1.0},
                            "domain": domain, "fluid": {"region": [{"box": column}]}})


def best_of(repeats: int, f) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def crossover() -> None:
    """Our solvers on smaller systems: where Cholesky stops winning (for `auto`)."""
    for dimension, refines in ((2, (8, 4, 2, 1.4, 1)), (3, (6, 4, 3, 2))):
        for refine in refines:
            sim = Simulation(dam_break(dimension, refine).to_json(), 0)
            sim.advance_to(0.05)
            n = len(sim.pressure_system()[3])
            row = []
            for solver in ("cholesky", "multigrid", "pcg"):
                runs = [sim.time_pressure_solve(solver) for _ in range(3)]
                row.append(f"{solver} {1e3 * min(r[0][1] for r in runs):8.2f} ms")
            print(f"{dimension}D {n:7d} unknowns: " + ", ".join(row))


def main(which: str) -> None:
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    try:
        import pyamg
    except ImportError:
        pyamg = None
    for dimension in (2, 3):
        if which not in ("all", f"{dimension}d"):
            continue
        sim = Simulation(dam_break(dimension).to_json(), 0)
        sim.advance_to(0.05)
        indptr, indices, data, rhs = sim.pressure_system()
        n = len(rhs)
        A = sp.csc_matrix((data, indices, indptr), shape=(n, n))
        print(f"{dimension}D dam break pressure system: {n} unknowns, {A.nnz} non-zeros")
        solvers = ["cholesky", "multigrid", "pcg"]
        for solver in solvers:
            runs = [sim.time_pressure_solve(solver) for _ in range(3)]
            for k, (label, _, iterations) in enumerate(runs[0]):
                seconds = min(r[k][1] for r in runs)
                extra = f" ({iterations} iterations)" if iterations else ""
                print(f"    picin {label:<26} {1e3 * seconds:9.1f} ms{extra}")
        ref = spla.splu(A).solve(rhs)
        print(f"    scipy splu (factor + solve)      {1e3 * best_of(3, lambda: spla.splu(A).solve(rhs)):9.1f} ms")
        if pyamg is not None:
            scale = np.abs(rhs).max()
            setup = time.perf_counter()
            ml = pyamg.smoothed_aggregation_solver(A.tocsr())
            setup = time.perf_counter() - setup
            residuals: list[float] = []
            t = best_of(3, lambda: ml.solve(rhs, tol=1e-8, accel="cg", residuals=residuals))
            x = ml.solve(rhs, tol=1e-8, accel="cg")
            print(f"    pyamg SA setup                   {1e3 * setup:9.1f} ms")
            print(f"    pyamg SA-preconditioned CG       {1e3 * t:9.1f} ms "
                  f"(max |x - splu| / max |x| = {np.abs(x - ref).max() / np.abs(ref).max():.1e})")
            del scale
        else:
            print("    pyamg not installed: pip install pyamg")


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else "all"
    crossover() if which == "crossover" else main(which)
