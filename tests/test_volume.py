"""Liquid volume over long runs: FLIP particles drift slowly into clusters and
voids; the volume correction (rust/src/fluid/density.rs, Kugelstadt et al. 2019)
spreads them back to rest density.

``fluid.volume`` is the particle-marked liquid volume of the grid, so it reads the
compression directly: a cell at more than rest density holds volume the grid does
not see, and a void inside the water counts as air.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import load_scene, run  # noqa: E402

CASES = Path(__file__).resolve().parents[1] / "cases"

SLOSHING_VOLUME = 0.3 * 1.0     # cases/stiff/long_sloshing.toml: L = 1 m, mean depth 0.3 m


def drift(volume: np.ndarray, exact: float) -> np.ndarray:
    return volume / exact - 1


def test_long_sloshing_keeps_its_volume() -> None:
    """40 s of sloshing (about 2,900 steps): within 1% with the correction and without
    it. Measured: +0.29% corrected, 0.13% uncorrected. Without it the drift was 1.1%
    (14.5% before the surface's fringe stopped falling freely, rust/src/sim/simulation.rs
    `known_faces`), and the correction brought it to 0.4%; since the surface is the
    carried level set that follows the particles' fraction (rust/src/fluid/levelset.rs), the
    uncorrected drift is below the correction's own expansion (density.rs: it spreads
    the particles' noise outward), so the correction is no longer asserted closer."""
    max_drift = 0.01
    case = CASES / "stiff" / "long_sloshing.toml"
    on = drift(run(load_scene(case, ["simulation.volume_correction=true"])).timeseries["fluid.volume"],
               SLOSHING_VOLUME)
    off = drift(run(load_scene(case, ["simulation.volume_correction=false"])).timeseries["fluid.volume"],
                SLOSHING_VOLUME)
    print(f"\nlong sloshing 40 s: volume drift {100 * np.abs(on).max():.2f}% corrected, "
          f"{100 * np.abs(off).max():.2f}% uncorrected ({100 * off[-1]:+.2f}% at the end)")
    assert np.abs(on).max() < max_drift
    assert np.abs(off).max() < max_drift


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dam_break_keeps_its_volume_for_4_seconds(seed: int) -> None:
    """Dam break (a = 0.25 m, a/20), corrected, at the scene's defaults, through impact,
    run-up and sloshing back, 4 s, at three seeds: the water's volume
    (``fluid.water_volume``) within 1% once the first splash has settled (t >= 2.5 s),
    and the liquid volume the solver sees (``fluid.volume``) within 5% throughout. The
    two differ by the spray and drops in flight, which the level set reads as air (about
    5% of the water during the plunge off the far wall at t = 1 to 1.4 s), and by the
    pockets of trapped air of up to 4 cells across that the solver joins to the liquid
    (a pocket of 16 cells is 2% of this water). Measured, seeds 0/1/2: the water's
    volume 0.49/0.54/0.62% after 2.5 s, the solver's 0.91/1.09/0.98% after 2.5 s and
    3.5/4.2/3.7% at worst. With the earlier defaults (``surface_backtrace = "linear"``,
    ``pic_share = "per_step"``, ``integrator = "symplectic_euler"``): 0.50/0.42/0.54%,
    0.79/1.33/1.46% and 4.6/3.8/4.1%; with the particles' own surface (``surface_band =
    0``) the water's volume stayed within 0.18/0.53/0.39% after 2.5 s, the solver's
    0.58/1.07/1.61% (seeds 3 to 5: 0.22/0.45/0.32% and 0.72/1.73/0.95%): the late plunges
    move ``fluid.volume`` both ways, by seed, and the water's own volume a few tenths
    (BENCHMARKS.md, "The water's own volume")."""
    max_drift_settled = 0.01
    max_drift_splash = 0.05
    ts = run(load_scene(CASES / "dam_break_2d.toml", ["simulation.t_end=4.0", "output.interval=0.05",
                                                         "simulation.volume_correction=true",
                                                         f"simulation.seed={seed}"])).timeseries
    exact = 0.25 * 0.5
    seen, water = drift(ts["fluid.volume"], exact), drift(ts["fluid.water_volume"], exact)
    settled = ts["t"] >= 2.5
    print(f"\ndam break 4 s, seed {seed}: water volume drift {100 * np.abs(water[settled]).max():.2f}% "
          f"after 2.5 s ({100 * np.abs(water).max():.2f}% worst), the solver's liquid volume "
          f"{100 * np.abs(seen[settled]).max():.2f}% after 2.5 s ({100 * np.abs(seen).max():.2f}% worst), "
          f"{100 * seen[-1]:+.2f}% at 4 s")
    assert np.abs(water[settled]).max() < max_drift_settled
    assert np.abs(seen).max() < max_drift_splash
