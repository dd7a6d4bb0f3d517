"""Scenes that used to be refused (issue 12): a paddle of height 0 (still water, the
paddle at rest, so a sweep over heights may start at 0) and a scene without water
(bodies and solids only: no particle, no pressure unknown)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, SceneError, load_scene, run  # noqa: E402
from picin_rs.errors import PicinError  # noqa: E402

CASES = Path(__file__).resolve().parents[1] / "cases"
G = 9.81


def dry_tank(t_end: float, bodies: list, **extra) -> Scene:
    d = {"simulation": {"dimension": 2, "dx": 0.05, "t_end": t_end},
         "domain": {"min": [0.0, 0.0], "max": [1.0, 1.0]},
         "body": bodies, "output": {"interval": 0.01}}
    d.update(extra)
    return Scene.from_dict(d)


def test_a_box_dropped_in_an_empty_tank_falls_at_g_and_lands_on_the_floor() -> None:
    z0, half = 0.6, 0.05
    r = run(dry_tank(0.6, [{"name": "box", "box": {"size": [0.2, 2 * half]}, "center": [0.5, z0], "density": 500.0}]))
    ts, s = r.timeseries, r.summary
    assert s["status"] == "ok" and s["particles"] == 0
    t = ts["t"]
    landing = math.sqrt(2 * (z0 - half) / G)
    falling = t < landing - 0.02
    assert falling.sum() > 20
    # Free fall: v = -g t exactly; the pose within the explicit update's g t dt of the parabola.
    np.testing.assert_allclose(ts["box.vz"][falling], -G * t[falling], rtol=1e-9, atol=1e-12)
    dt_max = float(ts["dt"][1:].max())
    assert np.all(np.abs(ts["box.z"][falling] - (z0 - 0.5 * G * t[falling] ** 2)) <= G * t[falling] * dt_max + 1e-12)
    assert np.all(ts["box.x"] == 0.5) and np.all(ts["box.vx"] == 0.0)
    # On the floor, at rest, and no water anywhere.
    rest = t > landing + 0.05
    assert np.all(np.abs(ts["box.z"][rest] - half) < 0.25 * 0.05) and np.all(np.abs(ts["box.vz"][rest]) < 1e-9)
    assert np.all(ts["fluid.volume"] == 0.0) and np.all(ts["fluid.kinetic_energy"] == 0.0)
    assert np.all(np.isnan(ts["fluid.x_max"])) and np.all(ts["box.fz"] == 0.0)


def test_the_friction_block_case_has_no_water_and_gives_the_coulomb_answer() -> None:
    scene = load_scene(CASES / "friction_block.toml")
    assert scene.data["fluid"]["region"] == []
    b = scene.data["body"][0]
    mass = b["density"] * b["box"]["size"][0] * b["box"]["size"][1]
    normal, force = mass * G, b["force"][0]
    oracle = (force - b["friction"]["dynamic"] * normal) / mass
    r = run(scene)
    assert r.summary["particles"] == 0
    ts = r.timeseries
    a = np.polyfit(ts["t"][1:], ts["block.vx"][1:], 1)[0]
    print(f"\nfriction_block (dry): a = {a:.6f} m/s^2, oracle {oracle:.6f}")
    assert a == pytest.approx(oracle, rel=1e-6)
    held = run(load_scene(CASES / "friction_block.toml", ["body.block.force=[24.525, 0]"])).timeseries
    assert np.abs(held["block.x"] - 0.3).max() < 1e-12


@pytest.mark.parametrize("region", [
    {"box": {"min": [0.0, 0.0], "max": [1.0, 0.1]}},          # all inside the bed
    {"box": {"min": [0.0, 0.5], "max": [1.0, 0.5001]}},       # thinner than the particle spacing
], ids=["inside-solid", "too-thin"])
def test_a_region_that_seeds_no_particle_is_refused(region: dict) -> None:
    scene = dry_tank(0.1, [], fluid={"region": [region]}, solid=[{"name": "bed", "box": {"min": [0, 0], "max": [1, 0.2]}}])
    with pytest.raises((SceneError, PicinError)) as e:
        run(scene)
    msg = str(e.value)
    assert msg.startswith("fluid.region: the regions contain no particle") and "\n" not in msg, msg


def test_a_paddle_of_height_zero_stays_at_rest_in_still_water() -> None:
    """The wavemaker at H = 0 and at its H = 0.05 m, a gauge 0.5 m from the paddle:
    at H = 0 the paddle never moves and the surface keeps only the particles' noise
    (measured: a range of 3.5 and 4.5 mm over 1 to 2 s, seeds 0 and 1, against 30 and
    27 mm with waves)."""
    over = ["simulation.dx=0.05", "simulation.t_end=2.0", "paddle.paddle.ramp=0.5", "gauge.g1.x=0.6"]
    still = run(load_scene(CASES / "wavemaker.toml", [*over, "paddle.paddle.wave.height=0"])).timeseries
    waves = run(load_scene(CASES / "wavemaker.toml", over)).timeseries
    assert np.all(still["paddle.x"] == 0.0)
    assert np.abs(waves["paddle.x"]).max() > 0.01
    late = still["t"] >= 1.0
    r_still, r_waves = np.ptp(still["g1.surface"][late]), np.ptp(waves["g1.surface"][late])
    print(f"\nheight 0: g1 range {r_still * 1e3:.1f} mm over 1 to 2 s, against {r_waves * 1e3:.1f} mm with H = 0.05 m")
    assert r_still < 0.3 * r_waves
    assert np.abs(still["g1.surface"] - 0.3).max() < 0.25 * 0.05


def test_a_dry_run_writes_and_reads_back_its_frames_and_pictures(tmp_path: Path) -> None:
    """Frames of no particle (meshio writes them but cannot read them back) are read as
    empty, so `picin plot` draws a dry run too: the body on the bed, no water."""
    pytest.importorskip("matplotlib")
    from picin_rs.frames import frame_times, read_frame
    from picin_rs.plot import plot_run
    scene = dry_tank(0.3, [{"name": "box", "box": {"size": [0.2, 0.1]}, "center": [0.5, 0.5], "density": 500.0}],
                     solid=[{"name": "bed", "box": {"min": [0, 0], "max": [1, 0.1]}}],
                     output={"interval": 0.05, "frames": True})
    run(scene, tmp_path / "run")
    assert len(frame_times(tmp_path / "run")) == 7
    f = read_frame(tmp_path / "run")
    assert f.positions.shape == (0, 3) and f.pressure.shape == (0,) and f.velocity.shape == (0, 3)
    assert len(f.bodies) == 1
    names = {p.name for p in plot_run(tmp_path / "run")}
    assert {"fluid.png", "bodies.png", "snapshot.png", "animation.gif"} <= names, names
