"""The caisson validation (cases/caisson.toml, the PICIN paper's case 1), at
twice the paper's cell size so that it runs in CI, and the wavemaker that
drives it (cases/wavemaker.toml).

References, each in one place (python/picin_rs/data/validation/README.md):
- still water: the caisson stays at rest, the water's horizontal forces on its
  two faces balance;
- the paddle's wave: linear wavemaker theory (Biesel) sets the stroke for the
  asked height; the height at a gauge must match it;
- the absorber: the reflection coefficient by Goda & Suzuki's two-gauge method;
- the wave force on the caisson held fixed: a standing wave at a vertical wall;
  linear theory gives a dynamic force amplitude rho g H tanh(kh) / k per metre
  (h the depth over the berm); Sainflou's second-order crest and trough forces
  are printed beside it;
- nothing blows up over the paper's 15 s at its resolution; the caisson
  slides landward under the waves, and its first slide goes further with the
  1 mm/s threshold than with 2 mm/s (the paper's finding; the order of the
  totals at 15 s is chance, see the test).
Each test prints what it measured (`pytest -s`).
"""

from __future__ import annotations

import functools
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
    # Linear theory is the reference (Sainflou's second-order crest and trough
    # forces are printed beside it). Window: two full periods at the wall once
    # the wave is established there (from 5.3 s), before the wave reflected by
    # the caisson comes back from the paddle (about 10 s). The bound covers a
    # steep wave (H/L = 0.07) over a berm, which linear theory idealises; the
    # force is the same at dx = 0.013 m (321 to 330 N/m over these periods).
    tolerance = 0.20
    period, height, depth_over_berm = 1.3, 0.15, 0.35
    ts = run(caisson("simulation.t_end=7.9", "body.caisson.dofs=[]")).timeseries
    t, fx = ts["t"], ts["caisson.fx"]
    windows = (5.3, 5.3 + period)
    amplitudes = [np.ptp(fx[(t >= s) & (t < s + period)]) / 2 for s in windows]
    measured = float(np.mean(amplitudes))
    crest, trough = sainflou_forces(height, period, depth_over_berm)
    linear = standing_wave_force_amplitude(height, period, depth_over_berm)
    late = t >= windows[0]
    print(f"fixed caisson: force amplitude {np.round(amplitudes, 0)} N/m, mean {measured:.0f}; linear theory {linear:.0f} "
          f"({measured / linear - 1:+.0%}); largest landward {fx[late].max():.0f} and seaward {-fx[late].min():.0f} N/m "
          f"against Sainflou's crest {crest:.0f} and trough {trough:.0f}")
    assert abs(measured / linear - 1) < tolerance


def full_caisson(threshold_velocity: float = 0.001, seed: int = 0, cfl: float = 0.5):
    """The paper's case as shipped (dx = 0.013 m, CFL 0.5, 15 s, seed 0), with the
    friction's threshold velocity in m/s, the particles' jitter seed and the CFL
    number; each run once for the tests below: a few minutes on 2 cores."""
    return _full_caisson(threshold_velocity, seed, cfl)


@functools.lru_cache(maxsize=5)
def _full_caisson(threshold_velocity: float, seed: int, cfl: float):
    return run(load_scene(CASES / "caisson.toml", [f"body.caisson.friction.threshold_velocity={threshold_velocity}",
                                                   f"simulation.seed={seed}", f"simulation.cfl={cfl}"]))


def test_caisson_runs_15_s_at_the_papers_resolution() -> None:
    result = full_caisson()
    ts = result.timeseries
    x = ts["caisson.x"] - 5.0
    print(f"caisson: wall time {result.summary['wall_s']:.0f} s for {result.summary['steps']} steps; "
          f"displacement at 15 s {x[-1] * 100:+.2f} cm (range {x.min() * 100:+.2f} to {x.max() * 100:+.2f} cm); "
          f"largest uplift {ts['caisson.fz'].max():.0f} N/m against its weight 3419 N/m")
    assert result.summary["status"] == "ok"
    assert all(np.isfinite(v).all() for v in ts.values())


def test_caisson_slides_landward() -> None:
    # Landward at 15 s, by at least a millimetre, with either threshold velocity.
    min_landward = 0.001
    for threshold in (0.001, 0.002):
        x = full_caisson(threshold).timeseries["caisson.x"] - 5.0
        print(f"caisson, threshold {threshold * 1000:g} mm/s: {x[-1] * 100:+.2f} cm at 15 s "
              f"(range {x.min() * 100:+.2f} to {x.max() * 100:+.2f} cm)")
        assert x[-1] > min_landward


@pytest.mark.slow
def test_caisson_displacement_does_not_depend_on_the_seed() -> None:
    """Issue 11, item 6: the answer is a property of the physics, not of the particles'
    jitter. Three seeds of the case as shipped: the displacement at 15 s within 10% of
    their mean. Two more full caisson runs than the tests above: `pytest -m slow`."""
    tolerance = 0.10                 # of the three seeds' mean
    x = np.array([full_caisson(seed=seed).timeseries["caisson.x"][-1] - 5.0 for seed in (0, 1, 2)])
    mean = x.mean()
    print(f"caisson, seeds 0, 1, 2: {np.round(100 * x, 2)} cm at 15 s, mean {100 * mean:+.2f} cm, "
          f"largest difference from the mean {np.abs(x / mean - 1).max():.1%}")
    assert mean > 0
    assert np.all(np.abs(x - mean) <= tolerance * mean)


@pytest.mark.slow
def test_caisson_at_cfl_1_slides_as_at_the_papers_cfl() -> None:
    """Issue 14: a step at CFL 1 counts toward the caisson's speed if it is validated.
    The case at CFL 1 (seed 0) against the paper's CFL 0.5: the displacement at 15 s
    within the 10% that the seeds are held to (measured: +6.49 cm against +6.55 cm;
    seeds 0, 1, 2 at CFL 1 +6.49, +6.61, +6.69 cm against +6.55, +6.75, +6.83 cm), in
    about 0.6 of the steps. `pytest -m slow`: one more full run."""
    tolerance = 0.10
    paper, fast = full_caisson(), full_caisson(cfl=1.0)
    x = [r.timeseries["caisson.x"][-1] - 5.0 for r in (paper, fast)]
    steps = [r.summary["steps"] for r in (paper, fast)]
    print(f"caisson at CFL 0.5 and 1: {100 * x[0]:+.2f} and {100 * x[1]:+.2f} cm at 15 s ({x[1] / x[0] - 1:+.1%}), "
          f"{steps[0]} and {steps[1]} steps ({steps[0] / steps[1]:.2f}x fewer)")
    assert fast.summary["status"] == "ok"
    assert abs(x[1] / x[0] - 1) <= tolerance


def first_slide(ts: dict[str, np.ndarray]) -> tuple[float, float, float]:
    """Start and end time (s) and displacement (m) of the caisson's first slide."""
    t, x, v = ts["t"], ts["caisson.x"], ts["caisson.vx"]
    start = int(np.flatnonzero(v != 0.0)[0])
    stop = start + int(np.flatnonzero(v[start:] == 0.0)[0])
    return t[start], t[stop], x[stop] - x[start - 1]


def test_caisson_slides_further_with_the_smaller_threshold() -> None:
    """The paper's finding, where it is a property of the method: the two runs are
    the same until the caisson first breaks loose (the threshold matters only once
    it moves), and that first slide carries it further with 1 mm/s than with 2 mm/s.
    Below the threshold the static coefficient still acts (Rogers et al. 2010's
    switch), so a crest that pushes only a little over mu_s N accelerates the
    caisson slowly, and with the larger threshold the crest may pass before the
    caisson reaches the dynamic regime at all.

    Measured: 6.44 mm against 5.85 mm (4.6 against 0.1 mm before the surface's
    fringe stopped falling freely). Later slides start from different states, and
    with the crests at mu_s N within about 1% whether a crest moves the caisson at
    all is a knife edge (in one build, at 14.5 s, one run slid 9.4 mm, the other
    0.04 mm; now they end at 5.57 and 6.00 cm): the
    order of the totals at 15 s is not a property of the method, so it is printed,
    not asserted."""
    slides = {v: first_slide(full_caisson(v).timeseries) for v in (0.001, 0.002)}
    for v, (t0, t1, dx) in slides.items():
        x = full_caisson(v).timeseries["caisson.x"] - 5.0
        print(f"threshold {v * 1000:g} mm/s: first slide {t0:.2f} to {t1:.2f} s, {dx * 1000:+.2f} mm; "
              f"{x[-1] * 100:+.2f} cm at 15 s")
    assert slides[0.001][0] == slides[0.002][0]     # the same state up to the first slide
    assert slides[0.001][2] > slides[0.002][2] > -1e-6
