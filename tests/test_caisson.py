"""The caisson validation (cases/caisson.toml, the PICIN paper's case 1), at
twice the paper's cell size so that it runs in CI, and the wavemaker that
drives it (cases/wavemaker.toml).

References, each in one place (../shared/validation/README.md):
- still water: the caisson stays at rest, the water's horizontal forces on its
  two faces balance;
- the paddle's wave: linear wavemaker theory (Biesel) sets the stroke for the
  asked height; the height at a gauge must match it;
- the absorber: the reflection coefficient by Goda & Suzuki's two-gauge method;
- the wave force on the caisson held fixed: a standing wave at a vertical wall;
  linear theory gives a dynamic force amplitude rho g H tanh(kh) / k per metre
  (h the depth over the berm), Sainflou's method the second-order crest and
  trough forces that a steep wave needs;
- nothing blows up over the paper's 15 s at its resolution; the caisson
  should slide landward under the waves (not reproduced yet: xfail), and
  further with the smaller threshold velocity (not reproduced either).
Each test prints what it measured (`pytest -s`).
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, load_scene, run  # noqa: E402
from picin_rs.analysis import reflection_coefficient, sainflou_forces, standing_wave_force_amplitude, wave_height  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

CASES = Path(__file__).resolve().parents[1] / "cases"
COARSE = "simulation.dx=0.026"   # twice the paper's 0.013 m
RHO, G = 1000.0, 9.81


def caisson(*overrides: str, drop: tuple[str, ...] = ()) -> Scene:
    """The caisson case, coarse, with overrides and without the sections in `drop`."""
    path = CASES / "caisson.toml"
    raw: dict[str, Any] = tomllib.loads(path.read_text())
    for section in drop:
        raw.pop(section, None)
    return Scene.from_dict(raw, [COARSE, *overrides], source=path)


def test_still_water_leaves_the_caisson_at_rest() -> None:
    max_force = 0.02 * RHO * G * 0.35**2 / 2   # 2% of the hydrostatic force on one face, N/m
    scene = caisson("simulation.t_end=1.0", drop=("paddle",))
    scene.data["fluid"]["region"][0]["box"]["min"][0] = 0.0   # water up to the wall where the paddle was
    ts = run(Scene.from_dict(scene.data)).timeseries
    moved = np.abs(ts["caisson.x"] - 5.0).max()
    fx = np.abs(ts["caisson.fx"][1:]).max()
    print(f"still water: caisson moved {moved:.1e} m, largest net horizontal force {fx:.2f} N/m (bound {max_force:.1f})")
    assert moved == 0.0
    assert fx < max_force


def test_paddle_makes_the_asked_wave_and_the_absorber_takes_it() -> None:
    height_tolerance = 0.08      # relative, mean height at g1 over 4 to 10 s
    max_reflection = 0.05
    scene = load_scene(CASES / "wavemaker.toml")
    ts = run(scene).timeseries
    t = ts["t"]
    target = scene.data["paddle"][0]["wave"]["height"]
    h1 = wave_height(t, ts["g1.surface"], t_start=4.0, t_end=10.0)
    kr, _, _ = reflection_coefficient(t, ts["g1.surface"], ts["g2.surface"], 1.5, 1.85, 1.0, 0.3, 5.0, 10.0)
    print(f"wavemaker: H at g1 = {h1:.4f} m against Biesel's target {target} ({h1 / target - 1:+.1%}); reflection {kr:.3f}")
    assert abs(h1 / target - 1) < height_tolerance
    assert kr < max_reflection


def test_wave_force_on_the_fixed_caisson_against_standing_wave_theory() -> None:
    # The wave is steep (H/L = 0.07), so Sainflou's second-order estimate is
    # the reference (linear theory is printed beside it). Window: the first two
    # full periods at the wall, before the wave reflected by the caisson comes
    # back from the paddle (about 10 s); the bound covers the overtopping.
    tolerance = 0.20
    period, height, depth_over_berm = 1.3, 0.15, 0.35
    ts = run(caisson("simulation.t_end=6.6", "body.caisson.dofs=[]")).timeseries
    t, fx = ts["t"], ts["caisson.fx"]
    amplitudes = [np.ptp(fx[(t >= s) & (t < s + period)]) / 2 for s in (4.0, 4.0 + period)]
    measured = float(np.mean(amplitudes))
    crest, trough = sainflou_forces(height, period, depth_over_berm)
    sainflou = (crest + trough) / 2
    linear = standing_wave_force_amplitude(height, period, depth_over_berm)
    print(f"fixed caisson: force amplitude {np.round(amplitudes, 0)} N/m, mean {measured:.0f}; Sainflou {sainflou:.0f} "
          f"({measured / sainflou - 1:+.0%}), linear theory {linear:.0f} ({measured / linear - 1:+.0%}); "
          f"largest landward {fx[t >= 4.0].max():.0f} N/m against Sainflou's crest {crest:.0f}")
    assert abs(measured / sainflou - 1) < tolerance


@functools.lru_cache(maxsize=1)
def full_caisson():
    """The paper's case as shipped (dx = 0.013 m, 15 s, threshold 1 mm/s), run
    once for the tests below: about 4 minutes on 2 cores."""
    return run(load_scene(CASES / "caisson.toml"))


def test_caisson_runs_15_s_at_the_papers_resolution() -> None:
    result = full_caisson()
    ts = result.timeseries
    x = ts["caisson.x"] - 5.0
    print(f"caisson: wall time {result.summary['wall_s']:.0f} s for {result.summary['steps']} steps; "
          f"displacement at 15 s {x[-1] * 100:+.2f} cm (range {x.min() * 100:+.2f} to {x.max() * 100:+.2f} cm)")
    assert result.summary["status"] == "ok"
    assert all(np.isfinite(v).all() for v in ts.values())


@pytest.mark.xfail(strict=True, reason="known: the caisson ends 3.1 cm seaward at 15 s (it slides both ways under "
                   "crest and trough forces; overtopping water behind it pushes seaward); see the issue 3 note")
def test_caisson_slides_landward() -> None:
    x = full_caisson().timeseries["caisson.x"] - 5.0
    assert x[-1] > 0.0
