"""The second harmonic that second-order generation leaves at the gauges, one run:
`tests/test_second_order_waves.py`'s order-2 run of its case with any overrides.

    python benchmarks/second_harmonic_scatter.py [piston|flap] [KEY=VALUE ...]

Prints a2 / Stokes(a1) at each gauge and its range (the slow test's 10% band), the
free part of Z2/Z1^2 at theory's dk (times the mean a1^2) and the rms of what the bound
and free waves leave, over the bound: the gauges' scatter (BENCHMARKS.md, "The second
harmonic's scatter, by seed and by key").
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_second_order_waves import bound_and_free, second_harmonics, stokes_ratios  # noqa: E402


def main(argv: list[str]) -> None:
    kind = argv[0] if argv and argv[0] in ("piston", "flap") else "piston"
    overrides = tuple(a for a in argv if "=" in a)
    r = second_harmonics(2, None, kind, overrides)
    ratios = stokes_ratios(r)
    bound, free, left = bound_and_free(r)
    a1 = float(np.mean(np.abs(r["z1"])))
    print(f"{kind} {' '.join(overrides)}: a2/Stokes(a1) {ratios.min():.3f}..{ratios.max():.3f}; bound {abs(bound) * a1**2 * 1e3:.2f} mm, "
          f"free {abs(free) * a1**2 * 1e3:.2f} mm at theory's dk; the rest {np.sqrt(np.mean(np.abs(left) ** 2)) / abs(bound):.3f} of the bound (rms)")
    print("by gauge:", " ".join(f"{x:.1f}:{v:.3f}" for x, v in zip(r["x"], ratios)))


if __name__ == "__main__":
    main(sys.argv[1:])
