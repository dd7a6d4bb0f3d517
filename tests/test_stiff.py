"""Stiff and extreme cases (``cases/stiff``): what breaks weaker solvers.

Each case either runs to its end with finite, physically bounded outputs, or is
refused up front with one line that names the key and what to change. The bounds
are physical, not measured figures: energy never exceeds what the initial state
and gravity can supply, bodies never pass through walls, and an incompressible
fluid never sits lower than it does at rest. Tolerances are stated at the top of
each test; ``pytest -s`` prints what was measured.

Also here: a run that blows up stops with a clear message, keeps its rows and
exits 3, and never writes a non-finite value; and a scene pays only for the
phases it needs (summary.json's ``phases``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

import picin_rs
from picin_rs import Scene, SceneError, cli, load_scene, run
from picin_rs.outputs import read_timeseries

CASES = Path(__file__).resolve().parents[1] / "cases" / "stiff"
G = 9.81
RHO = 1000.0


def run_case(name: str, out: Path, *overrides: str) -> dict[str, np.ndarray]:
    """Run ``cases/stiff/NAME.toml`` into ``out``; return timeseries.csv as read back.

    Asserts the run reached its end and that every value in the file is finite.
    """
    r = run(load_scene(CASES / f"{name}.toml", list(overrides)), out, threads=2)
    assert r.summary["status"] == "ok", r.summary["status"]
    ts = read_timeseries(out / "timeseries.csv")
    bad = [c for c, v in ts.items() if not np.isfinite(v).all()]
    assert not bad, f"non-finite values in {bad}"
    assert len(ts["t"]) == r.summary["rows"] and ts["t"][-1] == pytest.approx(r.summary["t_end"])
    return ts


def body_energy(ts: dict[str, np.ndarray], name: str, mass: float) -> np.ndarray:
    """Kinetic energy of body ``name``'s translation, J per m (rotation left out:
    the bounds below cap the total from above, so leaving a term out only weakens them)."""
    return 0.5 * mass * (ts[f"{name}.vx"] ** 2 + ts[f"{name}.vz"] ** 2)


def circle_body(scene: Scene) -> tuple[str, float, float, float, float]:
    """Name, radius, mass (kg per m), initial height and initial speed of the scene's one body."""
    b = scene.data["body"][0]
    r = b["circle"]["radius"]
    mass = b["density"] * math.pi * r * r
    return b["name"], r, mass, b["center"][1], math.hypot(*b["velocity"])


def energy_available(ts: dict[str, np.ndarray], name: str, mass: float, volume: float, z0: float) -> np.ndarray:
    """The most kinetic energy gravity can have given the fluid and body when the body
    has moved from height z0 to ``ts[name.z]``, J per m.

    The water starts flat and at rest, its lowest state, so its potential energy can
    only fall by what the body's rise makes room for: at most rho g V (z - z0) when the
    body rises, nothing when it sinks (Archimedes, with the displaced volume at most V).
    The body gives m g (z0 - z).

    Positions are moved at the start of a step with the velocity of the step before
    (symplectic Euler), so a row's ``z`` is one step behind its ``vz``; the height that
    goes with ``vz`` is ``z + vz dt``.
    """
    dz = ts[f"{name}.z"] + ts[f"{name}.vz"] * ts["dt"] - z0
    return G * (-mass * dz + RHO * volume * np.maximum(dz, 0.0))


# ----------------------------------------------------------------------------- bodies

def test_light_body_rises_and_floats(tmp_path: Path) -> None:
    """Density ratio 0.01: bounded energy, no jump higher than its speed allows, floats."""
    energy_tolerance = 0.05      # of the available energy; covers the body's discrete displaced volume
    scene = load_scene(CASES / "light_body.toml")
    name, r, mass, z0, _ = circle_body(scene)
    ts = run_case("light_body", tmp_path)
    ke = ts["fluid.kinetic_energy"] + body_energy(ts, name, mass)
    bound = energy_available(ts, name, mass, math.pi * r * r, z0)
    speed = np.hypot(ts[f"{name}.vx"], ts[f"{name}.vz"])
    level = 0.4
    top = ts[f"{name}.z"].max()
    print(f"light body: max speed {speed.max():.2f} m/s, top of centre {top:.3f} m, kinetic energy "
          f"at most {np.max(ke / np.maximum(bound, 1e-9)):.2f} of the available, final z {ts[f'{name}.z'][-1]:.3f} m")
    assert np.all(ke <= (1 + energy_tolerance) * bound + 1e-9)
    # Ballistic: above the water the centre rises at most v^2 / 2g past the surface (+ r, + one cell).
    assert top <= level + r + speed.max() ** 2 / (2 * G) + scene.data["simulation"]["dx"]
    # It floats: over the last half second the centre stays above the still level.
    assert ts[f"{name}.z"][ts["t"] >= ts["t"][-1] - 0.5].min() > level - r


@pytest.mark.parametrize("case", ["heavy_body", "fast_impact"])
def test_heavy_body_hits_the_floor_and_not_through_it(case: str, tmp_path: Path) -> None:
    """Density ratio 20 dropped from the air, and a 10 m/s impact: energy bounded by the
    initial energy, never through the floor, at rest on it at the end (heavy case)."""
    energy_tolerance = 0.05          # of the initial energy + the work of gravity
    floor_tolerance = 0.25           # cells a body may sink into the floor (the contact's band)
    scene = load_scene(CASES / f"{case}.toml")
    dx = scene.data["simulation"]["dx"]
    name, r, mass, z0, v0 = circle_body(scene)
    ts = run_case(case, tmp_path)
    ke = ts["fluid.kinetic_energy"] + body_energy(ts, name, mass)
    bound = 0.5 * mass * v0**2 + energy_available(ts, name, mass, math.pi * r * r, z0)
    lowest = (ts[f"{name}.z"] - r).min()
    speed = np.hypot(ts[f"{name}.vx"], ts[f"{name}.vz"])
    print(f"{case}: lowest point {lowest / dx:+.3f} cells, kinetic energy at most "
          f"{np.max(ke / np.maximum(bound, 1e-9)):.3f} of the bound, smallest dt {ts['dt'][1:].min():.2e} s, "
          f"final speed {speed[-1]:.2e} m/s (vertical {ts[f'{name}.vz'][-1]:+.2e})")
    assert np.all(ke <= (1 + energy_tolerance) * bound)
    assert lowest > -floor_tolerance * dx
    # The CFL rule sees the body: dt <= cfl dx / (|v| + sqrt(g dx)) with |v| the body's speed
    # at the start of the step, at least its speed at the end less what gravity adds (g dt).
    cfl = scene.data["simulation"]["cfl"]
    start = np.maximum(speed[1:] - G * ts["dt"][1:], 0.0)
    assert np.all(ts["dt"][1:] <= (1 + 1e-9) * cfl * dx / (start + math.sqrt(G * dx)))
    if case == "heavy_body":
        assert abs(ts[f"{name}.z"][-1] - r) < 0.5 * dx
        # Settled: no vertical motion, against an impact speed of about 2.6 m/s. The
        # circle has no friction, so the sloshing water may roll it along the floor.
        assert abs(ts[f"{name}.vz"][-1]) < 0.02   # m/s


def test_body_touching_a_wall_at_start(tmp_path: Path) -> None:
    """A box with its face on the tank wall at t = 0: never into the wall, floats."""
    wall_tolerance = 0.25            # cells
    scene = load_scene(CASES / "body_at_wall.toml")
    dx = scene.data["simulation"]["dx"]
    w, h = scene.data["body"][0]["box"]["size"]
    ts = run_case("body_at_wall", tmp_path)
    # Half extents of the (possibly rolled) box along x and z.
    c, sn = np.abs(np.cos(ts["box.angle"])), np.abs(np.sin(ts["box.angle"]))
    left = ts["box.x"] - (w / 2 * c + h / 2 * sn)
    bottom = ts["box.z"] - (w / 2 * sn + h / 2 * c)
    print(f"body at wall: leftmost point {left.min() / dx:+.3f} cells from the wall, lowest "
          f"{bottom.min() / dx:+.2f} cells above the floor, x in [{ts['box.x'].min():.3f}, "
          f"{ts['box.x'].max():.3f}] m")
    assert left.min() >= -wall_tolerance * dx
    assert bottom.min() >= -wall_tolerance * dx
    assert ts["box.z"].max() < 0.8 - h / 2
    # It floats (density 500, released with its centre at the still level 0.3 m): its top
    # never goes below that level.
    assert ts["box.z"].min() + h / 2 > 0.3


# ----------------------------------------------------------------------------- fluid

def test_very_viscous_fluid_keeps_the_cfl_step(tmp_path: Path) -> None:
    """nu = 1 m^2/s: the implicit viscous solve keeps dt at the CFL limit, far above the
    explicit viscous limit dx^2 / (2 D nu), and the honey slumps slower than water."""
    scene = load_scene(CASES / "viscous.toml")
    s = scene.data["simulation"]
    dx, cfl, nu = s["dx"], s["cfl"], scene.data["fluid"]["viscosity"]
    explicit_limit = dx * dx / (2 * 2 * nu)
    cfl_ceiling = cfl * dx / math.sqrt(G * dx)          # the step with the fluid at rest
    ts = run_case("viscous", tmp_path / "honey")
    water = run_case("viscous", tmp_path / "water", "fluid.viscosity=0.0")
    dt = ts["dt"][1:]
    print(f"viscous: dt {dt.min():.2e} to {dt.max():.2e} s, CFL ceiling {cfl_ceiling:.2e} s, explicit "
          f"viscous limit {explicit_limit:.1e} s ({dt.min() / explicit_limit:.0f}x); front "
          f"{ts['fluid.x_max'][-1]:.3f} m against water's {water['fluid.x_max'][-1]:.3f} m")
    assert dt.max() <= cfl_ceiling * (1 + 1e-9)
    # The CFL step, not the viscous one: an explicit scheme would be held at the limit.
    assert dt.min() > 20 * explicit_limit
    assert ts["fluid.x_max"][-1] < water["fluid.x_max"][-1] - 0.1
    assert ts["fluid.kinetic_energy"].max() < 0.1 * water["fluid.kinetic_energy"].max()


def mean_height_and_energy(scene: Scene, times: np.ndarray,
                           visit: Callable[[Any], None] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step the core through ``times``: mean particle height against gravity (m), total
    mechanical energy (J per m, potential energy from the origin) and fluid.volume;
    ``visit`` (if given) sees the simulation at each time.

    The core's own loop, because these need the particle positions.
    """
    core = picin_rs._core
    sim = core.Simulation(scene.to_json(), 2)
    s, d = scene.data["simulation"], scene.data["domain"]
    g = np.array(d["gravity"], dtype=float)
    up = -g / np.linalg.norm(g)
    m = scene.data["fluid"]["density"] * s["dx"] ** s["dimension"] / s["particles_per_cell"]
    height, energy, volume = [], [], []
    for t in times:
        if t > 0:
            sim.advance_to(float(t))
        x = sim.particle_positions()
        diag = dict(sim.diagnostics())
        assert all(math.isfinite(v) for v in diag.values()), diag
        height.append((x @ up).mean())
        # The energy pairs the new velocities with the positions one step ahead: symplectic
        # Euler moves the particles with them at the start of the next step.
        ahead = (x + sim.particle_velocities() * sim.last_dt) @ up
        energy.append(m * np.linalg.norm(g) * ahead.sum() + diag["fluid.kinetic_energy"])
        volume.append(diag["fluid.volume"])
        if visit is not None:
            visit(sim)
    return np.array(height), np.array(energy), np.array(volume)


def test_cfl_at_the_limit_runs_bounded(tmp_path: Path) -> None:
    """cfl = 1, the largest accepted: a dam break to rest, finite, its energy never above
    the initial energy.

    The energy pairs each row's velocities with positions one step ahead; near the walls,
    where the advection clamps, those are off by at most one step's travel, cfl dx, which
    is the tolerance: M g cfl dx.
    """
    scene = load_scene(CASES / "cfl_1.toml")
    s = scene.data["simulation"]
    run_case("cfl_1", tmp_path)
    height, energy, _ = mean_height_and_energy(scene, np.linspace(0.0, s["t_end"], 13))
    mass = RHO * 0.4 * 0.4
    tolerance = mass * G * s["cfl"] * s["dx"]
    rest = 0.4 * 0.4 / (scene.data["domain"]["max"][0] - scene.data["domain"]["min"][0]) / 2
    print(f"cfl 1: energy at most {energy.max() - energy[0]:+.2f} J from the initial (tolerance "
          f"{tolerance:.1f} J, available {energy[0] - mass * G * rest:.1f} J); lowest mean height "
          f"{height.min() / rest:.3f} of the rest state's")
    assert energy.max() <= energy[0] + tolerance


@pytest.mark.parametrize("case", ["cfl_2", "cfl_5"])
def test_cfl_above_1_is_refused_up_front(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """cfl 2 and 5: refused by the loader and by the core, and by the CLI with exit 2 and
    nothing written, in one line that names the key, the limit and the fix.

    Why (measured before the limit was set, cases/stiff/cfl_*.toml): the lowest mean
    particle height of a 0.4 x 0.4 m dam break in a 1.2 m tank over 4 s, against the rest
    state's, was 0.87 at cfl 0.5, 0.83 at 1, 0.69 at 2 and 0.34 at 5.
    """
    with pytest.raises(SceneError, match=r"^simulation\.cfl: must lie in \(0, 1\].*set simulation\.cfl <= 1"):
        load_scene(CASES / f"{case}.toml")
    raw = load_scene(CASES / f"{case}.toml", ["simulation.cfl=0.5"]).data
    raw["simulation"]["cfl"] = float(case.split("_")[1])
    with pytest.raises(SceneError, match=r"simulation\.cfl: must lie in \(0, 1\]"):
        picin_rs._core.Simulation(json.dumps(raw), 1)
    with pytest.raises(SystemExit) as e:
        cli.main(["run", str(CASES / f"{case}.toml"), "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("picin: error: simulation.cfl: must lie in (0, 1]")
    assert not (tmp_path / "o").exists()


def test_thin_film_slides_without_losing_water(tmp_path: Path) -> None:
    """A film two cells thick on a 10 degree incline: it stays in the tank, never sits
    lower (along gravity) than the film at rest against the downhill wall would, and
    its energy never exceeds the initial energy."""
    tolerance = 0.05                 # of the rest state's height: particle sampling of the film
    scene = load_scene(CASES / "thin_film.toml")
    ts = run_case("thin_film", tmp_path)
    times = ts["t"][:: max(1, len(ts["t"]) // 10)]
    height, energy, _ = mean_height_and_energy(scene, times)
    g = np.array(scene.data["domain"]["gravity"])
    up = -g / np.linalg.norm(g)
    # At rest the film's area A fills the tank's lowest corner (x = 1, z = 0) up to a level
    # normal to gravity: a right triangle of legs s / sin(theta) along the floor and
    # s / cos(theta) up the wall, A = s^2 / (2 sin cos), whose centroid lies 2 s / 3 above
    # the corner. No incompressible arrangement of the film sits lower.
    corner = np.array([1.0, 0.0]) @ up
    theta = math.atan2(g[0], -g[1])
    area = 0.8 * 0.02
    lowest = 2 / 3 * math.sqrt(2 * area * math.sin(theta) * math.cos(theta))
    available = energy - RHO * area * np.linalg.norm(g) * (corner + lowest)
    print(f"thin film: front {ts['fluid.x_max'].max():.3f} m, lowest mean height "
          f"{height.min() - corner:.4f} m above the corner (at rest {lowest:.4f} m), energy above "
          f"rest at most {available.max() / available[0]:.4f} of the initial, fluid.volume "
          f"{ts['fluid.volume'][0]:.4f} -> {ts['fluid.volume'][-1]:.4f} m^2")
    assert ts["fluid.x_max"].max() <= 1.0
    assert height.min() >= corner + (1 - tolerance) * lowest
    assert available.max() <= available[0] * (1 + 0.01)


# ----------------------------------------------------------------------------- long run

#: The long sloshing's water, m^2 per m: its polygon's area (depth 0.25 to 0.35 m over L = 1 m).
SLOSHING_AREA = 0.5 * (0.25 + 0.35) * 1.0
#: Its potential energy at rest, J/m: the level layer's mass at half its depth.
SLOSHING_REST_ENERGY = RHO * SLOSHING_AREA * G * SLOSHING_AREA / 2

@pytest.fixture(scope="module")
def sloshing() -> dict[str, Any]:
    """The long sloshing run, once for the tests that read it, sampled at the scene's
    output times (0.1 s), where a `picin run` of it lands its steps too."""
    scene = load_scene(CASES / "long_sloshing.toml")
    interval = scene.data["output"]["interval"]
    times = np.round(np.arange(0.0, scene.data["simulation"]["t_end"] + 1e-9, interval), 10)
    height, energy, volume = mean_height_and_energy(scene, times)
    area = SLOSHING_AREA
    particles = area / scene.data["simulation"]["dx"] ** 2 * scene.data["simulation"]["particles_per_cell"]
    rest_height = area / 1.0 / 2
    return {"times": times, "height": height, "energy": energy, "volume": volume,
            "rest_energy": SLOSHING_REST_ENERGY, "rest_height": rest_height, "particles": particles,
            "period": first_mode_period(1.0, rest_height * 2)}


def first_mode_period(length: float, depth: float) -> float:
    """Linear theory's period (s) of a closed tank's first sloshing mode."""
    k = math.pi / length
    return 2 * math.pi / math.sqrt(G * k * math.tanh(k * depth))


def period_means(times: np.ndarray, values: np.ndarray, period: float) -> np.ndarray:
    """Mean of ``values`` over the period ending at each time (NaN before the first ends)."""
    out = np.full(len(values), np.nan)
    for i, t in enumerate(times):
        if t >= period - 1e-9:
            out[i] = values[(times > t - period + 1e-9) & (times <= t + 1e-9)].mean()
    return out


def test_long_run_energy_never_grows(sloshing: dict[str, Any]) -> None:
    """Thousands of steps: the sloshing energy (above the rest state), as its mean over
    the first mode's period, never exceeds the first period's; FLIP's PIC share may
    only damp it. A single sample swings with the wave's phase by 3 to 4% of it (the
    particles' potential and the kinetic energy are measured apart), more than the
    test's margin: at the defaults samples reach 1.036 of the initial, period means
    1.0017 of the first."""
    tolerance = 0.01                 # of the first period's mean sloshing energy
    e = sloshing["energy"] - sloshing["rest_energy"]
    means = period_means(sloshing["times"], e, sloshing["period"])
    first = means[np.isfinite(means)][0]
    print(f"long run: sloshing energy over a period at most {np.nanmax(means) / first:.4f} of the "
          f"first period's, {means[-1] / first:.3f} at the end; single samples at most "
          f"{e.max() / e[0]:.4f} of the initial")
    assert np.nanmax(means) <= first * (1 + tolerance)


def sloshing_energy(times: np.ndarray, *overrides: str) -> tuple[np.ndarray, int]:
    """10 s of the long sloshing stepped through ``times``: its energy above rest as period
    means over the first period's, and the steps taken."""
    scene = load_scene(CASES / "long_sloshing.toml", ["simulation.t_end=10", *overrides])
    steps: list[int] = []
    _, energy, _ = mean_height_and_energy(scene, times, lambda sim: steps.append(sim.steps))
    means = period_means(times, energy - SLOSHING_REST_ENERGY, first_mode_period(1.0, SLOSHING_AREA))
    return means / means[np.isfinite(means)][0], steps[-1]


def test_leapfrog_keeps_a_swinging_step_from_pumping_the_sloshing() -> None:
    """The step swings with the wave (it follows the held particle speed and lands on the
    output times). Symplectic Euler moves the particles over each step's own length while
    the kick spans it, a leapfrog whose drift and kick disagree by half each change of
    the step, and the swing pumps the wave; leapfrog (the default) moves them over the
    mean of the last step and this one. So, by leapfrog: 10 s of the long sloshing keep
    the same energy stepped as a run steps it (landing on every 0.1 s) and at a constant
    0.01 s step (where both integrators agree), within 2%, and its period means stay
    within 1% of the first period's. Measured: 0.955 and 0.968 at 10 s, period means at
    most 1.0043; by symplectic Euler 1.025, and 1.035 at 6.8 s. With the earlier defaults
    (`surface_backtrace = "linear"`, `pic_share = "per_step"`): 0.910 and 0.908 by
    leapfrog, 0.963 by symplectic Euler (BENCHMARKS.md "The step's swing pumped the waves")."""
    max_difference, tolerance = 0.02, 0.01
    landing = np.round(np.arange(0.0, 10.0 + 1e-9, 0.1), 10)
    constant = np.round(np.arange(0.0, 10.0 + 1e-9, 0.01), 10)
    held, steps = sloshing_energy(constant)
    assert steps == len(constant) - 1, "the CFL step fell below 0.01 s: the constant step is not constant"
    measured = {}
    for integrator in ("leapfrog", "symplectic_euler"):
        as_run, _ = sloshing_energy(landing, f"simulation.integrator={integrator}")
        measured[integrator] = (as_run[-1], np.nanmax(as_run))
        print(f"10 s of the long sloshing by {integrator}: energy at the end {as_run[-1]:.4f} stepped as "
              f"a run, {held[-1]:.4f} at a constant 0.01 s step; period means at most "
              f"{np.nanmax(as_run):.4f} of the first's")
    end, most = measured["leapfrog"]
    assert abs(end - held[-1]) <= max_difference
    assert most <= 1 + tolerance


def test_long_run_volume_drift_is_bounded(sloshing: dict[str, Any]) -> None:
    """Volume drift over the long run within 2%, and the mean height never below the
    rest state's (an incompressible layer cannot sit lower). Measured 0.2% at 0.1 s
    sampling (session 15; on earlier builds 1.1%, seeds 1 to 3 1.0, 1.2, 1.1%, growing
    on slowly, 2.4% at 80 s). It was 14%
    while the surface's fringe fell freely onto the liquid, and 1.8% while the
    fringe's cell was not divergence free (rust/src/sim/simulation.rs `known_faces`,
    `close_fringe_divergence`)."""
    tolerance = 0.02                 # the level-set volume's noise on a flat surface at 4 ppc is below 1%
    v, h = sloshing["volume"], sloshing["height"]
    drift = np.abs(v / v[0] - 1).max()
    print(f"long run: volume drift up to {100 * drift:.1f}%, lowest mean height "
          f"{h.min():.4f} m against {sloshing['rest_height']:.4f} m at rest")
    assert drift < tolerance
    assert h.min() >= (1 - tolerance) * sloshing["rest_height"]


# ----------------------------------------------------------------------------- blow-ups

def test_non_finite_diagnostics_never_reach_the_file(fake_core: Any, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """Should the core's own checks miss a NaN, the driver stops before writing it:
    rows up to the last good one stay, the status names the column, the CLI exits 3."""
    diagnostics = fake_core.diagnostics

    def poisoned(self: Any) -> list[tuple[str, float]]:
        d = diagnostics(self)
        return [(n, math.nan if n == "fluid.kinetic_energy" and self.time > 0.05 else v) for n, v in d]

    fake_core.diagnostics = poisoned
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text((CASES / "viscous.toml").read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        cli.main(["run", str(scene_file), "--out", str(out), "-q"])
    assert e.value.code == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "fluid.kinetic_energy not finite" in err[0] and "simulation.cfl" in err[0]
    ts = read_timeseries(out / "timeseries.csv")
    assert len(ts["t"]) == 2 and all(np.isfinite(v).all() for v in ts.values())   # t = 0 and 0.05
    summary = json.loads((out / "summary.json").read_text())
    assert "fluid.kinetic_energy not finite" in summary["status"] and summary["rows"] == 2


@pytest.mark.parametrize("density,says", [
    (10.0, "cells (stopping above 4"),                     # the CFL check: ratio 0.01
    (50.0, "over 50 times the free-fall speed"),           # the speed check: ratio 0.05
])
def test_explicit_coupling_of_a_light_body_blows_up_cleanly(density: float, says: str, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A real blow-up: the paper's explicit (staggered) coupling with a light body (the
    added-mass instability). The run stops at the first bad step with one line saying what
    to change, keeps its rows, writes the reason as the status and exits 3."""
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        cli.main(["run", str(CASES / "light_body.toml"), "--out", str(out), "-q",
                  "--set", 'body.light.coupling="explicit"', "--set", f"body.light.density={density}"])
    assert e.value.code == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and says in err[0], err
    assert 'set body.light.coupling = "implicit"' in err[0] and "simulation.cfl" in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert says in summary["status"] and summary["t_reached"] < summary["t_end"]
    ts = read_timeseries(out / "timeseries.csv")
    assert len(ts["t"]) == summary["rows"] >= 1 and all(np.isfinite(v).all() for v in ts.values())


def test_pressure_solver_that_cannot_converge_stops_the_run(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A real scene whose pressure solve cannot converge (MIC(0)-PCG asked for a relative
    residual double precision cannot reach): exit 3, one line naming the keys to change."""
    scene = tmp_path / "scene.toml"
    scene.write_text((CASES / "viscous.toml").read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        cli.main(["run", str(scene), "--out", str(out), "-q", "--set", "fluid.viscosity=0.0",
                  "--set", 'simulation.pressure_solver="pcg"', "--set", "simulation.pressure_tolerance=1e-300"])
    assert e.value.code == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "pressure solve did not converge" in err[0], err
    assert "simulation.pressure_tolerance" in err[0] and "simulation.cfl" in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert "did not converge" in summary["status"]
    ts = read_timeseries(out / "timeseries.csv") if (out / "timeseries.csv").exists() else {}
    assert all(np.isfinite(v).all() for v in ts.values())


# ----------------------------------------------------------------------------- phases

def _dam_break(**extra: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "simulation": {"dimension": 2, "dx": 0.02, "t_end": 0.1, "seed": 0},
        "domain": {"min": [0.0, 0.0], "max": [1.0, 0.5]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0], "max": [0.2, 0.4]}}]},
        "output": {"interval": 0.02},
    }
    for k, v in extra.items():
        if k == "viscosity":
            d["fluid"]["viscosity"] = v
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("feature,extra,phase", [
    ("a body", {"body": [{"name": "b", "circle": {"radius": 0.05}, "center": [0.6, 0.3], "density": 500.0}]}, "structures"),
    ("a solid", {"solid": [{"name": "step", "box": {"min": [0.6, 0.0], "max": [0.8, 0.05]}}]}, "structures"),
    ("viscosity", {"viscosity": 1e-6}, "viscosity"),
    ("a gauge", {"gauge": [{"name": "g", "x": 0.5}]}, "probes"),
    ("a probe", {"probe": [{"name": "p", "position": [0.1, 0.05]}]}, "probes"),
])
def test_a_scene_pays_for_what_it_has(feature: str, extra: dict[str, Any], phase: str) -> None:
    """A plain dam break has no structures, viscosity or probes phase; adding a feature
    adds its phase (and no other optional one)."""
    optional = {"structures", "viscosity", "probes"}
    plain = run(Scene.from_dict(_dam_break()), threads=1).summary["phases"]
    assert not optional & {k for k, v in plain.items() if v > 0}, plain
    with_it = run(Scene.from_dict(_dam_break(**extra)), threads=1).summary["phases"]
    print(f"{feature}: {phase} {with_it.get(phase, 0.0) * 1e3:.2f} ms")
    assert with_it.get(phase, 0.0) > 0
    assert {k for k in optional if with_it.get(k, 0.0) > 0} == {phase}
