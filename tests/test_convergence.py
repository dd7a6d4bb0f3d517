"""Convergence studies (picin_rs.convergence) and ``picin validate``.

The order and extrapolation arithmetic is checked exactly on synthetic data of a
known order; the user API on a tiny real scene (still water at three dx, about a
second); the command on its cheapest case (the friction block, a second or two).
The whole ``picin validate --quick`` set takes minutes and is not run here.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import picin_rs
from picin_rs import PicinError, RunResult, Scene
from picin_rs.convergence import (
    CSV_COLUMNS,
    ERROR_FLOOR,
    convergence_study,
    fitted_order,
    plot_error_vs_runtime,
    probe_mean,
    richardson,
    study_from_runs,
)

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(Path(picin_rs.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}


def fake_run(value: float, dx: float, status: str = "ok", wall_s: float = 1.0) -> RunResult:
    """A run result that carries the measured value in its summary (no simulation)."""
    return RunResult({"t": np.zeros(1)}, {"status": status, "wall_s": wall_s, "steps": 10,
                                          "particles": 100, "dx": dx, "q": value})


def value(result: RunResult) -> float:
    return float(result.summary["q"])


# --- the arithmetic ------------------------------------------------------------

@pytest.mark.parametrize("dxs,p,exact,c", [
    ((0.4, 0.2, 0.1), 2.0, 1.0, 0.5),            # ratio 2
    ((0.3, 0.2, 0.12), 1.5, -3.0, 2.0),          # unequal ratios 1.5 and 1.667
    ((0.1, 0.05, 0.025, 0.0125), 1.0, 10.0, -4.0),  # four runs: the three finest count
    ((0.05, 0.1, 0.2), 3.0, 0.25, 1.0),          # given fine to coarse
])
def test_richardson_recovers_a_known_order_and_limit(dxs, p, exact, c) -> None:
    values = [exact + c * h**p for h in dxs]
    r = richardson(dxs, values)
    assert r.kind == "monotone"
    assert r.order == pytest.approx(p, rel=1e-10)
    assert r.extrapolate == pytest.approx(exact, rel=1e-10, abs=1e-12)


def test_richardson_uses_only_the_three_finest() -> None:
    # The coarsest value is off the asymptotic curve; it must not change the answer.
    dxs = (0.8, 0.4, 0.2, 0.1)
    values = [5.0, *(1.0 + 0.3 * h**2 for h in dxs[1:])]
    r = richardson(dxs, values)
    assert r.order == pytest.approx(2.0, rel=1e-10) and r.extrapolate == pytest.approx(1.0, rel=1e-12)


def test_richardson_says_when_there_is_no_order() -> None:
    assert richardson([0.4, 0.2, 0.1], [1.2, 0.9, 1.05]).kind == "oscillatory"
    diverging = richardson([0.4, 0.2, 0.1], [1.0, 1.1, 1.3])   # differences grow
    assert diverging.kind == "diverging"
    assert math.isnan(diverging.order) and math.isnan(diverging.extrapolate) and not diverging.ok
    same = richardson([0.4, 0.2, 0.1], [2.0, 1.5, 1.5])
    assert same.kind == "converged" and same.extrapolate == 1.5 and math.isnan(same.order)


def test_fitted_order_is_the_slope_of_log_error_on_log_dx() -> None:
    assert fitted_order([0.4, 0.2, 0.1], [3 * 0.4**1.7, 3 * 0.2**1.7, 3 * 0.1**1.7]) == pytest.approx(1.7, rel=1e-12)
    assert math.isnan(fitted_order([0.4, 0.2], [0.0, float("nan")]))


@pytest.mark.parametrize("dxs,values,message", [
    ([0.2, 0.1], [1.0, 2.0], "need at least 3 cell sizes"),
    ([0.2, 0.1, 0.1], [1.0, 2.0, 3.0], "must all differ"),
    ([0.2, -0.1, 0.05], [1.0, 2.0, 3.0], "finite and > 0"),
    ([0.2, 0.1, 0.05], [1.0, 2.0], "of one length"),
    ([0.2, 0.1, 0.05], [1.0, float("nan"), 3.0], "must be finite"),
])
def test_richardson_bad_input(dxs, values, message) -> None:
    with pytest.raises(PicinError, match=message):
        richardson(dxs, values)


# --- studies from runs -----------------------------------------------------------

def test_study_against_an_analytic_reference() -> None:
    dxs = (0.4, 0.2, 0.1)
    runs = [(h, fake_run(2.0 * (1 + 0.5 * h**2), h)) for h in dxs]
    s = study_from_runs("toy", runs, value, reference=2.0, relative=True, error_definition="|q - 2| / 2")
    assert s.reference_kind == "analytic"
    np.testing.assert_allclose(s.errors, [0.5 * h**2 for h in dxs], rtol=1e-12)
    assert s.order == pytest.approx(2.0, rel=1e-12)
    assert s.richardson is not None and s.richardson.extrapolate == pytest.approx(2.0, rel=1e-12)
    assert [r.error_definition for r in s.rows] == ["|q - 2| / 2"] * 3


def test_study_against_richardson_and_a_comparison_beside_it() -> None:
    dxs = (0.1, 0.05, 0.025)
    runs = [(h, fake_run(3.0 - 2.0 * h, h)) for h in reversed(dxs)]   # given fine first
    s = study_from_runs("front", runs, value, comparison=lambda r: value(r) / 2.7 - 1,
                        comparison_definition="q / q_experiment - 1")
    assert s.reference_kind == "richardson" and s.reference == pytest.approx(3.0, rel=1e-12)
    assert s.order == pytest.approx(1.0, rel=1e-10)
    assert list(s.dxs) == list(dxs)                                       # coarse to fine
    np.testing.assert_allclose([r.signed_error for r in s.rows], [-2.0 * h for h in dxs], rtol=1e-9)
    np.testing.assert_allclose([r.comparison_difference for r in s.rows], [(3 - 2 * h) / 2.7 - 1 for h in dxs])


def test_study_that_does_not_converge_reports_no_order_and_no_error() -> None:
    runs = [(h, fake_run(v, h)) for h, v in ((0.4, 1.2), (0.2, 0.9), (0.1, 1.05))]
    s = study_from_runs("noisy", runs, value)
    assert s.reference_kind == "none" and math.isnan(s.order)
    assert np.isnan(s.errors).all()
    assert "oscillatory" in s.note


def test_a_failed_run_keeps_its_status_and_the_others_their_errors() -> None:
    runs = [(0.4, fake_run(1.16, 0.4)), (0.2, fake_run(1.04, 0.2)), (0.1, fake_run(0.0, 0.1, status="unstable"))]
    s = study_from_runs("partial", runs, value, reference=1.0)
    assert [r.status for r in s.rows] == ["ok", "ok", "unstable"]
    np.testing.assert_allclose(s.errors[:2], [0.16, 0.04], rtol=1e-12)
    assert math.isnan(s.errors[2])
    assert s.order == pytest.approx(2.0, rel=1e-12)   # from the two runs that gave a value


def test_csv_has_the_columns_and_reads_back(tmp_path: Path) -> None:
    runs = [(h, fake_run(1 + h, h, wall_s=10 * h)) for h in (0.4, 0.2, 0.1)]
    s = study_from_runs("toy", runs, value, reference=1.0, error_definition="|q - 1|, with a comma")
    path = s.to_csv(tmp_path / "t.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_COLUMNS and CSV_COLUMNS[:4] == ("case", "dx", "error", "wall_s")
    assert [float(r["error"]) for r in rows] == [pytest.approx(h) for h in (0.4, 0.2, 0.1)]
    assert [float(r["wall_s"]) for r in rows] == [pytest.approx(10 * h) for h in (0.4, 0.2, 0.1)]
    assert rows[0]["error_definition"] == "|q - 1|, with a comma"


def test_plot_writes_a_png_and_names_the_extra_when_matplotlib_is_missing(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    runs = [(h, fake_run(1 + h**2, h, wall_s=1 / h)) for h in (0.4, 0.2, 0.1)]
    s = study_from_runs("toy", runs, value, reference=1.0)
    png = plot_error_vs_runtime(s.rows, tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    monkeypatch.setitem(sys.modules, "matplotlib", None)   # import matplotlib now fails
    with pytest.raises(PicinError, match=r"pip install picin_rs\[plot\]"):
        plot_error_vs_runtime(s.rows, tmp_path / "q.png")


def test_convergence_study_refuses_too_few_dx_before_running(fake_core) -> None:
    scene = Scene.from_dict({"simulation": {"dimension": 2, "dx": 0.1, "t_end": 0.1},
                             "domain": {"min": [0, 0], "max": [1, 1]},
                             "fluid": {"region": [{"box": {"min": [0, 0], "max": [0.5, 0.5]}}]}})
    with pytest.raises(PicinError, match="need at least 3 cell sizes"):
        convergence_study(scene, [0.1, 0.05], probe_mean("p1"), reference=1.0)


# --- on the real solver ------------------------------------------------------------

def test_hydrostatic_probe_error_falls_with_dx() -> None:
    """p = rho g (h - z) at a probe 0.4 m deep in still water 0.5 m deep, at dx = 0.1,
    0.05, 0.025 m over 0.5 s, with the particles' own surface (``surface_band = 0``):
    the error must fall at each refinement (measured 2.8e-3, 1.7e-3, 3.4e-4: observed
    order about 1.5). With the carried surface (the default) still water is exact at
    every dx (below ``ERROR_FLOOR``; ``picin validate`` reports it "exact")."""
    pytest.importorskip("picin_rs._core")
    min_order = 0.5
    depth, z = 0.5, 0.1
    scene = Scene.from_dict({
        "simulation": {"dimension": 2, "dx": 0.1, "t_end": 0.5},
        "domain": {"min": [0.0, 0.0], "max": [0.8, 0.7]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0], "max": [0.8, depth]}}]},
        "probe": [{"name": "deep", "position": [0.4, z]}],
        "output": {"interval": 0.02},
    })
    exact = 1000.0 * 9.81 * (depth - z)
    carried = convergence_study(scene, [0.1, 0.05, 0.025], probe_mean("deep", "p", t_start=0.25),
                                reference=exact, relative=True, case="hydrostatic", threads=2)
    print(f"\nhydrostatic probe, carried surface: errors {carried.errors}")
    assert all(e < ERROR_FLOOR for e in carried.errors)
    study = convergence_study(scene.with_overrides(["simulation.surface_band=0"]), [0.1, 0.05, 0.025],
                              probe_mean("deep", "p", t_start=0.25),
                              reference=exact, relative=True, case="hydrostatic", threads=2)
    print(f"\nhydrostatic probe: errors {study.errors}, order {study.order:.2f}, "
          f"wall {[round(r.wall_s, 2) for r in study.rows]} s")
    assert [r.status for r in study.rows] == ["ok"] * 3
    assert all(b < a for a, b in zip(study.errors, study.errors[1:]))
    assert study.order > min_order
    assert all(r.steps > 0 and r.particles > 0 and r.wall_s > 0 for r in study.rows)


def picin(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "picin_rs.cli", *map(str, args)],
                          capture_output=True, text=True, env=ENV, timeout=timeout)


def test_validate_quick_one_case_writes_the_report(tmp_path: Path) -> None:
    """Right after `pip install .`: matplotlib is a core dependency, so the report's
    plot is drawn, never skipped (issue 12)."""
    pytest.importorskip("picin_rs._core")
    out = tmp_path / "v"
    p = picin("validate", "--quick", "--case", "friction", "--out", out, "-j", "2")
    assert p.returncode == 0, p.stderr
    assert "picin validate: friction" in p.stderr
    with open(out / "error_vs_runtime.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {"case", "dx", "error", "wall_s", "error_definition"} <= set(rows[0])
    from picin_rs.validate import CASES
    quick = CASES["friction"]().quick
    assert sorted(float(r["dx"]) for r in rows) == sorted(quick) and {r["case"] for r in rows} == {"friction"}
    assert all(r["status"] == "ok" and float(r["wall_s"]) > 0 for r in rows)
    assert (out / "error_vs_runtime.png").read_bytes()[:4] == b"\x89PNG"
    summary = (out / "summary.md").read_text()
    assert "## friction" in summary and rows[0]["error_definition"] in summary
    for dx in quick:
        assert (out / "runs" / "friction" / f"dx_{dx:.6g}" / "timeseries.csv").is_file()


def test_validate_quiet_prints_nothing(tmp_path: Path) -> None:
    pytest.importorskip("picin_rs._core")
    p = picin("validate", "--quick", "--case", "friction", "--out", tmp_path / "v", "-q", "-j", "2")
    assert p.returncode == 0 and p.stderr == "" and p.stdout == ""


@pytest.mark.parametrize("args,start", [
    (("validate", "--case", "nosuch", "--out", "OUT"), "--case nosuch: unknown validation case (known: "),
    (("validate", "--quick"), "the following arguments are required: --out"),
])
def test_validate_usage_errors_exit_2_with_one_line(tmp_path: Path, args, start) -> None:
    p = picin(*(tmp_path / "o" if a == "OUT" else a for a in args), timeout=60)
    assert p.returncode == 2
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("picin: error: " + start), p.stderr
    assert not (tmp_path / "o").exists()


def test_validate_api_refuses_an_unknown_case(tmp_path: Path) -> None:
    from picin_rs.validate import validate
    with pytest.raises(PicinError, match="unknown validation case 'nosuch'"):
        validate(tmp_path / "v", cases=["nosuch"])
    assert not (tmp_path / "v").exists()


def test_every_validation_dx_divides_its_domain() -> None:
    """The core rounds the number of cells: a dx that does not divide the domain
    moves its walls, and the study would measure that instead of convergence."""
    from picin_rs.validate import CASES
    for name, build in CASES.items():
        case = build()
        assert len(case.quick) >= 3 and len(case.full) >= 3, name
        data = case.scene().data["domain"]
        for dx in {*case.quick, *case.full}:
            for lo, hi in zip(data["min"], data["max"]):
                n = (hi - lo) / dx
                assert abs(n - round(n)) < 1e-6, f"{name}: dx = {dx} gives {n} cells"


def test_reuse_reads_back_finished_runs_of_the_same_scene(fake_core, tmp_path: Path) -> None:
    from conftest import SCENE_2D
    made = []
    original = fake_core.__init__

    def counting(self, scene_json: str, threads: int = 0) -> None:
        made.append(scene_json)
        original(self, scene_json, threads)

    fake_core.__init__ = counting
    scene = Scene.from_toml(SCENE_2D)
    args = dict(reference=4000.0, out=tmp_path / "s")
    first = convergence_study(scene, [0.1, 0.05, 0.025], probe_mean("p1"), **args)
    assert len(made) == 3
    again = convergence_study(scene, [0.1, 0.05, 0.025], probe_mean("p1"), reuse=True, **args)
    assert len(made) == 3                                          # nothing ran
    assert [r.wall_s for r in again.rows] == pytest.approx([r.wall_s for r in first.rows])
    changed = convergence_study(scene, [0.1, 0.05, 0.025], probe_mean("p1"), reuse=True,
                                overrides=["simulation.t_end=0.05"], **args)
    assert len(made) == 6 and all(r.status == "ok" for r in changed.rows)   # another scene: run again


def test_falls_verdict_tells_the_floor_from_a_rise() -> None:
    """Issue 11, item 5: an error that rises only within the seeds' scatter has fallen
    to its noise floor; one that rises above it is "no", with the stated reason."""
    from picin_rs.validate import NoiseFloor, falls_verdict
    floor = NoiseFloor(0.01, (1, 2), 1e-3)
    assert falls_verdict(np.array([1e-1, 1e-2, 5e-4, 8e-4]), floor) == "yes (to the noise floor, 1e-03)"
    assert falls_verdict(np.array([1e-1, 1e-2, 2e-3]), floor) == "yes"
    assert falls_verdict(np.array([1e-1, 1e-2, 2e-2]), floor) == "no (not traced)"
    # A rise smaller than the floor while the errors are above it: the seeds cannot order
    # the two (the wavemaker's 0.0248 to 0.0266 against its floor of 0.014); one just
    # over the floor they can.
    assert (falls_verdict(np.array([1e-1, 1e-2, 1.05e-2, 1e-4]), floor)
            == "yes (but for a rise of 5.0e-04 within the noise floor, 1.0e-03)")
    assert falls_verdict(np.array([1e-1, 1e-2, 1.2e-2, 1e-4]), floor) == "no (not traced)"
    # A stated limit is the traced reason for the stall, and the verdict keeps it.
    assert falls_verdict(np.array([1e-1, 1e-2, 1.05e-2, 1e-4]), floor, "the step") == "no: the step"
    assert falls_verdict(np.array([1e-1, 5e-4, 2e-3]), floor, "linear theory") == "no: linear theory"
    assert falls_verdict(np.array([1e-14, 0.0, 1e-13]), None) == "exact"
    assert falls_verdict(np.array([1e-2, np.nan]), floor) == "n/a"
    # No Richardson reference: the three finest values within twice the floor, or not.
    values = np.array([3.30, 3.350, 3.354, 3.352])
    assert falls_verdict(np.full(4, np.nan), floor, values=values).startswith("converged within the noise")
    spread = falls_verdict(np.full(4, np.nan), NoiseFloor(0.01, (1, 2), 1e-4), values=values)
    assert spread.startswith("no: the three finest do not converge monotonically") and spread.endswith("(not traced)")
    assert falls_verdict(np.full(4, np.nan), NoiseFloor(0.01, (1, 2), 1e-4), "an experiment", values) == "no: an experiment"


def test_validate_measures_the_noise_floor_between_seeds(tmp_path: Path) -> None:
    """The finest quick run of still water again at seeds 1 and 2: the floor is their
    largest difference, written to the report beside the errors."""
    pytest.importorskip("picin_rs._core")
    from picin_rs.validate import CASES, validate
    studies = validate(tmp_path / "v", quick=True, cases=["still_water"], plot=False)
    finest = CASES["still_water"]().quick[-1]
    for seed in (1, 2):
        assert (tmp_path / "v" / "runs" / "still_water" / f"dx_{finest:.6g}_seed_{seed}" / "timeseries.csv").is_file()
    summary = (tmp_path / "v" / "summary.md").read_text()
    print(summary)
    assert "noise floor" in summary
    assert f"the largest difference from seeds 1, 2 at dx = {finest:.4g} m" in summary
    assert {s.case for s in studies} == {"still_water/pressure", "still_water/speed"}


def test_the_dam_breaks_gauges_read_every_column_of_its_cell_sizes() -> None:
    """The layer front joins the columns' heights linearly only if a gauge sits on each
    column's centre (there it reads that column alone) at every dx of the study."""
    from picin_rs.validate import CASES, DAM_GAUGE_DX, DAM_GAUGES
    case = CASES["dam_break"]()
    gauges = {g["name"]: g["x"] for g in case.scene().data["gauge"]}
    xs = [gauges[f"layer{j}"] for j in DAM_GAUGES]
    for dx in {*case.quick, *case.full}:
        centres = (np.arange(round(1.5 / dx)) + 0.5) * dx
        inside = centres[(centres >= xs[0]) & (centres <= xs[-1])]
        assert len(inside) > 0
        k = inside / DAM_GAUGE_DX
        assert np.abs(k - np.round(k)).max() < 1e-9, f"dx = {dx}: a column centre between gauges"


def test_the_layer_front_is_where_the_layer_ends_at_T() -> None:
    """A wedge of slope s whose tip moves at speed u: the layer of depth d ends d / s
    behind the tip, at every row; between rows the front is interpolated in time."""
    from picin_rs.validate import DAM_A, DAM_GAUGE_DX, DAM_GAUGES, DAM_LAYER, DAM_T, G, _layer, layer_front
    t = np.arange(0.0, 0.31, 0.01)
    slope, speed, tip0 = 0.2, 2.0, 0.3
    tips = tip0 + speed * t
    x = np.array([j * DAM_GAUGE_DX for j in DAM_GAUGES])
    ts = {"t": t, "fluid.x_max": tips}
    for j, xj in zip(DAM_GAUGES, x):
        ts[f"layer{j}.surface"] = np.maximum(slope * (tips - xj), 0.0)
    result = RunResult(ts, {"status": "ok"})
    t_at = DAM_T / math.sqrt(2 * G / DAM_A)
    expected = (tip0 + speed * t_at - DAM_LAYER / slope) / DAM_A
    print(f"\nlayer front of the wedge at T = {DAM_T}: {_layer(result):.12f}, expected {expected:.12f}")
    assert _layer(result) == pytest.approx(expected, rel=1e-12)
    # Beyond the gauges there is no front, and the measure says so.
    assert math.isnan(layer_front(x, np.full(len(x), 1.0), DAM_LAYER))
    far = RunResult({**ts, **{f"layer{j}.surface": np.zeros(len(t)) for j in DAM_GAUGES}}, {"status": "ok"})
    with pytest.raises(ValueError, match="lies outside the gauges"):
        _layer(far)
