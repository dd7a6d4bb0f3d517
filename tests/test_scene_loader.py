"""The scene loader: every bad input fails with one line naming its key; overrides; round trip."""

from __future__ import annotations

import json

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
    ("solid", SCENE_2D + "[[solid]]\nname = 'f'\n", "solid: solids are not available in this version"),
    ("paddle", SCENE_2D + "[[paddle]]\nname = 'p'\n", "paddle: paddles are not available"),
    ("absorber", SCENE_2D + "[[absorber]]\nx_min = 0.9\n", "absorber: absorbers are not available"),
    ("body", SCENE_2D + "[[body]]\nname = 'b'\n", "body: rigid bodies are not available"),
    # missing required keys
    ("missing-simulation", "[domain]" + SCENE_2D.split("[domain]")[1], "simulation.dimension: missing required key"),
    ("missing-dimension", edit("dimension = 2\n", ""), "simulation.dimension: missing required key"),
    ("missing-dx", edit("dx = 0.1\n", ""), "simulation.dx: missing required key"),
    ("missing-t_end", edit("t_end = 0.1\n", ""), "simulation.t_end: missing required key"),
    ("missing-domain", edit("[domain]\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\n", ""), "domain.min: missing required key"),
    ("missing-domain-min", edit("min = [0.0, 0.0]\nmax = [1.0", "max = [1.0"), "domain.min: missing required key"),
    ("missing-domain-max", edit("max = [1.0, 1.0]\n", ""), "domain.max: missing required key"),
    ("missing-region", edit("[[fluid.region]]\n" + BOX + "\n", ""), "fluid.region: at least one"),
    ("empty-region-array", edit("[[fluid.region]]\n" + BOX + "\n", "[fluid]\nregion = []\n"), "fluid.region: at least one"),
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
    ("cfl-zero", edit("dx = 0.1", "dx = 0.1\ncfl = 0.0"), "simulation.cfl: must lie in (0, 10], got 0.0"),
    ("cfl-11", edit("dx = 0.1", "dx = 0.1\ncfl = 11"), "simulation.cfl: must lie in (0, 10], got 11"),
    ("flip-above-1", edit("dx = 0.1", "dx = 0.1\nflip_ratio = 1.5"), "simulation.flip_ratio: must lie in [0, 1]"),
    ("flip-negative", edit("dx = 0.1", "dx = 0.1\nflip_ratio = -0.1"), "simulation.flip_ratio: must lie in [0, 1]"),
    ("ppc-5", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 5"), "simulation.particles_per_cell: must be k^2"),
    ("ppc-49", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 49"), "simulation.particles_per_cell: must be k^2"),
    ("ppc-4-in-3d", edit("dx = 0.1", "dx = 0.1\nparticles_per_cell = 4", SCENE_3D), "simulation.particles_per_cell: must be k^3"),
    ("seed-negative", edit("dx = 0.1", "dx = 0.1\nseed = -1"), "simulation.seed: must be >= 0"),
    ("transfer-unknown", edit("dx = 0.1", 'dx = 0.1\ntransfer = "flop"'), "simulation.transfer: must be one of"),
    ("solver-unknown", edit("dx = 0.1", 'dx = 0.1\npressure_solver = "lu"'), "simulation.pressure_solver: must be one of"),
    ("tolerance-zero", edit("dx = 0.1", "dx = 0.1\npressure_tolerance = 0.0"), "simulation.pressure_tolerance: must be > 0"),
    ("tolerance-one", edit("dx = 0.1", "dx = 0.1\npressure_tolerance = 1.0"), "simulation.pressure_tolerance: must be < 1"),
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
        "pressure_solver": "auto", "pressure_tolerance": 1e-8,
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
    assert list(d) == ["simulation", "domain", "fluid", "gauge", "probe", "output"]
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
    ("body.caisson.density=2000", "--set body.caisson.density: rigid bodies are not available"),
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
