"""No runs that cannot end (issue 12): a scene whose step must collapse, or whose run
would take more rows, steps or particles than the stated limits, is refused up front by
the core with one line naming the key; the sensible value next to each limit is accepted.
The limits are in docs/SCENE_FORMAT.md ("Limits")."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import SceneError, _core, load_scene  # noqa: E402

CASES = Path(__file__).resolve().parents[1] / "cases"
#: The wavemaker flume at a coarse dx: a piston 0.1 m from the back wall, 0.3 m of water
#: in a 0.5 m deep, 6 m long tank.
FLUME = ["simulation.dx=0.05"]


def verdict(case: str, overrides: list[str]) -> str:
    """'ok', or the core's one-line refusal of the scene (it checks as it loads)."""
    try:
        scene = load_scene(CASES / case, overrides)
        _core.check_scene(scene.to_json())
        # Paddles are checked where the core builds them (they need the still-water depth).
        if scene.data.get("paddle"):
            _core.Simulation(scene.to_json(), 1)
    except SceneError as e:
        return str(e)
    return "ok"


@pytest.mark.parametrize("case, refused, accepted, key", [
    # The step at the fastest speed here is cfl dx / (sqrt(2 g H) + sqrt(g dx)) = 2.5e-3 s.
    ("hydrostatic.toml", ["output.interval=1e-300"], ["output.interval=1e-4"], "output.interval"),
    ("hydrostatic.toml", ["output.interval=1e-5"], ["output.interval=1e-4"], "output.interval"),
    # Rows: at most 1e7.
    ("hydrostatic.toml", ["simulation.t_end=2e5", "output.interval=0.01"],
     ["simulation.t_end=5e4", "output.interval=0.01"], "output.interval"),
    # Steps: at most 1e9 (none longer than still water's CFL step).
    ("hydrostatic.toml", ["simulation.t_end=1e12"], ["simulation.t_end=1e5"], "simulation.t_end"),
    ("hydrostatic.toml", ["simulation.cfl=1e-300"], ["simulation.cfl=0.01"], "simulation.cfl"),
    ("hydrostatic.toml", ["domain.gravity=[0.0, -1e300]"], ["domain.gravity=[0.0, -1e4]"],
     "domain.gravity"),
    # Particles: at most 1e8.
    ("hydrostatic.toml", ["simulation.dx=2.5e-4", "simulation.particles_per_cell=36"],
     ["simulation.dx=2.5e-4", "simulation.particles_per_cell=4"], "simulation.dx"),
    # A piston wave of period 1e6 s: Biesel's stroke is 4.5e4 m, the tank 6 m long.
    ("wavemaker.toml", [*FLUME, "paddle.paddle.wave.period=1e6"],
     [*FLUME, "paddle.paddle.wave.period=3.0"], "paddle.paddle.wave"),
    # A long wave that withdraws the piston behind the back wall, 0.1 m behind it.
    ("wavemaker.toml", [*FLUME, "paddle.paddle.wave.period=6.0", "paddle.paddle.wave.height=0.1"],
     [*FLUME, "paddle.paddle.wave.period=6.0", "paddle.paddle.wave.height=0.03"], "paddle.paddle.wave"),
    # A body thrown faster than 50 times the tank's free-fall speed (50 x 4.12 m/s here).
    ("floating_box.toml", ["body.box.velocity=[1e6, 0.0]"], ["body.box.velocity=[100.0, 0.0]"],
     "body.box.velocity"),
    # A ramp of a microsecond: the face would start at 2.8e4 m/s.
    ("wavemaker.toml", [*FLUME, "paddle.paddle.ramp=1e-6"], [*FLUME, "paddle.paddle.ramp=0.01"],
     "paddle.paddle.wave"),
])
def test_a_scene_that_cannot_end_is_refused_naming_the_key(case: str, refused: list[str],
                                                          accepted: list[str], key: str) -> None:
    no = verdict(case, refused)
    print(f"{' '.join(refused)}: {no}")
    assert no.startswith(f"{key}: ") and "\n" not in no, no
    assert verdict(case, accepted) == "ok", accepted
