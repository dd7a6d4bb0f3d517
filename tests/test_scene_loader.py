"""The scene loader: every bad input fails with one line naming its key; overrides; round trip."""

from __future__ import annotations

import json
from typing import Any

import pytest

from conftest import SCENE_2D, SCENE_3D
from picin_rs import Scene, SceneError, load_scene

BOX = "box = { min = [0.0, 0.0], max = [0.5, 0.5] }"


def edit(old: str, new: str, base: str = SCENE_2D) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


# (case id, scene text, expected start of the message)
BAD = [
    # unknown keys and sections
    ("unknown-key", edit("dx = 0.1", "dx = 0.1\ndxx = 1"), "simulation.dxx: unknown key"),
    ("unknown-key-domain", edit("max = [1.0, 1.0]", "max = [1.0, 1.0]\nsize = 2"), "domain.size"),
    ("unknown-key-region", edit(BOX, BOX + "\nmesh = 'a.stl'"), "fluid.region[0].mesh"),
    ("unknown-key-box", edit("max = [0.5, 0.5] }", "max = [0.5, 0.5], size = 1 }"), "fluid.region[0].box.size"),
    ("unknown-key-gauge", edit('x = 0.5', 'x = 0.5\nz = 1.0'), "gauge[0].z"),
    ("unknown-key-output", SCENE_2D + "vtk = true\n", "output.vtk"),
    ("unknown-section", SCENE_2D + "[mesh]\nx = 1\n", "mesh: unknown key"),
    # missing required keys
    ("missing-simulation", "[domain]" + SCENE_2D.split("[domain]")[1], "simulation.dimension: missing required key"),
    ("missing-dimension", edit("dimension = 2\n", ""), "simulation.dimension: missing required key"),
    ("missing-dx", edit("dx = 0.1\n", ""), "simulation.dx: missing required key"),
    ("missing-t_end", edit("t_end = 0.1\n", ""), "simulation.t_end: missing required key"),
    ("missing-domain", edit("[domain]\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\n", ""), "domain.min: missing required key"),
    ("missing-domain-min", edit("min = [0.0, 0.0]\nmax = [1.0", "max = [1.0"), "domain.min: missing required key"),
    ("missing-domain-max", edit("max = [1.0, 1.0]\n", ""), "domain.max: missing required key"),
    ("region-single-table", edit("[[fluid.region]]", "[fluid.region]"), "fluid.region: expected an array of tables"),
    ("missing-box-min", edit("min = [0.0, 0.0], max = [0.5", "max = [0.5"), "fluid.region[0].box.min: missing"),
    ("missing-gauge-x", edit("x = 0.5\n", ""), "gauge.g1.x: missing required key"),
    ("missing-gauge-name", edit('name = "g1"\n', ""), "gauge[0].name: missing required key"),
    ("missing-probe-position", edit("position = [0.2, 0.1]\n", ""), "probe.p1.position: missing required key"),
    # wrong types
    ("dx-string", edit("dx = 0.1", 'dx = "0.1"'), 'simulation.dx: expected a number, got "0.1" (string)'),
    ("dx-bool", edit("dx = 0.1", "dx = true"), "simulation.dx: expected a number, got true (boolean)"),
    ("dimension-float", edit("dimension = 2", "dimension = 2.0"), "simulation.dimension: expected an integer"),
    ("ppc-float", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 4.0"), "simulation.particles_per_cell: expected an integer"),
    ("seed-float", edit("dx = 0.1", "dx = 0.1\nseed = 1.5"), "simulation.seed: expected an integer"),
    ("transfer-number", edit("dx = 0.1", "dx = 0.1\ntransfer = 3"), "simulation.transfer: must be one of"),
    ("frames-int", edit("interval = 0.02", "interval = 0.02\nframes = 1"), "output.frames: expected true or false"),
    ("domain-min-scalar", edit("min = [0.0, 0.0]\nmax = [1.0", "min = 0.0\nmax = [1.0"), "domain.min: expected 2 numbers"),
    ("gravity-string", edit("max = [1.0, 1.0]", 'max = [1.0, 1.0]\ngravity = [0.0, "g"]'), "domain.gravity[1]: expected a number"),
    ("simulation-not-table", "simulation = 1\n[domain]" + SCENE_2D.split("[domain]")[1], "simulation: expected a table"),
    ("gauge-name-int", edit('name = "g1"', "name = 1"), "gauge[0].name: must be an identifier"),
    ("region-not-table", edit("[[fluid.region]]\n" + BOX, "[fluid]\nregion = [1]"), "fluid.region[0]: expected a table"),
    ("gauge-single-table", edit("[[gauge]]", "[gauge]"), "gauge: expected an array of tables"),
    # non-finite numbers
    ("dx-inf", edit("dx = 0.1", "dx = inf"), "simulation.dx: must be finite, got inf"),
    ("t_end-nan", edit("t_end = 0.1", "t_end = nan"), "simulation.t_end: must be finite"),
    ("flip-nan", edit("dx = 0.1", "dx = 0.1\nflip_ratio = nan"), "simulation.flip_ratio: must be finite"),
    ("domain-max-inf", edit("max = [1.0, 1.0]", "max = [1.0, inf]"), "domain.max[1]: must be finite"),
    ("box-nan", edit("max = [0.5, 0.5] }", "max = [0.5, nan] }"), "fluid.region[0].box.max[1]: must be finite"),
    ("density-inf", edit("[[fluid.region]]", "[fluid]\ndensity = -inf\n[[fluid.region]]"), "fluid.density: must be finite"),
    # out of range
    ("dx-negative", edit("dx = 0.1", "dx = -0.01"), "simulation.dx: must be > 0, got -0.01"),
    ("t_end-zero", edit("t_end = 0.1", "t_end = 0"), "simulation.t_end: must be > 0, got 0"),
    ("dimension-4", edit("dimension = 2", "dimension = 4"), "simulation.dimension: must be 2 or 3, got 4"),
    ("cfl-zero", edit("dx = 0.1", "dx = 0.1\ncfl = 0.0"), "simulation.cfl: must be > 0, got 0.0"),
    ("cfl-11", edit("dx = 0.1", "dx = 0.1\ncfl = 11"), "simulation.cfl: must lie in (0, 1], got 11"),
    ("flip-above-1", edit("dx = 0.1", "dx = 0.1\nflip_ratio = 1.5"), "simulation.flip_ratio: must lie in [0, 1]"),
    ("flip-negative", edit("dx = 0.1", "dx = 0.1\nflip_ratio = -0.1"), "simulation.flip_ratio: must lie in [0, 1]"),
    ("backtrace-unknown", edit("dx = 0.1", "dx = 0.1\nsurface_backtrace = 'quadratic'"), "simulation.surface_backtrace"),
    ("pic-share-unknown", edit("dx = 0.1", "dx = 0.1\npic_share = 'per_second'"), "simulation.pic_share"),
    ("integrator-unknown", edit("dx = 0.1", "dx = 0.1\nintegrator = 'rk4'"), "simulation.integrator"),
    ("ppc-5", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 5"), "simulation.particles_per_cell: must be k^2"),
    ("ppc-49", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 49"), "simulation.particles_per_cell: must be k^2"),
    ("ppc-4-in-3d", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 4", SCENE_3D), "simulation.particles_per_cell: must be k^3"),
    ("seed-negative", edit("dx = 0.1", "dx = 0.1\nseed = -1"), "simulation.seed: must be >= 0"),
    ("transfer-unknown", edit("dx = 0.1", 'dx = 0.1\ntransfer = "flop"'), "simulation.transfer: must be one of"),
    ("solver-unknown", edit("dx = 0.1", 'dx = 0.1\npressure_solver = "lu"'), "simulation.pressure_solver: must be one of"),
    ("tolerance-zero", edit("dx = 0.1", "dx = 0.1\npressure_tolerance = 0.0"), "simulation.pressure_tolerance: must be > 0"),
    ("tolerance-one", edit("dx = 0.1", "dx = 0.1\npressure_tolerance = 1.0"), "simulation.pressure_tolerance: must be < 1"),
    ("volume-correction-not-bool", edit("dx = 0.1", "dx = 0.1\nvolume_correction = 1"), "simulation.volume_correction: expected true or false"),
    ("density-zero", edit("[[fluid.region]]", "[fluid]\ndensity = 0\n[[fluid.region]]"), "fluid.density: must be > 0, got 0"),
    ("viscosity-negative", edit("[[fluid.region]]", "[fluid]\nviscosity = -1e-6\n[[fluid.region]]"), "fluid.viscosity: must be >= 0"),
    ("interval-zero", edit("interval = 0.02", "interval = 0.0"), "output.interval: must be > 0"),
    ("domain-inverted", edit("max = [1.0, 1.0]", "max = [1.0, 0.0]"), "domain.max: must be > domain.min"),
    ("too-few-cells", edit("dx = 0.1", "dx = 0.7"), "simulation.dx: 0.7 leaves fewer than 2 cells"),
    ("too-many-cells-axis", edit("dx = 0.1", "dx = 0.0002"), "simulation.dx: 0.0002 gives 5000 cells along axis 0"),
    ("too-many-cells", edit("dx = 0.1", "dx = 0.0025", edit("max = [1.0, 0.5, 1.0]", "max = [1.0, 1.0, 1.0]", SCENE_3D)),
     "simulation.dx: 0.0025 gives 6.4e+07 cells, more than 5e+07"),
    # vector lengths
    ("domain-min-3", edit("min = [0.0, 0.0]\nmax = [1.0", "min = [0.0, 0.0, 0.0]\nmax = [1.0"),
     "domain.min: expected 2 numbers (dimension 2), got 3"),
    ("gravity-3", edit("max = [1.0, 1.0]", "max = [1.0, 1.0]\ngravity = [0.0, 0.0, -9.81]"), "domain.gravity: expected 2 numbers"),
    ("box-max-3", edit("max = [0.5, 0.5] }", "max = [0.5, 0.5, 0.5] }"),
     "fluid.region[0].box.max: expected 2 numbers (dimension 2), got 3"),
    ("box-2-in-3d", edit("max = [0.5, 0.5, 0.5] }", "max = [0.5, 0.5] }", SCENE_3D), "fluid.region[0].box.max: expected 3 numbers (dimension 3), got 2"),
    ("probe-position-3", edit("position = [0.2, 0.1]", "position = [0.2, 0.1, 0.0]"), "probe.p1.position: expected 2 numbers"),
    ("gauge-3d-position-3", edit("position = [0.5, 0.25]", "position = [0.5, 0.25, 0.0]", SCENE_3D), "gauge.g1.position: expected 2 numbers"),
    # region geometry
    ("box-inverted", edit("max = [0.5, 0.5] }", "max = [0.5, 0.0] }"), "fluid.region[0].box.max: must be > box.min"),
    ("box-both", edit(BOX, BOX + "\npolygon = [[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]]"), "fluid.region[0]: needs exactly one of box or polygon, got both"),
    ("box-neither", edit(BOX, ""), "fluid.region[0]: needs exactly one of box or polygon, got neither"),
    ("second-region", edit(BOX, BOX + "\n[[fluid.region]]\nbox = { min = [0.6, 0.0], max = [0.9, 0.9, 0.1] }"),
     "fluid.region[1].box.max: expected 2 numbers (dimension 2), got 3"),
    ("polygon-2-vertices", edit(BOX, "polygon = [[0.0, 0.0], [0.5, 0.0]]"), "fluid.region[0].polygon: needs at least 3 vertices, got 2"),
    ("polygon-in-3d", edit("box = { min = [0.0, 0.0, 0.0], max = [0.5, 0.5, 0.5] }",
                           "polygon = [[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]]", SCENE_3D), "fluid.region[0].polygon: polygons are 2D only"),
    ("polygon-vertex-3", edit(BOX, "polygon = [[0.0, 0.0], [0.5, 0.0, 1.0], [0.0, 0.5]]"), "fluid.region[0].polygon[1]: expected 2 numbers"),
    ("polygon-clockwise", edit(BOX, "polygon = [[0.0, 0.0], [0.0, 0.5], [0.5, 0.0]]"), "fluid.region[0].polygon: vertices must go counter-clockwise"),
    ("polygon-not-array", edit(BOX, "polygon = 3"), "fluid.region[0].polygon: expected an array"),
    # geometry outside the domain
    ("box-outside", edit("max = [0.5, 0.5] }", "max = [1.5, 0.5] }"), "fluid.region[0].box.max: [1.5, 0.5] lies outside the domain"),
    ("box-below", edit("min = [0.0, 0.0], max = [0.5", "min = [0.0, -0.1], max = [0.5"), "fluid.region[0].box.min: [0.0, -0.1] lies outside"),
    ("polygon-outside", edit(BOX, "polygon = [[0.0, 0.0], [1.5, 0.0], [0.0, 0.5]]"), "fluid.region[0].polygon[1]: [1.5, 0.0] lies outside"),
    ("gauge-outside", edit("x = 0.5", "x = 2.0"), "gauge.g1.x: 2.0 lies outside the domain"),
    ("gauge-3d-outside", edit("position = [0.5, 0.25]", "position = [0.5, 0.75]", SCENE_3D), "gauge.g1.position: [0.5, 0.75] lies outside"),
    ("probe-outside", edit("position = [0.2, 0.1]", "position = [0.2, -0.1]"), "probe.p1.position: [0.2, -0.1] lies outside"),
    # gauges in the wrong dimension
    ("gauge-2d-position", edit("x = 0.5", "x = 0.5\nposition = [0.5, 0.5]"), "gauge.g1.position: not used in 2D"),
    ("gauge-3d-x", edit("position = [0.5, 0.25]", "position = [0.5, 0.25]\nx = 0.5", SCENE_3D), "gauge.g1.x: not used in 3D"),
    # names
    ("duplicate-gauge", SCENE_2D + '[[gauge]]\nname = "g1"\nx = 0.7\n', "gauge[1].name: \"g1\" is already the name of gauge[0]"),
    ("gauge-probe-clash", edit('name = "p1"', 'name = "g1"'), "probe[0].name: \"g1\" is already the name of gauge[0]"),
    ("name-digit", edit('name = "g1"', 'name = "1g"'), "gauge[0].name: must be an identifier"),
    ("name-dash", edit('name = "g1"', 'name = "g-1"'), "gauge[0].name: must be an identifier"),
    ("name-dot", edit('name = "p1"', 'name = "p.1"'), "probe[0].name: must be an identifier"),
    ("name-empty", edit('name = "p1"', 'name = ""'), "probe[0].name: must be an identifier"),
]


@pytest.mark.parametrize("text,start", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_scene_names_its_key(write_scene, text: str, start: str) -> None:
    with pytest.raises(SceneError) as e:
        load_scene(write_scene(text))
    msg = str(e.value)
    assert msg.startswith(start), msg
    assert "\n" not in msg


def test_bad_case_ids_are_unique() -> None:
    assert len({c[0] for c in BAD}) == len(BAD)


def test_toml_syntax_error_names_file_and_line(write_scene) -> None:
    p = write_scene(edit("dx = 0.1", "dx = = 0.1"))
    with pytest.raises(SceneError, match=r"line 3") as e:
        load_scene(p)
    assert str(e.value).startswith(f"{p}: invalid TOML")


def test_missing_file(tmp_path) -> None:
    with pytest.raises(SceneError, match="cannot read the scene"):
        load_scene(tmp_path / "nope.toml")


# ----------------------------------------------------------------------------- defaults


def test_defaults_2d(write_scene) -> None:
    d = load_scene(write_scene(SCENE_2D)).data
    assert d["simulation"] == {
        "dimension": 2, "dx": 0.1, "t_end": 0.1, "cfl": 0.5, "transfer": "flip",
        "flip_ratio": 0.97, "particles_per_cell": 4, "seed": 0,
        "pressure_solver": "auto", "pressure_tolerance": 1e-8, "volume_correction": False,
        "surface_band": 0.17, "surface_backtrace": "cubic", "pic_share": "per_cfl_step", "integrator": "leapfrog",
    }
    assert d["domain"]["gravity"] == [0.0, -9.81]
    assert d["fluid"] == {"density": 1000.0, "viscosity": 0.0,
                          "region": [{"box": {"min": [0.0, 0.0], "max": [0.5, 0.5]}}]}
    assert d["output"] == {"interval": 0.02, "frames": False}


def test_defaults_3d(write_scene) -> None:
    s = load_scene(write_scene(SCENE_3D))
    assert s.dimension == 3
    assert s.data["simulation"]["particles_per_cell"] == 8
    assert s.data["domain"]["gravity"] == [0.0, 0.0, -9.81]
    assert s.data["gauge"] == [{"name": "g1", "position": [0.5, 0.25]}]
    assert s.data["output"] == {"interval": 0.02, "frames": False}


def test_to_json_has_only_known_keys(write_scene) -> None:
    d = json.loads(load_scene(write_scene(SCENE_2D)).to_json())
    assert list(d) == ["simulation", "domain", "fluid", "solid", "paddle", "absorber", "body",
                       "gauge", "probe", "output"]
    assert set(d["fluid"]) == {"density", "viscosity", "region"}


def test_from_dict_does_not_modify_its_input() -> None:
    raw = {"simulation": {"dimension": 2, "dx": 0.1, "t_end": 1},
           "domain": {"min": [0, 0], "max": [1, 1]},
           "fluid": {"region": [{"box": {"min": [0, 0], "max": [1, 0.5]}}]}}
    before = json.dumps(raw)
    s = Scene.from_dict(raw, {"simulation.dx": 0.05})
    assert json.dumps(raw) == before
    assert s.data["simulation"]["t_end"] == 1.0 and isinstance(s.data["simulation"]["t_end"], float)


# ----------------------------------------------------------------------------- round trip

FULL_2D = edit(BOX, BOX + "\n[[fluid.region]]\npolygon = [[0.6, 0.0], [1.0, 0.0], [1.0, 0.3]]",
               edit("dx = 0.1", 'dx = 0.1\ncfl = 0.3\ntransfer = "apic"\nseed = 7\n'
                    'particles_per_cell = 9\npressure_solver = "pcg"\npressure_tolerance = 1e-10'))
FULL_2D += '[[gauge]]\nname = "g2"\nx = 0.9\n'


@pytest.mark.parametrize("text", [SCENE_2D, SCENE_3D, FULL_2D], ids=["2d", "3d", "full-2d"])
def test_to_toml_round_trips(write_scene, text: str) -> None:
    s = load_scene(write_scene(text), ["output.frames=true"])
    again = load_scene(write_scene(s.to_toml(), "resolved.toml"))
    assert again.data == s.data
    assert again.to_toml() == s.to_toml()


def test_empty_gauge_and_probe_lists_round_trip() -> None:
    s = Scene.from_toml(SCENE_2D.split("[[gauge]]")[0])
    assert s.data["gauge"] == [] and s.data["probe"] == []
    assert Scene.from_toml(s.to_toml()).data == s.data


# ----------------------------------------------------------------------------- overrides

@pytest.mark.parametrize("override,path,value", [
    ("simulation.dx=0.05", ("simulation", "dx"), 0.05),
    ("simulation.cfl = 0.3", ("simulation", "cfl"), 0.3),  # a key absent from the file
    ('simulation.transfer="apic"', ("simulation", "transfer"), "apic"),
    ("simulation.transfer=pic", ("simulation", "transfer"), "pic"),  # bare word = string
    ("simulation.seed=3", ("simulation", "seed"), 3),
    ("output.frames=true", ("output", "frames"), True),
    ("output.interval=1e-2", ("output", "interval"), 0.01),
    ("domain.gravity=[0, -1.62]", ("domain", "gravity"), [0.0, -1.62]),
    ("fluid.density=1025", ("fluid", "density"), 1025.0),
])
def test_override_scalar(write_scene, override: str, path: tuple[str, str], value: object) -> None:
    s = load_scene(write_scene(SCENE_2D), [override])
    assert s.data[path[0]][path[1]] == value


def test_override_array_entries_by_name_and_index(write_scene) -> None:
    s = load_scene(write_scene(SCENE_2D + '[[gauge]]\nname = "g2"\nx = 0.9\n'),
                   ["gauge.g2.x=0.7", "probe.p1.position=[0.3, 0.2]",
                    "fluid.region[0].box.max=[0.4, 0.6]", "gauge[0].x=0.25"])
    assert [g["x"] for g in s.data["gauge"]] == [0.25, 0.7]
    assert s.data["probe"][0]["position"] == [0.3, 0.2]
    assert s.data["fluid"]["region"][0]["box"]["max"] == [0.4, 0.6]


def test_override_dict_and_with_overrides(write_scene) -> None:
    s = load_scene(write_scene(SCENE_2D), {"simulation.dx": 0.05, "gauge.g1.x": 0.1})
    assert s.data["simulation"]["dx"] == 0.05 and s.data["gauge"][0]["x"] == 0.1
    assert s.with_overrides(["simulation.dx=0.02"]).data["simulation"]["dx"] == 0.02
    assert s.data["simulation"]["dx"] == 0.05


@pytest.mark.parametrize("override,start", [
    ("simulation.dxx=1", "--set simulation.dxx: no key 'dxx' in simulation"),
    ("simulaton.dx=1", "--set simulaton.dx: no key 'simulaton'"),
    ("gauge.g9.x=1", "--set gauge.g9.x: no gauge named 'g9' (have: g1)"),
    ("gauge.g1.z=1", "--set gauge.g1.z: no key 'z'"),
    ("gauge[3].x=1", "--set gauge[3].x: gauge has 1 entries, no [3]"),
    ("probe.p1=1", "--set probe.p1: probe.p1 is a table"),
    ("simulation=1", "--set simulation: simulation is a table"),
    ("gauge=1", "--set gauge: gauge is an array"),
    ("simulation.dx.y=1", "--set simulation.dx.y: simulation.dx is a value"),
    ("body.caisson.density=2000", "--set body.caisson.density: no body named 'caisson' (have: none)"),
    ("simulation.dx", "--set simulation.dx: expected KEY=VALUE"),
    ("simulation.dx=[1,", "--set simulation.dx: cannot read '[1,' as a TOML value"),
    ("simulation..dx=1", "--set simulation..dx: not a dotted key path"),
    ("simulation.dx=-0.01", "simulation.dx: must be > 0, got -0.01"),  # validated after
    ("simulation.transfer=flop", "simulation.transfer: must be one of"),
    ("gauge.g1.x=5", "gauge.g1.x: 5.0 lies outside the domain"),
])
def test_bad_override_names_it(write_scene, override: str, start: str) -> None:
    with pytest.raises(SceneError) as e:
        load_scene(write_scene(SCENE_2D), [override])
    assert str(e.value).startswith(start), str(e.value)


# ----------------------------------------------------------------------------- solids, paddles, absorbers, bodies

#: A 2D flume with every section of the scene format.
FLUME_2D = """\
[simulation]
dimension = 2
dx = 0.1
t_end = 0.1

[domain]
min = [0.0, 0.0]
max = [4.0, 1.0]

[[fluid.region]]
box = { min = [0.2, 0.0], max = [4.0, 0.5] }

[[solid]]
name = "foundation"
box = { min = [2.0, 0.0], max = [3.0, 0.2] }

[[solid]]
name = "beach"
polygon = [[3.5, 0.0], [4.0, 0.0], [4.0, 0.4]]

[[paddle]]
name = "paddle"
kind = "flap"
x = 0.1
wave = { height = 0.1, period = 1.3 }
ramp = 2.6

[[absorber]]
x_min = 3.5
x_max = 4.0

[[body]]
name = "caisson"
box = { size = [0.4, 0.3] }
center = [2.5, 0.35]
density = 1440.0
dofs = ["x"]
friction = { against = "foundation", static = 0.6, dynamic = 0.5 }

[[body]]
name = "log"
circle = { radius = 0.1 }
center = [1.0, 0.5]
mass = 20.0

[[gauge]]
name = "g1"
x = 1.5
"""

#: A 3D tank with a mesh solid (tests write reef.stl beside it), a stroke-driven piston and two bodies.
FLUME_3D = """\
[simulation]
dimension = 3
dx = 0.1
t_end = 0.1

[domain]
min = [0.0, 0.0, 0.0]
max = [4.0, 1.0, 1.0]

[[fluid.region]]
box = { min = [0.2, 0.0, 0.0], max = [4.0, 1.0, 0.5] }

[[solid]]
name = "reef"
mesh = "reef.stl"

[[paddle]]
name = "piston"
kind = "piston"
x = 0.1
stroke = "stroke.csv"

[[body]]
name = "ball"
sphere = { radius = 0.1 }
center = [2.0, 0.5, 0.6]
density = 500.0
orientation = [2.0, 0.0, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 1.0]
dofs = ["x", "z", "ry"]

[[body]]
name = "crate"
box = { size = [0.2, 0.2, 0.2] }
center = [3.0, 0.5, 0.6]
mass = 4.0
"""

CAISSON = 'name = "caisson"\nbox = { size = [0.4, 0.3] }'
LOG = 'circle = { radius = 0.1 }\ncenter = [1.0, 0.5]'
FRICTION = 'friction = { against = "foundation", static = 0.6, dynamic = 0.5 }'
WAVE = "wave = { height = 0.1, period = 1.3 }"


def flume(old: str, new: str) -> str:
    return edit(old, new, FLUME_2D)


def flume_3d(old: str, new: str) -> str:
    return edit(old, new, FLUME_3D)


@pytest.fixture
def write_3d(write_scene):
    """Write FLUME_3D-style text with its reef.stl and stroke.csv beside it; return the scene path."""

    def write(text: str) -> Any:
        write_scene("solid reef\nendsolid reef\n", "reef.stl")
        write_scene("t,x\n0,0\n1,0.01\n", "stroke.csv")
        return write_scene(text)

    return write


# (case id, scene text, expected start of the message)
BAD_NEW = [
    # solids
    ("solid-unknown-key", flume('name = "beach"', 'name = "beach"\nheight = 1'), "solid[1].height: unknown key"),
    ("solid-missing-name", flume('name = "foundation"\n', ""), "solid[0].name: missing required key"),
    ("solid-duplicate", flume('name = "beach"', 'name = "foundation"'),
     'solid[1].name: "foundation" is already the name of solid[0]'),
    ("solid-no-shape", flume("box = { min = [2.0, 0.0], max = [3.0, 0.2] }\n", ""),
     "solid.foundation: needs exactly one of box, polygon or mesh, got none"),
    ("solid-two-shapes", flume('name = "beach"', 'name = "beach"\nbox = { min = [0.0, 0.0], max = [1.0, 0.1] }'),
     "solid.beach: needs exactly one of box, polygon or mesh, got box and polygon"),
    ("solid-box-inverted", flume("max = [3.0, 0.2]", "max = [3.0, -0.2]"), "solid.foundation.box.max: must be > box.min"),
    ("solid-box-outside", flume("max = [3.0, 0.2]", "max = [5.0, 0.2]"), "solid.foundation.box.max: [5.0, 0.2] lies outside the domain"),
    ("solid-polygon-2", flume("[[3.5, 0.0], [4.0, 0.0], [4.0, 0.4]]", "[[3.5, 0.0], [4.0, 0.0]]"),
     "solid.beach.polygon: needs at least 3 vertices, got 2"),
    ("solid-polygon-flat", flume("[[3.5, 0.0], [4.0, 0.0], [4.0, 0.4]]", "[[3.5, 0.0], [3.7, 0.0], [4.0, 0.0]]"),
     "solid.beach.polygon: vertices must go counter-clockwise around a non-zero area"),
    ("solid-polygon-3d", flume_3d('mesh = "reef.stl"', "polygon = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.1]]"),
     "solid.reef.polygon: polygons are 2D only"),
    ("solid-mesh-2d", flume("polygon = [[3.5, 0.0], [4.0, 0.0], [4.0, 0.4]]", 'mesh = "beach.stl"'),
     "solid.beach.mesh: meshes are 3D only"),
    ("solid-mesh-missing", flume_3d('mesh = "reef.stl"', 'mesh = "nope.stl"'), 'solid.reef.mesh: file "nope.stl" not found (looked for /'),
    ("solid-mesh-empty", flume_3d('mesh = "reef.stl"', 'mesh = ""'), 'solid.reef.mesh: expected a file path, got ""'),
    ("solid-mesh-number", flume_3d('mesh = "reef.stl"', "mesh = 3"), "solid.reef.mesh: expected a file path, got 3 (integer)"),
    ("solid-single-table", flume_3d("[[solid]]", "[solid]"),
     "solid: expected an array of tables"),
    ("solid-moment-about-length", flume('name = "beach"', 'name = "beach"\nmoment_about = [4.0, 0.0, 0.0]'),
     "solid.beach.moment_about: expected 2 numbers (dimension 2), got 3"),
    ("solid-moment-about-text", flume('name = "beach"', 'name = "beach"\nmoment_about = [4.0, "heel"]'),
     "solid.beach.moment_about[1]: expected a number"),
    # paddles
    ("paddle-kind", flume('kind = "flap"', 'kind = "wedge"'), 'paddle.paddle.kind: must be one of "piston", "flap"'),
    ("paddle-missing-kind", flume('kind = "flap"\n', ""), "paddle.paddle.kind: missing required key"),
    ("paddle-missing-x", flume("x = 0.1\nwave", "wave"), "paddle.paddle.x: missing required key"),
    ("paddle-x-outside", flume("x = 0.1\nwave", "x = -0.1\nwave"), "paddle.paddle.x: -0.1 lies outside the domain"),
    ("paddle-x-in-water", flume("x = 0.1\nwave", "x = 0.3\nwave"),
     "paddle.paddle.x: 0.3 is right of the start of fluid.region[0] (x = 0.2)"),
    ("paddle-hinge-outside", flume('kind = "flap"', 'kind = "flap"\nhinge_z = 1.5'), "paddle.paddle.hinge_z: 1.5 lies outside the domain"),
    ("paddle-hinge-piston", flume('kind = "flap"', 'kind = "piston"\nhinge_z = 0.1'), 'paddle.paddle.hinge_z: only a kind = "flap"'),
    ("paddle-no-wave", flume(WAVE + "\n", ""), "paddle.paddle: needs exactly one of wave or stroke, got neither"),
    ("paddle-wave-and-stroke", flume(WAVE, WAVE + '\nstroke = "s.csv"'), "paddle.paddle: needs exactly one of wave or stroke, got both"),
    ("paddle-height-negative", flume("height = 0.1", "height = -0.01"), "paddle.paddle.wave.height: must be >= 0"),
    ("paddle-period-negative", flume("period = 1.3", "period = -1"), "paddle.paddle.wave.period: must be > 0"),
    ("paddle-wave-unknown", flume("period = 1.3", "period = 1.3, depth = 0.5"), "paddle.paddle.wave.depth: unknown key"),
    ("paddle-wave-missing", flume("height = 0.1, ", ""), "paddle.paddle.wave.height: missing required key"),
    ("paddle-stroke-missing", flume(WAVE, 'stroke = "nope.csv"'), 'paddle.paddle.stroke: file "nope.csv" not found'),
    ("paddle-ramp-negative", flume("ramp = 2.6", "ramp = -1.0"), "paddle.paddle.ramp: must be >= 0"),
    ("paddle-two", flume("[[absorber]]", '[[paddle]]\nname = "p2"\nkind = "piston"\nx = 0.05\n' + WAVE + "\n[[absorber]]"),
     "paddle: at most one [[paddle]] is supported, got 2"),
    ("paddle-gauge-name", flume('name = "g1"', 'name = "paddle"'), 'gauge[0].name: "paddle" is already the name of paddle[0]'),
    # absorbers
    ("absorber-inverted", flume("x_max = 4.0", "x_max = 3.0"), "absorber[0].x_max: must be > x_min, got 3.0 (x_min 3.5)"),
    ("absorber-outside", flume("x_max = 4.0", "x_max = 4.5"), "absorber[0].x_max: 4.5 lies outside the domain"),
    ("absorber-missing", flume("x_min = 3.5\n", ""), "absorber[0].x_min: missing required key"),
    ("absorber-strength", flume("x_max = 4.0", "x_max = 4.0\nstrength = 0"), "absorber[0].strength: must be > 0"),
    ("absorber-name", flume("x_max = 4.0", 'x_max = 4.0\nname = "a"'), "absorber[0].name: unknown key"),
    # bodies: names
    ("body-missing-name", flume('name = "log"\n', ""), "body[1].name: missing required key"),
    ("body-duplicate", flume('name = "log"', 'name = "caisson"'), 'body[1].name: "caisson" is already the name of body[0]'),
    ("body-solid-name", flume('name = "log"', 'name = "foundation"'), 'body[1].name: "foundation" is already the name of solid[0]'),
    ("body-paddle-name", flume('name = "log"', 'name = "paddle"'), 'body[1].name: "paddle" is already the name of paddle[0]'),
    ("body-gauge-name", flume('name = "g1"', 'name = "log"'), 'gauge[0].name: "log" is already the name of body[1]'),
    ("body-name-dot", flume('name = "log"', 'name = "lo.g"'), "body[1].name: must be an identifier"),
    ("body-unknown-key", flume("mass = 20.0", "mass = 20.0\nspin = 1.0"), "body[1].spin: unknown key"),
    # bodies: shape
    ("body-no-shape", flume("circle = { radius = 0.1 }\n", ""),
     "body.log: needs exactly one of box, circle, sphere, polygon or mesh, got none"),
    ("body-two-shapes", flume(CAISSON, CAISSON + "\ncircle = { radius = 0.1 }"),
     "body.caisson: needs exactly one of box, circle, sphere, polygon or mesh, got box and circle"),
    ("body-box-size-2", flume_3d("size = [0.2, 0.2, 0.2]", "size = [0.2, 0.2]"), "body.crate.box.size: expected 3 numbers (dimension 3), got 2"),
    ("body-box-size-zero", flume("size = [0.4, 0.3]", "size = [0.4, 0.0]"), "body.caisson.box.size[1]: must be > 0"),
    ("body-box-min", flume("size = [0.4, 0.3]", "min = [0.0, 0.0]"), "body.caisson.box.min: unknown key"),
    ("body-radius-negative", flume("radius = 0.1", "radius = -0.1"), "body.log.circle.radius: must be > 0"),
    ("body-radius-missing", flume("circle = { radius = 0.1 }", "circle = {}"), "body.log.circle.radius: missing required key"),
    ("body-sphere-2d", flume("circle = { radius", "sphere = { radius"), "body.log.sphere: spheres are 3D only (dimension 2): use circle"),
    ("body-circle-3d", flume_3d("sphere = { radius", "circle = { radius"), "body.ball.circle: circles are 2D only (dimension 3): use sphere"),
    ("body-polygon-3d", flume_3d("sphere = { radius = 0.1 }", "polygon = [[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]"),
     "body.ball.polygon: polygons are 2D only"),
    ("body-polygon-clockwise", flume("circle = { radius = 0.1 }", "polygon = [[0.0, 0.0], [0.0, 0.1], [0.1, 0.0]]"),
     "body.log.polygon: vertices must go counter-clockwise"),
    ("body-mesh-2d", flume("circle = { radius = 0.1 }", 'mesh = "log.stl"'), "body.log.mesh: meshes are 3D only"),
    ("body-mesh-missing", flume_3d("sphere = { radius = 0.1 }", 'mesh = "ball.stl"'), 'body.ball.mesh: file "ball.stl" not found'),
    # bodies: placement
    ("body-missing-center", flume("center = [1.0, 0.5]\n", ""), "body.log.center: missing required key"),
    ("body-center-3", flume("center = [1.0, 0.5]", "center = [1.0, 0.5, 0.0]"), "body.log.center: expected 2 numbers (dimension 2), got 3"),
    ("body-outside", flume("center = [1.0, 0.5]", "center = [1.0, 0.95]"),
     "body.log.center: the body about [1.0, 0.95] spans [0.9, 0.85] to [1.1, 1.05], outside the domain"),
    # 0.01 m clear of the floor upright; turned by 45 degrees its corner is below it
    ("body-rotated-outside", flume("center = [2.5, 0.35]", "center = [2.5, 0.16]\nangle = 0.785398"),
     "body.caisson.center: the body about [2.5, 0.16] spans [2.252"),
    ("body-polygon-outside", flume("circle = { radius = 0.1 }\ncenter = [1.0, 0.5]",
                                   "polygon = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]\ncenter = [0.2, 0.5]"),
     "body.log.center: the body about [0.2, 0.5] spans [-0.1333"),
    ("body-overlap", flume("center = [1.0, 0.5]", "center = [2.3, 0.5]"),
     "body.log: overlaps body 'caisson': centres 0.25 m apart, less than the sum of their bounding radii 0.25 + 0.1 m"),
    ("body-overlap-3d", flume_3d("center = [3.0, 0.5, 0.6]", "center = [2.2, 0.5, 0.6]"), "body.crate: overlaps body 'ball'"),
    # bodies: mass
    ("body-no-mass", flume("mass = 20.0\n", ""), "body.log: needs exactly one of density or mass, got neither"),
    ("body-density-and-mass", flume("mass = 20.0", "mass = 20.0\ndensity = 500.0"), "body.log: needs exactly one of density or mass, got both"),
    ("body-density-zero", flume("density = 1440.0", "density = 0"), "body.caisson.density: must be > 0, got 0"),
    ("body-mass-string", flume("mass = 20.0", 'mass = "20"'), 'body.log.mass: expected a number, got "20" (string)'),
    # bodies: motion
    ("body-velocity-3", flume("mass = 20.0", "mass = 20.0\nvelocity = [0.0, 0.0, 0.0]"), "body.log.velocity: expected 2 numbers"),
    ("body-omega-2d-2", flume("mass = 20.0", "mass = 20.0\nangular_velocity = [0.0, 1.0]"), "body.log.angular_velocity: expected 1 numbers"),
    ("body-omega-3d-1", flume_3d("angular_velocity = [0.0, 0.0, 1.0]", "angular_velocity = 1.0"),
     "body.ball.angular_velocity: expected 3 numbers [wx, wy, wz] (3D), got 1.0 (float)"),
    ("body-angle-3d", flume_3d("mass = 4.0", "mass = 4.0\nangle = 0.1"), "body.crate.angle: not used in 3D"),
    ("body-angle-nan", flume("mass = 20.0", "mass = 20.0\nangle = nan"), "body.log.angle: must be finite"),
    ("body-orientation-2d", flume("mass = 20.0", "mass = 20.0\norientation = [1.0, 0.0, 0.0, 0.0]"), "body.log.orientation: not used in 2D"),
    ("body-orientation-zero", flume_3d("[2.0, 0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0, 0.0]"), "body.ball.orientation: must be a non-zero quaternion"),
    ("body-orientation-3", flume_3d("[2.0, 0.0, 0.0, 0.0]", "[1.0, 0.0, 0.0]"), "body.ball.orientation: expected 4 numbers [w, x, y, z], got 3"),
    ("body-force-3", flume("mass = 20.0", "mass = 20.0\nforce = [0.0, 0.0, 1.0]"), "body.log.force: expected 2 numbers"),
    # bodies: dofs, friction, coupling
    ("body-dof-y-2d", flume('dofs = ["x"]', 'dofs = ["x", "y"]'), 'body.caisson.dofs[1]: must be one of "x", "z", "rot", got "y"'),
    ("body-dof-rot-3d", flume_3d('dofs = ["x", "z", "ry"]', 'dofs = ["rot"]'), "body.ball.dofs[0]: must be one of \"x\", \"y\", \"z\", \"rx\""),
    ("body-dof-twice", flume('dofs = ["x"]', 'dofs = ["x", "x"]'), 'body.caisson.dofs[1]: "x" is listed twice'),
    ("body-dofs-string", flume('dofs = ["x"]', 'dofs = "x"'), 'body.caisson.dofs: expected an array of "x", "z", "rot"'),
    ("friction-against-unknown", flume('against = "foundation"', 'against = "rock"'),
     'body.caisson.friction.against: no [[solid]] named "rock" (solids: foundation, beach)'),
    ("friction-against-body", flume('against = "foundation"', 'against = "log"'), 'body.caisson.friction.against: no [[solid]] named "log"'),
    ("friction-missing-against", flume('against = "foundation", ', ""), "body.caisson.friction.against: missing required key"),
    ("friction-static-negative", flume("static = 0.6", "static = -0.1"), "body.caisson.friction.static: must be >= 0"),
    ("friction-dynamic-above-static", flume("dynamic = 0.5", "dynamic = 0.7"), "body.caisson.friction.dynamic: must be <= static (0.6), got 0.7"),
    ("friction-threshold-zero", flume("dynamic = 0.5 }", "dynamic = 0.5, threshold_velocity = 0.0 }"),
     "body.caisson.friction.threshold_velocity: must be > 0"),
    ("friction-unknown", flume("dynamic = 0.5 }", "dynamic = 0.5, rolling = 0.1 }"), "body.caisson.friction.rolling: unknown key"),
    ("friction-not-table", flume(FRICTION, 'friction = "foundation"'), "body.caisson.friction: expected a table"),
    ("coupling-unknown", flume("mass = 20.0", 'mass = 20.0\ncoupling = "density"'), 'body.log.coupling: must be one of "implicit", "explicit"'),
]


@pytest.mark.parametrize("text,start", [c[1:] for c in BAD_NEW], ids=[c[0] for c in BAD_NEW])
def test_bad_solid_paddle_absorber_body_names_its_key(write_3d, text: str, start: str) -> None:
    with pytest.raises(SceneError) as e:
        load_scene(write_3d(text))
    msg = str(e.value)
    assert msg.startswith(start), msg
    assert "\n" not in msg


def test_bad_new_case_ids_are_unique() -> None:
    ids = [c[0] for c in BAD + BAD_NEW]
    assert len(set(ids)) == len(ids)


def test_flume_2d_defaults(write_scene) -> None:
    d = load_scene(write_scene(FLUME_2D)).data
    assert d["solid"][1] == {"name": "beach", "polygon": [[3.5, 0.0], [4.0, 0.0], [4.0, 0.4]]}
    assert d["paddle"] == [{"name": "paddle", "kind": "flap", "x": 0.1, "hinge_z": 0.0,
                            "wave": {"height": 0.1, "period": 1.3}, "ramp": 2.6}]
    assert d["absorber"] == [{"x_min": 3.5, "x_max": 4.0}]
    caisson, log = d["body"]
    assert caisson["friction"] == {"against": "foundation", "static": 0.6, "dynamic": 0.5,
                                   "threshold_velocity": 0.001}
    assert caisson["dofs"] == ["x"] and caisson["coupling"] == "implicit"
    assert log == {"name": "log", "circle": {"radius": 0.1}, "center": [1.0, 0.5], "mass": 20.0,
                   "velocity": [0.0, 0.0], "angular_velocity": [0.0], "angle": 0.0,
                   "dofs": ["x", "z", "rot"], "force": [0.0, 0.0], "coupling": "implicit"}


@pytest.mark.parametrize("fluid", ["", "[fluid]\nregion = []\n", "[fluid]\ndensity = 1025.0\n"],
                         ids=["no-fluid-section", "empty-region-array", "no-region"])
def test_a_scene_without_water_loads(write_scene, fluid: str) -> None:
    """Issue 12: no [[fluid.region]] is a dry scene (bodies and solids only), not an error."""
    text = edit("[[fluid.region]]\n" + BOX + "\n", fluid)
    s = load_scene(write_scene(text))
    assert s.data["fluid"]["region"] == []
    assert load_scene(write_scene(s.to_toml(), "resolved.toml")).data == s.data


def test_a_paddle_of_height_zero_loads(write_scene) -> None:
    """Issue 12: height 0 is a paddle at rest, so a sweep over heights may start from still water."""
    d = load_scene(write_scene(flume("height = 0.1", "height = 0.0"))).data
    assert d["paddle"][0]["wave"] == {"height": 0.0, "period": 1.3}
    d = load_scene(write_scene(FLUME_2D), ["paddle.paddle.wave.height=0"]).data
    assert d["paddle"][0]["wave"]["height"] == 0


def test_flume_3d_resolves_paths_and_normalises_orientation(write_3d, tmp_path) -> None:
    d = load_scene(write_3d(FLUME_3D)).data
    assert d["solid"][0]["mesh"] == str((tmp_path / "reef.stl").resolve())
    assert d["paddle"][0]["stroke"] == str((tmp_path / "stroke.csv").resolve())
    assert "hinge_z" not in d["paddle"][0] and d["paddle"][0]["ramp"] == 0.0
    ball, crate = d["body"]
    assert ball["orientation"] == [1.0, 0.0, 0.0, 0.0] and "angle" not in ball
    assert crate["angular_velocity"] == [0.0, 0.0, 0.0]
    assert crate["dofs"] == ["x", "y", "z", "rx", "ry", "rz"]


def test_paths_are_relative_to_the_scene_file(tmp_path, monkeypatch) -> None:
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "reef.stl").write_text("solid reef\nendsolid reef\n")
    (tmp_path / "cases" / "stroke.csv").write_text("t,x\n0,0\n")
    (tmp_path / "cases" / "scene.toml").write_text(FLUME_3D)
    monkeypatch.chdir(tmp_path)
    s = load_scene("cases/scene.toml")
    assert s.data["solid"][0]["mesh"] == str(tmp_path.resolve() / "cases" / "reef.stl")


def test_body_angular_velocity_number_in_2d(write_scene) -> None:
    s = load_scene(write_scene(flume("mass = 20.0", "mass = 20.0\nangular_velocity = 1.5")))
    assert s.data["body"][1]["angular_velocity"] == [1.5]


def test_fixed_body_keeps_empty_dofs_through_toml(write_scene) -> None:
    s = load_scene(write_scene(flume('dofs = ["x"]', "dofs = []")))
    assert s.data["body"][0]["dofs"] == []
    assert Scene.from_toml(s.to_toml()).data == s.data


def test_touching_bodies_are_allowed(write_scene) -> None:
    # Bounding circles 0.25 + 0.1 m meet exactly: not an overlap.
    load_scene(write_scene(flume("center = [1.0, 0.5]", "center = [2.15, 0.35]")))


@pytest.mark.parametrize("text", [FLUME_2D, FLUME_3D], ids=["2d", "3d"])
def test_flume_round_trips_through_toml_and_json(write_3d, write_scene, text: str) -> None:
    s = load_scene(write_3d(text))
    again = load_scene(write_scene(s.to_toml(), "resolved.toml"))
    assert again.data == s.data and again.to_toml() == s.to_toml()
    assert json.loads(s.to_json()) == s.data


@pytest.mark.parametrize("override,path,value", [
    ("body.caisson.density=2000", ("body", 0, "density"), 2000.0),
    ("body.caisson.friction.threshold_velocity=0.002", ("body", 0, "friction", "threshold_velocity"), 0.002),
    ("body.log.center=[1.2, 0.4]", ("body", 1, "center"), [1.2, 0.4]),
    ("body[1].angle=0.5", ("body", 1, "angle"), 0.5),
    ("paddle.paddle.wave.height=0.05", ("paddle", 0, "wave", "height"), 0.05),
    ("paddle.paddle.kind=piston", ("paddle", 0, "kind"), "piston"),
    ("solid.foundation.box.max=[3.0, 0.25]", ("solid", 0, "box", "max"), [3.0, 0.25]),
    ("solid.beach.polygon=[[3.0, 0.0], [4.0, 0.0], [4.0, 0.5]]", ("solid", 1, "polygon"), [[3.0, 0.0], [4.0, 0.0], [4.0, 0.5]]),
    ("absorber[0].strength=5", ("absorber", 0, "strength"), 5.0),
])
def test_override_new_sections(write_scene, override: str, path: tuple[Any, ...], value: object) -> None:
    node: Any = load_scene(write_scene(FLUME_2D), [override]).data
    for p in path:
        node = node[p]
    assert node == value


def test_override_replaces_the_alternative(write_scene) -> None:
    # One of density/mass, one shape, one of wave/stroke: a --set of one drops the other.
    s = load_scene(write_scene(FLUME_2D), ["body.log.density=500", "body.caisson.circle.radius=0.2",
                                           "solid.foundation.polygon=[[2.0, 0.0], [3.0, 0.0], [3.0, 0.2]]"])
    log, caisson = s.data["body"][1], s.data["body"][0]
    assert log["density"] == 500.0 and "mass" not in log
    assert caisson["circle"] == {"radius": 0.2} and "box" not in caisson
    assert "box" not in s.data["solid"][0]


@pytest.mark.parametrize("override,start", [
    ("body.raft.density=1", "--set body.raft.density: no body named 'raft' (have: caisson, log)"),
    ("body.caisson.friction.mu=1", "--set body.caisson.friction.mu: no key 'mu' in body.caisson.friction"),
    ("body.caisson.friction=1", "--set body.caisson.friction: body.caisson.friction is a table"),
    ("absorber.a1.x_min=3", "--set absorber.a1.x_min: absorber entries have no name; address them by index"),
    ("absorber[2].x_min=3", "--set absorber[2].x_min: absorber has 1 entries, no [2]"),
    ("paddle.paddle.wave.height=-1", "paddle.paddle.wave.height: must be >= 0"),
    ("body.caisson.density=-5", "body.caisson.density: must be > 0"),
])
def test_bad_override_of_new_sections_names_it(write_scene, override: str, start: str) -> None:
    with pytest.raises(SceneError) as e:
        load_scene(write_scene(FLUME_2D), [override])
    assert str(e.value).startswith(start), str(e.value)


def test_the_set_tree_is_the_cores() -> None:
    """``--set`` walks the core's key tree (``scene_keys``): its tables, arrays of
    tables and values, with the keys the core checks."""
    from picin_rs import _core
    from picin_rs.scene import _key_tree

    tree = _key_tree()
    assert list(tree) == ["simulation", "domain", "fluid", "solid", "paddle", "absorber", "body",
                          "gauge", "probe", "output"]
    assert tree["simulation"]["dx"] is None and "pic_share" in tree["simulation"]
    assert tree["fluid"]["region"][0]["box"] == {"min": None, "max": None}
    assert isinstance(tree["body"], list) and tree["body"][0]["friction"]["static"] is None
    assert tree["body"][0]["circle"] == {"radius": None} and tree["paddle"][0]["wave"]["hs"] is None
    for path, kind, keys in _core.scene_keys():
        node: Any = tree
        for part in path.split(".") if path else []:
            node = node[part]
            node = node[0] if isinstance(node, list) else node
        assert list(node) == keys, path


def test_the_core_gives_its_defaults_and_limits() -> None:
    from picin_rs import scene_defaults, scene_limits

    d = scene_defaults(2)
    assert d["simulation"]["particles_per_cell"] == 4 and "dx" not in d["simulation"]
    assert d["domain"] == {"gravity": [0.0, -9.81]}
    assert d["fluid"] == {"density": 1000.0, "viscosity": 0.0}
    assert scene_limits()["max_cells"] == 5e7
