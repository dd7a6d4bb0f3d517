"""Frames (``output.frames = true``) and the pictures made from them (``picin plot``).

Each run here is a few hundred particles for a few steps, so the file is quick on 2 cores.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from picin_rs import PicinError, cli, load_scene, run
from picin_rs.frames import frame_times, paddle_face, read_frame, read_solids

meshio = pytest.importorskip("meshio")

RHO_G = 1000.0 * 9.81
DEPTH = 0.5
DX = 0.05

#: Still water 0.5 m deep (10 cells) in a 1 x 0.8 m tank: p = rho g (h - z).
STILL = f"""\
[simulation]
dimension = 2
dx = {DX}
t_end = 0.1

[domain]
min = [0.0, 0.0]
max = [1.0, 0.8]

[[fluid.region]]
box = {{ min = [0.0, 0.0], max = [1.0, {DEPTH}] }}

[[gauge]]
name = "g1"
x = 0.5

[[probe]]
name = "p1"
position = [0.3, 0.2]

[output]
interval = 0.05
frames = true
"""

#: The same tank with a fixed block, a floating box and a piston paddle.
STRUCTURES = STILL.replace("min = [0.0, 0.0], max = [1.0, 0.5] }",
                           "min = [0.2, 0.0], max = [1.0, 0.5] }") + """
[[solid]]
name = "block"
box = { min = [0.7, 0.0], max = [1.0, 0.15] }

[[paddle]]
name = "pad"
kind = "piston"
x = 0.15
wave = { height = 0.02, period = 1.0 }

[[body]]
name = "float"
box = { size = [0.2, 0.1] }
center = [0.45, 0.5]
density = 500.0
"""

#: A small 3D tank with a box body, for the triangle outlines.
SCENE_3D = """\
[simulation]
dimension = 3
dx = 0.1
t_end = 0.05

[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]

[[fluid.region]]
box = { min = [0.0, 0.0, 0.0], max = [1.0, 0.5, 0.4] }

[[body]]
name = "cube"
box = { size = [0.2, 0.2, 0.2] }
center = [0.5, 0.25, 0.7]
density = 800.0

[output]
interval = 0.025
frames = true
"""


@pytest.fixture(scope="module")
def still_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("still")
    (d / "scene.in.toml").write_text(STILL, encoding="utf-8")
    run(load_scene(d / "scene.in.toml"), d / "run")
    return d / "run"


def _pvd(path: Path) -> list[tuple[float, str]]:
    root = ET.parse(path).getroot()  # raises on anything but well-formed XML
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]


def test_every_row_has_a_frame_listed_in_the_pvd(still_run: Path) -> None:
    ts = np.loadtxt(still_run / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
    for name in ("particles", "grid"):
        entries = _pvd(still_run / "frames" / f"{name}.pvd")
        assert [t for t, _ in entries] == pytest.approx(ts[:, 0].tolist(), abs=1e-12)
        assert all((still_run / "frames" / f).is_file() for _, f in entries)
    assert not (still_run / "frames" / "bodies.pvd").exists()  # no bodies, no paddle
    assert frame_times(still_run) == pytest.approx(ts[:, 0])


def test_particle_frames_read_back_with_every_particle_and_finite_fields(still_run: Path) -> None:
    import json
    particles = json.loads((still_run / "summary.json").read_text())["particles"]
    for _, f in _pvd(still_run / "frames" / "particles.pvd"):
        m = meshio.read(still_run / "frames" / f)
        assert m.points.shape == (particles, 3)
        assert np.all(m.points[:, 1] == 0.0)  # a 2D run lies in the x-z plane
        for field in ("pressure", "velocity", "speed"):
            assert np.all(np.isfinite(m.point_data[field])), field
        assert m.point_data["speed"] == pytest.approx(
            np.linalg.norm(m.point_data["velocity"], axis=1), rel=1e-6, abs=1e-9)


def test_still_water_particle_pressure_is_hydrostatic(still_run: Path) -> None:
    # Reference: p = rho g (h - z). The cell pressures are within 0.5% of it (the probe
    # validation); interpolation with ghost values adds nothing for a flat surface. Near
    # the bed (z < dx/2) the interpolation is held constant, within rho g dx / 2.
    for t in (0.0, 0.1):
        f = read_frame(still_run, t=t)
        z, p = f.positions[:, 2], f.pressure
        exact = RHO_G * (DEPTH - z)
        inner = z >= 0.5 * DX
        err = np.abs(p - exact)
        assert err[inner].max() < 0.02 * RHO_G * DEPTH, (t, err[inner].max())
        assert np.mean(err[inner]) < 0.005 * RHO_G * DEPTH, (t, np.mean(err[inner]))
        assert err[~inner].max() < 0.5 * RHO_G * DX + 0.02 * RHO_G * DEPTH
        # One point: the particles around the probe agree with the probe itself.
        near = np.hypot(f.positions[:, 0] - 0.3, z - 0.2) < 0.5 * DX
        assert near.sum() >= 3
        assert np.mean(p[near] + RHO_G * (z[near] - 0.2)) == pytest.approx(
            RHO_G * (DEPTH - 0.2), rel=0.01)


def test_grid_frame_has_every_cell_and_its_kind(still_run: Path) -> None:
    m = meshio.read(still_run / "frames" / "grid_000000.vtu")
    assert [c.type for c in m.cells] == ["quad"] and len(m.cells[0].data) == 20 * 16
    kind = m.cell_data["kind"][0]
    p = m.cell_data["pressure"][0]
    assert set(np.unique(kind)) == {0, 1}  # air and liquid, no solid here
    # 10 of the 16 rows of cells are liquid; the pressure is positive only there.
    assert (kind == 1).sum() == 20 * 10
    assert np.all(p[kind == 0] == 0.0) and np.all(p[kind == 1] > 0.0)
    centre_z = m.points[m.cells[0].data].mean(axis=1)[:, 2]
    liquid = kind == 1
    # Within the still-water bound of the validation table (0.5% of rho g h).
    assert p[liquid] == pytest.approx(RHO_G * (DEPTH - centre_z[liquid]), rel=0,
                                      abs=0.005 * RHO_G * DEPTH)


def test_structures_write_bodies_paddle_and_solids(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(STRUCTURES, encoding="utf-8")
    r = run(load_scene(tmp_path / "s.toml"), tmp_path / "run")
    frames = _pvd(tmp_path / "run" / "frames" / "bodies.pvd")
    assert len(frames) == len(r.timeseries["t"])
    solids = read_solids(tmp_path / "run")
    assert len(solids) == 1
    assert solids[0][0][:, [0, 2]].min(axis=0) == pytest.approx([0.7, 0.0], abs=1e-6)
    f = read_frame(tmp_path / "run")
    (box, tris), (pad, _) = f.bodies
    assert len(tris) == 0 and box.shape == (4, 3)
    centre = box.mean(axis=0)
    assert centre[[0, 2]] == pytest.approx([r.timeseries["float.x"][-1],
                                            r.timeseries["float.z"][-1]], abs=1e-6)
    edge = box[1] - box[0]  # the bottom edge, turned by the body's angle
    assert math.atan2(edge[2], edge[0]) == pytest.approx(r.timeseries["float.angle"][-1],
                                                         abs=1e-6)
    assert np.linalg.norm(edge) == pytest.approx(0.2, rel=1e-6)
    assert pad[:, 0] == pytest.approx(0.15 + r.timeseries["pad.x"][-1], abs=1e-6)
    grid = meshio.read(tmp_path / "run" / "frames" / "grid_000000.vtu")
    assert 2 in set(np.unique(grid.cell_data["kind"][0]))  # the block's cells are solid


def test_3d_frames_have_triangle_outlines(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(SCENE_3D, encoding="utf-8")
    r = run(load_scene(tmp_path / "s.toml"), tmp_path / "run")
    f = read_frame(tmp_path / "run", index=-1)
    assert f.positions.shape == (r.summary["particles"], 3)
    (verts, tris), = f.bodies
    assert tris.shape == (12, 3) and verts.shape == (8, 3)
    # The oriented triangles enclose the cube's volume (outward faces).
    vol = sum(np.dot(verts[a], np.cross(verts[b], verts[c])) for a, b, c in tris) / 6.0
    assert vol == pytest.approx(0.008, rel=1e-5)
    grid = meshio.read(tmp_path / "run" / "frames" / "grid_000000.vtu")
    assert grid.cells[0].type == "hexahedron" and len(grid.cells[0].data) == 10 * 5 * 10
    pytest.importorskip("matplotlib")
    from picin_rs import plot
    fig = plot.snapshot(tmp_path / "run")
    ax = fig.axes[0]
    # Side view of the slab |y - 0.25| <= dx: only those particles, the cube's 12 triangles.
    slab = np.abs(f.positions[:, 1] - 0.25) <= 0.1
    assert len(ax.collections[0].get_offsets()) == slab.sum() < len(f.positions)
    assert len(ax.collections[-1].get_paths()) == 12
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_same_scene_same_frames_and_stale_frames_removed(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(STILL, encoding="utf-8")
    run(load_scene(tmp_path / "s.toml"), tmp_path / "a")
    run(load_scene(tmp_path / "s.toml"), tmp_path / "b")
    last = "particles_000002.vtu"
    assert (tmp_path / "a/frames" / last).read_bytes() == (tmp_path / "b/frames" / last).read_bytes()
    # A shorter run into the same folder leaves none of the longer run's frames behind.
    run(load_scene(tmp_path / "s.toml", ["simulation.t_end=0.05"]), tmp_path / "a")
    assert sorted(p.name for p in (tmp_path / "a/frames").glob("particles_*")) == [
        "particles_000000.vtu", "particles_000001.vtu"]
    assert len(_pvd(tmp_path / "a/frames/particles.pvd")) == 2


def test_no_frames_unless_asked(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(STILL.replace("frames = true", "frames = false"),
                                     encoding="utf-8")
    r = run(load_scene(tmp_path / "s.toml"), tmp_path / "run")
    assert not (tmp_path / "run" / "frames").exists() and "frames" not in r.summary["phases"]
    with pytest.raises(PicinError, match="no frames"):
        read_frame(tmp_path / "run")


def test_paddle_face() -> None:
    lo, hi = [0.0, 0.0], [4.0, 1.0]
    assert paddle_face({"kind": "piston", "x": 0.2}, -0.05, lo, hi) == pytest.approx(
        np.array([[0.15, 0.0], [0.15, 1.0]]))
    flap = paddle_face({"kind": "flap", "x": 0.2, "hinge_z": 0.4}, math.atan(0.1), lo, hi)
    assert flap == pytest.approx(np.array([[0.2, 0.0], [0.2, 0.4], [0.26, 1.0]]))


# --- picin plot ---------------------------------------------------------------------

def test_picin_plot_makes_the_standard_set(still_run: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "pics"
    assert cli.main(["plot", str(still_run), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"fluid.png", "gauges.png", "snapshot.png", "animation.gif"} <= names
    assert "bodies.png" not in names  # the scene has no body
    for n in ("fluid.png", "snapshot.png"):
        assert (out / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    with Image.open(out / "animation.gif") as gif:
        assert gif.n_frames == 3  # one per frame of the run
    assert capsys.readouterr().out.split() == [str(out / n) for n in sorted(
        names, key=["fluid.png", "gauges.png", "snapshot.png", "animation.gif",
                    "animation.mp4"].index)]


def test_picin_plot_without_frames_draws_time_series_with_a_note(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    (tmp_path / "s.toml").write_text(STILL.replace("frames = true", "frames = false"),
                                     encoding="utf-8")
    run(load_scene(tmp_path / "s.toml"), tmp_path / "run")
    assert cli.main(["plot", str(tmp_path / "run")]) == 0
    names = {p.name for p in (tmp_path / "run" / "plots").iterdir()}
    assert names == {"fluid.png", "gauges.png"}
    assert "has no frames" in capsys.readouterr().err


@pytest.mark.parametrize("what,message", [
    ("missing", "no such run folder"),
    ("empty", "not a run folder"),
])
def test_picin_plot_bad_folder_exits_2_with_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], what: str, message: str) -> None:
    d = tmp_path / "nothing"
    if what == "empty":
        d.mkdir()
    with pytest.raises(SystemExit) as e:
        cli.main(["plot", str(d)])
    assert e.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("picin: error: ") and message in err[0]


def test_plot_without_matplotlib_names_the_extra(still_run: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from picin_rs import plot
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    with pytest.raises(PicinError, match=r"pip install picin_rs\[plot\]"):
        plot.fluid_timeseries(still_run)


def test_animation_as_mp4(still_run: Path, tmp_path: Path) -> None:
    """MP4 through ffmpeg, where it is installed: an ISO media file whose video
    stream has one frame per frame of the run."""
    pytest.importorskip("matplotlib")
    if shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None:
        pytest.skip("ffmpeg is not installed")
    from picin_rs.plot import animation
    out = animation(still_run, tmp_path / "run.mp4", fps=5)
    assert out.read_bytes()[4:8] == b"ftyp"
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", str(out)],
                           capture_output=True, text=True, check=True)
    assert int(probe.stdout.strip()) == 3
