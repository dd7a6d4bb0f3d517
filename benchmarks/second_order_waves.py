"""The second harmonic along the flume with first- and second-order generation.

usage: python benchmarks/second_order_waves.py [OUT.png] [RUNS=DIR] [KEY=VALUE ...]
e.g.   python benchmarks/second_order_waves.py docs/img/second_order_waves.png simulation.dx=0.03

Runs cases/second_order_waves.toml (kh = 1, H/L = 0.04, a piston) with
paddle.paddle.wave.order = 1 and 2 on 2 threads, fits the harmonics of the paddle's
period at each gauge over four whole periods after the free second harmonic's front
has passed the last gauge (as tests/test_second_order_waves.py does), and prints and
draws per gauge the second harmonic's amplitude over Stokes' bound amplitude of the
first harmonic measured there, with the theory for each order: 1 with order 2;
|1 + (free / bound) e^{-i (k2 - 2k) x}| with order 1, the free wave that
first-order generation makes by the same theory (picin_rs.analysis.second_order_paddle),
evanescent modes neglected at the gauges.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from picin_rs import load_scene, run
from picin_rs.analysis import harmonics, second_order_paddle, stokes_second_harmonic, wave_number

CASE = Path(__file__).resolve().parents[1] / "cases" / "second_order_waves.toml"
DEPTH = 0.4

args = sys.argv[1:]
out_png = Path(args.pop(0)) if args and args[0].endswith(".png") else None
# RUNS=DIR keeps each order's run in DIR/order1, DIR/order2
runs = Path(args.pop(0)[5:]) if args and args[0].startswith("RUNS=") else None
results = {}
for order in (1, 2):
    scene = load_scene(CASE, [*args, f"paddle.paddle.wave.order={order}"])
    paddle = scene.data["paddle"][0]
    period, height = paddle["wave"]["period"], paddle["wave"]["height"]
    xs = np.array([g["x"] for g in scene.data["gauge"]])
    w = 2 * np.pi / period
    k, k2 = wave_number(period, DEPTH), wave_number(period / 2, DEPTH)
    cg2 = 2 * w / k2 * (0.5 + k2 * DEPTH / np.sinh(2 * k2 * DEPTH))
    t0 = paddle["ramp"] + (xs.max() - paddle["x"]) / cg2 + period
    start = time.perf_counter()
    ts = run(scene, None if runs is None else runs / f"order{order}", threads=2).timeseries
    wall = time.perf_counter() - start
    t = ts["t"]
    rows = (t >= t0 - 1e-9) & (t < t0 + 4 * period - 1e-9)
    z = np.array([harmonics(t[rows], ts[f"{g['name']}.surface"][rows], period, 2) for g in scene.data["gauge"]])
    a1 = np.abs(z[:, 0])
    ratio = np.abs(z[:, 1]) / (stokes_second_harmonic(height, period, DEPTH) * (a1 / (0.5 * height)) ** 2)
    results[order] = (xs, a1, ratio)
    print(f"order {order}: dx = {scene.data['simulation']['dx']} m, {wall:.0f} s wall; window {t0:.2f}..{t0 + 4 * period:.2f} s")

s = second_order_paddle("piston", DEPTH, [(height, period)])[0]
xs = results[1][0]
x_theory = np.linspace(xs.min(), xs.max(), 400)
theory = np.abs(1 + s["free"] / s["bound"] * np.exp(-1j * (k2 - 2 * k) * (x_theory - paddle["x"])))
print("  x (m)   a1 (mm) o1   a2/Stokes o1   theory o1 | a1 (mm) o2   a2/Stokes o2")
for i, x in enumerate(xs):
    th = abs(1 + s["free"] / s["bound"] * np.exp(-1j * (k2 - 2 * k) * (x - paddle["x"])))
    print(f"  {x:5.2f}   {results[1][1][i] * 1e3:7.2f}      {results[1][2][i]:.3f}          {th:.3f}   |"
          f" {results[2][1][i] * 1e3:7.2f}      {results[2][2][i]:.3f}")

if out_png is not None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 3.6), constrained_layout=True)
    ax.axhspan(0.9, 1.1, color="0.9", label="Stokes' bound +-10%")
    ax.plot(x_theory, theory, "C0--", lw=1, label="order 1: theory (bound + free)")
    ax.plot(xs, results[1][2], "C0o-", label="order 1 (Biesel): measured")
    ax.plot(xs, results[2][2], "C3s-", label="order 2 (Schaffer 1996): measured")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("x along the flume (m)")
    ax.set_ylabel("a2 / Stokes' a2(a1)")
    ax.set_title(f"second harmonic, piston, kh = {k * DEPTH:.2f}, H/L = {height * k / (2 * np.pi):.3f}")
    ax.legend(fontsize=8, loc="upper right")
    fig.savefig(out_png, dpi=120)
    print(f"wrote {out_png}")
