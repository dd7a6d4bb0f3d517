"""The long sloshing run of `tests/test_stiff.py` (`cases/stiff/long_sloshing.toml`, 40 s):
its energy above rest over the first, the particles' mean height and `fluid.volume`, with
any scene overrides; beside it the wave's own energy, which the volume's drift does not
move; and each as its mean over the first mode's period, which the phase does not move.

    python benchmarks/long_sloshing_energy.py [KEY=VALUE ...]

The first measure is the test's (its own loop, `mean_height_and_energy`): the particles'
height against gravity a step ahead plus `fluid.kinetic_energy`, less the rest state of
the initial volume. A change of volume of 0.1% moves the particles' mean height, and
with it that measure, by about 2% of the sloshing energy. The second is the linear
wave energy `fluid.kinetic_energy + rho g / 2 * sum((eta - mean eta)^2) dx` over the
level set's surface eta (its zero crossing up each column of cells), which does not see
the volume.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from picin_rs import _core as core  # noqa: E402
from picin_rs import load_scene  # noqa: E402
from picin_rs.analysis import surface_heights  # noqa: E402
from test_stiff import (  # noqa: E402
    CASES,
    RHO,
    SLOSHING_AREA,
    SLOSHING_REST_ENERGY,
    G,
    first_mode_period,
    mean_height_and_energy,
    period_means,
)


def wave_energy(sim: core.Simulation) -> float:
    """Kinetic plus linear potential energy of the surface about its own mean, J/m."""
    n, dx, origin = sim.grid_shape()
    eta = surface_heights(dict(sim.cell_fields())["level_set"].reshape(n[1], n[0]), dx, origin[1])
    kinetic = dict(sim.diagnostics())["fluid.kinetic_energy"]
    return kinetic + 0.5 * RHO * G * float(((eta - eta.mean()) ** 2).sum()) * dx


scene = load_scene(CASES / "long_sloshing.toml", sys.argv[1:])
# Sampled at the scene's output times (0.1 s, 13 a period of the first mode), where a
# `picin run` of it lands its steps too.
sample = scene.data["output"]["interval"]
times = np.round(np.arange(0.0, scene.data["simulation"]["t_end"] + 1e-9, sample), 10)
waves: list[float] = []
height, energy, volume = mean_height_and_energy(scene, times, lambda sim: waves.append(wave_energy(sim)))
area = SLOSHING_AREA
above_rest = (energy - SLOSHING_REST_ENERGY) / (energy[0] - SLOSHING_REST_ENERGY)
wave = np.array(waves) / waves[0]
# Over the first mode's period (L = 1 m, h = 0.3 m) the measures' swing with the
# wave's phase averages out.
period = first_mode_period(1.0, area)
above_mean, wave_mean = period_means(times, above_rest, period), period_means(times, wave, period)
each_second = np.isclose(times % 1.0, 0.0) | np.isclose(times % 1.0, 1.0)
print(f"over the first: the test's energy above rest, the wave energy, each also as its mean over the "
      f"period ({period:.3f} s) ending at t")
print("   t (s)   above rest  period mean   wave energy  period mean   mean height (mm)   fluid.volume (m^2)")
for i in np.nonzero(each_second)[0]:
    print(f"  {times[i]:6.1f}  {above_rest[i]:10.4f}  {above_mean[i]:11.4f}  {wave[i]:12.4f}  {wave_mean[i]:11.4f}"
          f"  {height[i] * 1e3:17.4f}  {volume[i]:18.6f}")
one = np.nonzero(each_second)[0]
print(f"the test's measure (once a second): largest {above_rest[one].max():.4f}, at {times[one][above_rest[one].argmax()]:.0f} s; "
      f"{above_rest[-1]:.4f} at the end")
for name, m in (("energy above rest", above_mean), ("wave energy", wave_mean)):
    first = m[np.isfinite(m)][0]
    print(f"{name}, period means over the first period's: largest {np.nanmax(m) / first:.4f}, at "
          f"{times[np.nanargmax(m)]:.2f} s; {m[-1] / first:.4f} at the end")
