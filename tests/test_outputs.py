"""Self-describing outputs (issue 12, item 5): every column's unit and meaning in
summary.json, the frames' fields, RunResult.to_pandas(), and `picin plot --no-animation`.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, read_run, run  # noqa: E402
from picin_rs.outputs import FRAME_FIELDS  # noqa: E402

#: Every kind of column a 2D run writes: water, a gauge, a probe, a paddle, a free
#: body and a body with friction on a solid.
EVERYTHING_2D = """\
[simulation]
dimension = 2
dx = 0.05
t_end = 0.1

[domain]
min = [0.0, 0.0]
max = [2.0, 1.0]

[[fluid.region]]
box = { min = [0.1, 0.0], max = [1.2, 0.4] }

[[solid]]
name = "bed"
box = { min = [1.4, 0.0], max = [2.0, 0.1] }

[[paddle]]
name = "pad"
kind = "piston"
x = 0.1
wave = { height = 0.02, period = 1.0 }

[[body]]
name = "box"
box = { size = [0.2, 0.1] }
center = [0.6, 0.4]
density = 500.0

[[body]]
name = "block"
box = { size = [0.1, 0.05] }
center = [1.7, 0.125]
density = 2000.0
dofs = ["x"]
friction = { against = "bed", static = 0.5, dynamic = 0.3 }

[[gauge]]
name = "g1"
x = 1.0

[[probe]]
name = "p1"
position = [0.5, 0.05]

[output]
interval = 0.05
"""

#: A 3D body's columns (three axes, a quaternion, roll/pitch/yaw) and a 3D solid's.
BODY_3D = """\
[simulation]
dimension = 3
dx = 0.1
t_end = 0.05

[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.4, 0.6]

[[fluid.region]]
box = { min = [0.0, 0.0, 0.0], max = [0.6, 0.4, 0.2] }

[[solid]]
name = "step"
box = { min = [0.0, 0.0, 0.0], max = [0.1, 0.4, 0.1] }
moment_about = [0.1, 0.2, 0.0]

[[body]]
name = "cube"
box = { size = [0.1, 0.1, 0.1] }
center = [0.3, 0.2, 0.4]
density = 800.0

[[gauge]]
name = "g"
position = [0.3, 0.2]

[output]
interval = 0.05
"""


@pytest.mark.parametrize("text", [EVERYTHING_2D, BODY_3D], ids=["2d", "3d"])
def test_every_column_has_a_unit_and_a_meaning(text: str, tmp_path: Path) -> None:
    """A new column without an entry in outputs.describe_columns fails here."""
    r = run(Scene.from_toml(text), tmp_path / "r", threads=1)
    header = (tmp_path / "r" / "timeseries.csv").read_text().splitlines()[0].split(",")
    columns = json.loads((tmp_path / "r" / "summary.json").read_text())["columns"]
    print(f"{len(header)} columns:", {c: columns.get(c, {}).get("unit") for c in header})
    assert r.ok
    missing = [c for c in header if c not in columns]
    assert not missing, f"columns without unit and description: {missing}"
    assert list(columns) == header  # in the file's order, and nothing the file lacks
    for c, info in columns.items():
        assert set(info) == {"unit", "description"} and info["unit"] and len(info["description"]) > 10, c
    dim = Scene.from_toml(text).dimension
    assert columns["fluid.volume"]["unit"] == ("m^2" if dim == 2 else "m^3")
    assert columns["t"]["unit"] == "s"
    if dim == 2:
        assert {columns[c]["unit"] for c in ("box.fx", "pad.fx", "block.friction")} == {"N/m"}
        assert columns["box.angle"]["unit"] == "rad" and columns["p1.p"]["unit"] == "Pa"
        assert columns["box.moment"]["unit"] == "N m/m" and columns["box.omega"]["unit"] == "rad/s"
        assert columns["bed.fz"]["unit"] == "N/m" and "centroid" in columns["bed.moment"]["description"]
    else:
        assert columns["cube.fy"]["unit"] == "N" and columns["cube.qw"]["unit"] == "1"
        assert columns["cube.yaw"]["unit"] == "rad" and columns["cube.mz"]["unit"] == "N m"
        assert columns["step.my"]["unit"] == "N m" and "moment_about" in columns["step.my"]["description"]


def test_frames_fields_are_described_and_to_pandas(tmp_path: Path) -> None:
    import meshio

    scene = Scene.from_toml(EVERYTHING_2D, ["output.frames=true", "simulation.t_end=0.05"])
    run(scene, tmp_path / "r", threads=1)
    back = read_run(tmp_path / "r")
    fields = back.summary["frame_fields"]
    assert fields == FRAME_FIELDS
    p = meshio.read(tmp_path / "r" / "frames" / "particles_000000.vtu")
    g = meshio.read(tmp_path / "r" / "frames" / "grid_000000.vtu")
    print("particle fields", sorted(p.point_data), "grid fields", sorted(g.cell_data))
    assert sorted(p.point_data) == sorted(fields["particles"])
    assert sorted(g.cell_data) == sorted(fields["grid"])
    assert "frame_fields" not in run(Scene.from_toml(EVERYTHING_2D), threads=1).summary

    df = back.to_pandas()
    print(df.head())
    assert list(df.columns) == list(back.timeseries) and len(df) == len(back.timeseries["t"])
    assert df["step"].dtype.kind == "i" and df["t"].iloc[-1] == 0.05
    assert (df["box.z"].to_numpy() == back.timeseries["box.z"]).all()
    assert df.attrs["columns"]["box.z"]["unit"] == "m"


def test_plot_no_animation_skips_the_gif(tmp_path: Path) -> None:
    scene = Scene.from_toml(EVERYTHING_2D, ["output.frames=true", "simulation.t_end=0.05"])
    run(scene, tmp_path / "r", threads=1)
    p = subprocess.run([sys.executable, "-m", "picin_rs.cli", "plot", str(tmp_path / "r"), "--no-animation"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    written = sorted(Path(x).name for x in p.stdout.split())
    print("written:", written)
    assert written == ["bodies.png", "fluid.png", "gauges.png", "snapshot.png"]
    assert not list((tmp_path / "r" / "plots").glob("animation.*"))
