"""Best-of-7 pressure-solve times and iterations of two builds of picin_rs._core on the same systems.

usage: python benchmarks/solver_times_two_builds.py NAME=PATH_TO_CORE_SO NAME=PATH_TO_CORE_SO
e.g.   python benchmarks/solver_times_two_builds.py base=/tmp/base_core.so new=python/picin_rs/_core.abi3.so

Each build steps the same dam break (that of pressure_solvers.py, at coarser dx) to t = 0.05 s on
2 threads and re-solves its last pressure system with "pcg" and "multigrid", the builds
taking turns so that a shared machine disturbs both alike.
"""
import importlib.machinery
import importlib.util
import sys

import picin_rs


def load(path):
    loader = importlib.machinery.ExtensionFileLoader("picin_rs._core", path)
    spec = importlib.util.spec_from_file_location("picin_rs._core", path, loader=loader)
    m = importlib.util.module_from_spec(spec)
    loader.exec_module(m)
    return m

def scene(dim, dx):
    if dim == 2:
        d = {"simulation": {"dimension": 2, "dx": dx, "t_end": 1.0}, "domain": {"min": [0, 0], "max": [1.6, 0.8]},
             "fluid": {"region": [{"box": {"min": [0, 0], "max": [0.3, 0.6]}}]}}
    else:
        d = {"simulation": {"dimension": 3, "dx": dx, "t_end": 1.0}, "domain": {"min": [0, 0, 0], "max": [1.2, 0.3, 0.8]},
             "fluid": {"region": [{"box": {"min": [0, 0, 0], "max": [0.3, 0.3, 0.6]}}]}}
    return picin_rs.Scene.from_dict(d).to_json()

mods = {name: load(p) for name, p in (a.split("=") for a in sys.argv[1:])}
for dim, dx in [(2, 0.004), (2, 0.0027), (3, 0.015)]:
    sims = {}
    for name, m in mods.items():
        s = m.Simulation(scene(dim, dx), 2)
        s.advance_to(0.05)
        sims[name] = s
    for kind in ["pcg", "multigrid"]:
        best = {name: (1e9, 0) for name in mods}
        for rep in range(7):
            for name, s in sims.items():
                label, t, it = s.time_pressure_solve(kind)[0]
                best[name] = (min(best[name][0], t), it)
        print(f"{dim}D dx={dx} {kind:9s} " + "  ".join(f"{n}: {1e3*t:7.2f} ms ({it} it)" for n, (t, it) in best.items()), flush=True)
