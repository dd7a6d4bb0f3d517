"""The first sloshing mode at L/64 (issue 11 item 4): energy kept over a run, or the
viscous decay rate against the exact linear root, with any scene overrides.

    python benchmarks/sloshing_l64.py energy [T_END] [KEY=VALUE ...]
    python benchmarks/sloshing_l64.py viscous NU [KEY=VALUE ...]

Uses `tests/test_quiet.py`'s scene, so the figures are the tests' own.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from picin_rs.analysis import oscillation_amplitudes, viscous_standing_wave, zero_crossing_period  # noqa: E402
from test_quiet import A64, H64, L64, G, first_mode_l64, third_order_period  # noqa: E402


def energy_kept(t_end: float, overrides: list[str]) -> str:
    ts = first_mode_l64(t_end, *overrides)
    period = third_order_period(L64, H64, A64)
    t, ke = ts["t"], ts["fluid.kinetic_energy"]
    energy = np.array([2 * ke[(t >= i * period) & (t < (i + 1) * period)].mean() for i in range(int(t_end / period))])
    volume = ts["fluid.volume"]
    return (f"energy kept {energy[-1] / energy[0]:.4f} after {len(energy)} periods, by 5: "
            f"{np.round(energy[::5] / energy[0], 3)}; volume drift {100 * np.abs(volume / volume[0] - 1).max():.3f}%")


def viscous_rate(nu: float, overrides: list[str]) -> str:
    def rate(*extra: str) -> float:
        ts = first_mode_l64(6.0, *overrides, *extra)
        eta = ts["left.surface"] - H64
        amplitudes = oscillation_amplitudes(ts["t"], eta)
        n = np.arange(1, len(amplitudes))
        return float(-np.polyfit(n * zero_crossing_period(ts["t"], eta), np.log(amplitudes[1:]), 1)[0])

    fitted, inviscid = rate(f"fluid.viscosity={nu}"), rate()
    exact, _ = viscous_standing_wave(nu, math.pi / L64, H64, G)
    return f"decay rate {fitted:.4f} 1/s against {exact:.4f} ({100 * (fitted / exact - 1):+.2f}%); without viscosity {inviscid:+.4f} 1/s"


if __name__ == "__main__":
    what, args = sys.argv[1], sys.argv[2:]
    number = float(args.pop(0)) if args and "=" not in args[0] else None
    if what == "energy":
        print(args, energy_kept(number or 40.0, args))
    elif what == "viscous":
        print(args, viscous_rate(number or 0.01, args))
    else:
        sys.exit("usage: sloshing_l64.py energy [T_END] [KEY=VALUE ...] | viscous NU [KEY=VALUE ...]")
