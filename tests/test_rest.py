"""Rest states with solids and bodies (issue 11): still water beside fixed solids,
neutral bodies that stay where they are put, floating boxes at their Archimedes
draft, and a box that metacentric theory calls unstable turning over.

0.5 m of water in a 1 m x 0.8 m tank, dx = 0.02 m, 10 s, default particles
(jittered). Each test prints what it measured (`pytest -s`). The exact rest
with unjittered particles is tested in Rust (sim::tests::
solids_and_neutral_bodies_leave_unjittered_still_water_still).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, run  # noqa: E402

DX = 0.02
G = 9.81
RHO = 1000.0
DEPTH = 0.5
T_END = 10.0


def still_tank(**extra: Any) -> Scene:
    d: dict[str, Any] = {
        "simulation": {"dimension": 2, "dx": DX, "t_end": T_END},
        "domain": {"min": [0.0, 0.0], "max": [1.0, 0.8]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0], "max": [1.0, DEPTH]}}]},
        "output": {"interval": 0.05},
    }
    d.update(extra)
    return Scene.from_dict(d)


def energy_ratio(ts: dict[str, np.ndarray]) -> float:
    """Largest fluid kinetic energy over the still water's potential energy."""
    return float(ts["fluid.kinetic_energy"].max() / (RHO * G * DEPTH**2 / 2))


@pytest.fixture(scope="module")
def plain_tank_energy() -> float:
    return energy_ratio(run(still_tank()).timeseries)


@pytest.mark.parametrize("name, solid", [
    ("box in mid-water", {"box": {"min": [0.42, 0.17], "max": [0.58, 0.33]}}),
    ("box on the bed", {"box": {"min": [0.4, 0.0], "max": [0.6, 0.15]}}),
    ("berm", {"polygon": [[0.2, 0.0], [0.8, 0.0], [0.6, 0.2], [0.4, 0.2]]}),
])
def test_fixed_solids_add_no_noise_to_still_water(name: str, solid: dict[str, Any], plain_tank_energy: float) -> None:
    """A fixed solid of corners and flat faces keeps still water still: kinetic over
    potential energy at most 1e-9 over 10 s (issue 11), and no more than the plain
    tank's own. Measured 6e-30, 4e-30, 4e-30 (plain tank 5e-30); before the closed
    faces were extrapolated, 3e-4 with the box in mid-water."""
    ratio = energy_ratio(run(still_tank(solid=[{"name": "s", **solid}])).timeseries)
    print(f"{name}: kinetic/potential at most {ratio:.2e} (plain tank {plain_tank_energy:.2e})")
    assert ratio <= 1e-9
    assert ratio <= 1.5 * plain_tank_energy + 1e-12


def test_held_box_adds_no_noise_to_still_water(plain_tank_energy: float) -> None:
    """A box held as a body without degrees of freedom, as the fixed solid (measured 8e-30)."""
    body = {"name": "b", "box": {"size": [0.16, 0.16]}, "center": [0.5, 0.25], "density": RHO, "dofs": []}
    ratio = energy_ratio(run(still_tank(body=[body])).timeseries)
    print(f"held box: kinetic/potential at most {ratio:.2e} (plain tank {plain_tank_energy:.2e})")
    assert ratio <= 1e-9
    assert ratio <= 1.5 * plain_tank_energy + 1e-12


@pytest.mark.parametrize("name, shape", [
    ("box", {"box": {"size": [0.2, 0.2]}}),
    ("box turned 30 deg", {"box": {"size": [0.2, 0.2]}, "angle": math.pi / 6}),
    ("triangle", {"polygon": [[0.0, 0.0], [0.2, 0.0], [0.07, 0.17]]}),
    ("circle", {"circle": {"radius": 0.1}}),
])
def test_neutral_body_rests(name: str, shape: dict[str, Any]) -> None:
    """Issue 11: a fully submerged body of the water's density, every degree of
    freedom free, drifts at most 0.05 cells and turns at most 1e-3 rad in 10 s.
    Measured (carried surface): 0.001 cells, 1e-5 to 8e-5 rad; before, the box
    drifted 5.7 cells and turned 0.95 rad in 6 s."""
    body = {"name": "b", "center": [0.5, 0.25], "density": RHO, **shape}
    ts = run(still_tank(body=[body])).timeseries
    drift = np.hypot(ts["b.x"] - ts["b.x"][0], ts["b.z"] - ts["b.z"][0]).max() / DX
    turn = np.abs(ts["b.angle"] - ts["b.angle"][0]).max()
    print(f"neutral {name}: drift {drift:.3f} cells, rotation {turn:.1e} rad")
    assert drift <= 0.05
    assert turn <= 1e-3


@pytest.mark.parametrize("density", [250.0, 500.0, 750.0])
def test_floating_box_keeps_its_draft_and_stays_upright(density: float) -> None:
    """Issue 11: a box 0.3 m wide and 0.1 m tall (stable by its metacentric
    height), all degrees of freedom free, put at its Archimedes draft: the mean
    centre height over the last 5 s within 1% of the draft, the angle within
    0.01 rad over 10 s. Measured (carried surface): -0.13%, +0.01%, +0.11%;
    at most 4.8e-4 rad. Before the lattice kernel mass and the marking of
    cells beside the body, density 250: -7.5% and 0.048 rad."""
    width, height = 0.3, 0.1
    draft = height * density / RHO
    centre = DEPTH - draft + height / 2   # the seeded water keeps its level around the body
    body = {"name": "b", "box": {"size": [width, height]}, "center": [0.5, centre], "density": density}
    ts = run(still_tank(body=[body])).timeseries
    late = ts["t"] >= T_END / 2
    error = (ts["b.z"][late].mean() - centre) / draft
    turn = np.abs(ts["b.angle"]).max()
    print(f"floating box, density {density}: draft error {error:+.2%}, largest angle {turn:.1e} rad")
    assert abs(error) <= 0.01
    assert turn <= 0.01


@pytest.mark.parametrize("name, shape", [
    ("box", {"box": {"size": [0.2, 0.2, 0.2]}}),
    ("sphere", {"sphere": {"radius": 0.1}}),
])
def test_neutral_body_rests_in_3d(name: str, shape: dict[str, Any]) -> None:
    """Issue 11 in 3D: 0.48 m of water in a 0.8 m cube, dx = 0.04 m (the surface on a
    cell face, as in the 2D tank), a neutral body, all degrees of freedom free, 10 s:
    drift at most 0.05 cells, rotation at most 1e-3 rad. Measured (carried surface):
    0 cells and 0 rad to round-off, kinetic/potential energy 3e-19. (With the
    surface at a cell centre, 0.5 m deep, the plain tank's own flow, 4e-6 of its
    potential energy even with unjittered particles, moves the box 0.02 cells and
    turns it 8e-3 rad.)"""
    dx, depth = 0.04, 0.48
    scene = Scene.from_dict({
        "simulation": {"dimension": 3, "dx": dx, "t_end": T_END},
        "domain": {"min": [0.0, 0.0, 0.0], "max": [0.8, 0.8, 0.8]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0, 0.0], "max": [0.8, 0.8, depth]}}]},
        "body": [{"name": "b", "center": [0.4, 0.4, 0.24], "density": RHO, **shape}],
        "output": {"interval": 0.05},
    })
    ts = run(scene).timeseries
    drift = np.sqrt(sum((ts[k] - ts[k][0]) ** 2 for k in ("b.x", "b.y", "b.z"))).max() / dx
    turn = (2 * np.arccos(np.clip(np.abs(ts["b.qw"]), 0.0, 1.0))).max()
    print(f"neutral 3D {name}: drift {drift:.3f} cells, rotation {turn:.1e} rad")
    assert drift <= 0.05
    assert turn <= 1e-3


def test_box_unstable_by_metacentric_theory_turns_over() -> None:
    """A box of density 500, 0.1 m wide and 0.2 m tall: its metacentre lies below its
    centre of gravity (BM = b^2 / (12 d) = 0.017 m < BG = 0.05 m), so it turns onto
    its side. Measured: it ends at 1.54 rad (1.60 without the carried surface)."""
    body = {"name": "b", "box": {"size": [0.1, 0.2]}, "center": [0.5, DEPTH], "density": 500.0}
    ts = run(still_tank(body=[body])).timeseries
    final = abs(ts["b.angle"][-1])
    print(f"unstable box: angle at {T_END} s {final:.2f} rad, largest {np.abs(ts['b.angle']).max():.2f} rad")
    assert abs(final - math.pi / 2) < 0.2
