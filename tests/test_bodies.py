"""Rigid bodies against the references of python/picin_rs/data/validation/README.md
("Floating and submerged rigid bodies"): Archimedes drafts, a neutrally
buoyant body, the friction oracle, a heavy sphere settling on the floor.

Each test names its reference and tolerance at its top and prints what it
measured (`pytest -s`). Grids are coarse (dx = 0.02 m) so the file runs in
well under a minute on 2 cores.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, run  # noqa: E402

DX = 0.02
G = 9.81
RHO = 1000.0


def tank(t_end: float, bodies: list[dict[str, Any]], **extra: Any) -> Scene:
    """A 1 m x 0.8 m tank with water 0.4 m deep and the given bodies."""
    d: dict[str, Any] = {
        "simulation": {"dimension": 2, "dx": DX, "t_end": t_end, "seed": 1},
        "domain": {"min": [0.0, 0.0], "max": [1.0, 0.8]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0], "max": [1.0, 0.4]}}]},
        "body": bodies,
        "output": {"interval": 0.05},
    }
    d.update(extra)
    return Scene.from_dict(d)


@pytest.mark.parametrize("density", [250.0, 500.0, 750.0])
def test_box_floats_at_its_archimedes_draft(density: float) -> None:
    """Archimedes: a box of height c floats with draft d = c rho_s / rho. Measured: 0.10 to
    0.21 cells deep."""
    tolerance_cells = 0.5            # mean centre height over the last second
    height, width = 0.2, 0.3
    draft = height * density / RHO
    start = 0.4 - draft + height / 2 + DX  # released one cell high
    scene = tank(4.0, [{"name": "box", "box": {"size": [width, height]}, "center": [0.5, start], "density": density, "dofs": ["z"]}])
    ts = run(scene).timeseries
    level = (ts["fluid.volume"][0] + width * draft) / 1.0   # still level with the body floating
    expected = level - draft + height / 2
    mean = ts["box.z"][ts["t"] >= 3.0].mean()
    print(f"density {density}: centre {mean:.4f} m, Archimedes {expected:.4f} m ({(mean - expected) / DX:+.2f} cells)")
    assert abs(mean - expected) < tolerance_cells * DX


def test_neutrally_buoyant_body_stays_put() -> None:
    """A body with rho_s = rho stays where it is put (issue 3). Measured: 0.021 cells; the
    still state is a discrete equilibrium (Rust: sim::tests::a_neutral_body_in_hydrostatic_water_stays_at_rest),
    what moves it here is particle noise."""
    tolerance = 0.25 * DX            # largest displacement over 2 s
    scene = tank(2.0, [{"name": "b", "circle": {"radius": 0.08}, "center": [0.5, 0.2], "density": RHO}])
    ts = run(scene).timeseries
    moved = np.hypot(ts["b.x"] - 0.5, ts["b.z"] - 0.2).max()
    weight = RHO * G * np.pi * 0.08**2
    print(f"neutral body: largest displacement {moved:.2e} m ({moved / DX:.3f} cells); "
          f"buoyancy at t = 0 {ts['b.fz'][0] / weight:.4f} of its weight, {ts['b.fz'][1:].mean() / weight:.4f} on average after")
    assert moved < tolerance
    # The first row's force is the same hydrostatic buoyancy as every later row's.
    assert abs(ts["b.fz"][0] / weight - 1) < 0.01


def test_heavy_sphere_settles_on_the_floor() -> None:
    """A heavy body sinks and comes to rest on the floor, never through it."""
    radius = 0.06
    scene = tank(2.0, [{"name": "ball", "circle": {"radius": radius}, "center": [0.5, 0.3], "density": 5000.0}])
    ts = run(scene).timeseries
    lowest = (ts["ball.z"] - radius).min()
    final_vz = abs(ts["ball.vz"][-1])
    print(f"heavy sphere: lowest point {lowest:+.4f} m above the floor, final vertical speed {final_vz:.2e} m/s")
    assert lowest > -0.25 * DX
    assert abs(ts["ball.z"][-1] - radius) < 0.5 * DX
    assert final_vz < 1e-3


@pytest.mark.parametrize("water", [True, False], ids=["pool", "dry"])
@pytest.mark.parametrize("push", [0.5, 2.0])
def test_friction_oracle(push: float, water: bool) -> None:
    """Coulomb friction with the static/dynamic switch (Rogers et al. 2010):
    a block of mass M pressed onto a bed with normal force N = M g and pushed
    with F holds while F <= mu_s N; sliding, it accelerates at
    a = (F - mu_d N) / M. The same with a pool at the far end and with no water
    at all (issue 12: a scene without water runs its bodies alone)."""
    mu_s, mu_d = 0.5, 0.3
    tolerance = 0.02                  # relative, on the acceleration
    size, density = [0.1, 0.05], 2000.0
    mass = density * size[0] * size[1]
    normal = mass * G
    force = push * mu_s * normal
    bed_top = 0.1
    scene = tank(
        0.2,
        [{"name": "block", "box": {"size": size}, "center": [0.3, bed_top + size[1] / 2], "density": density, "dofs": ["x"],
          "force": [force, 0.0], "friction": {"against": "bed", "static": mu_s, "dynamic": mu_d, "threshold_velocity": 1e-3}}],
        solid=[{"name": "bed", "box": {"min": [0.0, 0.0], "max": [1.0, bed_top]}}],
        fluid={"region": [{"box": {"min": [0.8, bed_top], "max": [1.0, 0.2]}}] if water else []},
    )
    result = run(scene)
    ts = result.timeseries
    assert (result.summary["particles"] > 0) == water
    t, x = ts["t"], ts["block.x"] - 0.3
    if push <= 1.0:
        print(f"F = {push} mu_s N: largest displacement {np.abs(x).max():.2e} m")
        assert np.abs(x).max() < 1e-9
        assert np.allclose(ts["block.friction"][1:], -force, rtol=1e-9)
    else:
        expected = (force - mu_d * normal) / mass
        a = np.polyfit(t[1:], ts["block.vx"][1:], 1)[0]
        print(f"F = {push} mu_s N: acceleration {a:.4f} m/s^2, oracle {expected:.4f} ({a / expected - 1:+.2%})")
        assert abs(a / expected - 1) < tolerance


@pytest.mark.parametrize("threshold", [0.005, 0.02])
def test_friction_switches_at_the_threshold_velocity(threshold: float) -> None:
    """The static/dynamic switch (Rogers et al. 2010): a block pushed a little over
    mu_s N breaks loose under the static coefficient, accelerating at
    (F - mu_s N) / M until it passes the threshold velocity, then at
    (F - mu_d N) / M; so a larger threshold leaves it slower."""
    mu_s, mu_d = 0.5, 0.3
    size, density = [0.1, 0.05], 2000.0
    mass = density * size[0] * size[1]
    normal = mass * G
    force = 1.2 * mu_s * normal
    bed_top = 0.1
    scene = tank(
        0.2,
        [{"name": "block", "box": {"size": size}, "center": [0.3, bed_top + size[1] / 2], "density": density, "dofs": ["x"],
          "force": [force, 0.0], "friction": {"against": "bed", "static": mu_s, "dynamic": mu_d, "threshold_velocity": threshold}}],
        solid=[{"name": "bed", "box": {"min": [0.0, 0.0], "max": [1.0, bed_top]}}],
        fluid={"region": [{"box": {"min": [0.8, bed_top], "max": [1.0, 0.2]}}]},
        output={"interval": 0.002},   # steps of at most 2 ms
    )
    ts = run(scene).timeseries
    t, v = ts["t"], ts["block.vx"]
    a_static, a_dynamic = (force - mu_s * normal) / mass, (force - mu_d * normal) / mass
    t_switch = threshold / a_static
    oracle = np.where(t < t_switch, a_static * t, threshold + a_dynamic * (t - t_switch))
    # The switch falls on a step, so the velocity may be off by the difference
    # of the two accelerations over the largest step.
    tolerance = (a_dynamic - a_static) * ts["dt"].max() + 1e-9
    print(f"threshold {threshold * 1000:g} mm/s: velocity at {t[-1]:.2f} s {v[-1]:.4f} m/s, oracle {oracle[-1]:.4f}, "
          f"with no switch {a_dynamic * t[-1]:.4f}; largest error {np.abs(v - oracle).max():.1e} (bound {tolerance:.1e})")
    assert np.abs(v - oracle).max() < tolerance
