"""`picin validate`'s wavemaker study at chosen cell sizes and jitter seeds: the wave
height's signed error against Biesel at gauge g1, and the seeds' span at each dx
(issue 11 item 5: whether a rise of the error between two cell sizes is the seed's).

    python benchmarks/wavemaker_seeds.py DXS SEEDS [--threads N]
    python benchmarks/wavemaker_seeds.py 0.5/16,0.5/24 0,1,2

DXS are comma-separated cell sizes (fractions allowed), SEEDS comma-separated seeds.
Uses the study's own scene and measure (`picin_rs.validate`), so the figures are its.
"""
from __future__ import annotations

import argparse

from picin_rs import run
from picin_rs.validate import CASES


def cell_size(text: str) -> float:
    """'0.5/16' as 0.5 / 16 (the study's own arithmetic), or a plain number."""
    num, _, den = text.partition("/")
    return float(num) / float(den) if den else float(num)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dxs", help="cell sizes, m, comma-separated (e.g. 0.5/16,0.5/24)")
    parser.add_argument("seeds", help="jitter seeds, comma-separated (e.g. 0,1,2)")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    case = CASES["wavemaker"]()
    height = case.quantities[0]
    seeds = [int(s) for s in args.seeds.split(",")]
    for dx in map(cell_size, args.dxs.split(",")):
        errors = []
        for seed in seeds:
            scene = case.scene().with_overrides([f"simulation.dx={dx!r}", f"simulation.seed={seed}"])
            errors.append(height.measure(run(scene, threads=args.threads)) / height.reference - 1.0)
            print(f"dx = {dx:.5g} m, seed {seed}: H signed error {100 * errors[-1]:+.2f}%", flush=True)
        mean = sum(errors) / len(errors)
        print(f"dx = {dx:.5g} m: seeds span {100 * (max(errors) - min(errors)):.2f}%, "
              f"mean signed error {100 * mean:+.2f}%", flush=True)


if __name__ == "__main__":
    main()
