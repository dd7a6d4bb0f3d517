"""SPHERIC benchmark 2 (Kleefsman et al. 2005): the 3D dam break against a box,
cases/kleefsman_3d.toml, held against the measured record at a coarse cell size.

Reference: the record shipped as python/picin_rs/data/validation/kleefsman_2005_spheric2.dat
(read by picin_rs.analysis.load_spheric2, its water heights relabelled in gauge
order). Metrics, defined once in picin_rs.validate (the same `picin validate` uses):
- H4 (reservoir) and H2: the RMS difference of the water height from the record over
  0 to 2 s; and the front's arrival at H2 (first height above 2 cm; measured 0.368 s);
- P1 and P3 (front face, 0.021 and 0.101 m up, the probes half a cell off the face):
  the mean pressure over 0.5 to 1.5 s, the quasi-steady load after the impact
  (measured 3,459 and 3,193 Pa); and the impact's arrival at P1 (first above 1 kPa;
  measured 0.394 s). The spike's peak depends on sampling and is not held.
The tolerances below are what this solver meets at the tested dx, measured, with a
margin for the particles' noise; the finer runs of `picin validate --case kleefsman`
are in docs/validation.md. The test writes computed against measured to a PNG (its
path is printed). Each test prints what it measured (`pytest -s`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import RunResult, load_scene, run  # noqa: E402
from picin_rs.analysis import load_spheric2  # noqa: E402
from picin_rs.plot import spheric2_comparison  # noqa: E402
from picin_rs.validate import (  # noqa: E402
    SPHERIC2_T_END,
    cases_dir,
    spheric2_height_rms,
    spheric2_measured_pressure_mean,
    spheric2_pressure_mean,
    spheric2_probe_overrides,
)

#: 48 cells along the tank, 15 across and up (the box 2.4 cells high): the coarsest
#: that resolves the box's front face into the pressures below it.
DX = 3.22 / 48
#: Measured at DX on this build (`picin validate --case kleefsman`, the same run): H4 RMS
#: 0.58 cm, H2 RMS 2.32 cm, the front at H2 0.400 s (0.032 s late); P1 mean 3,316 Pa
#: (-4%), P3 1,969 Pa (-38%: 1.5 cells up the face, the load's profile is not resolved
#: yet), the impact at P1 0.430 s (0.036 s late). At dx = 3.22 / 32 P1 was -26%.
HEIGHT_RMS_TOLERANCE = {"H4": 0.01, "H2": 0.035}     # m
ARRIVAL_TOLERANCE = 0.06                              # s, at H2 and at P1
PRESSURE_MEAN_TOLERANCE = {"P1": 0.15, "P3": 0.5}     # relative to the measured mean


def _first_above(t: np.ndarray, y: np.ndarray, level: float) -> float:
    above = np.flatnonzero(y > level)
    return float(t[above[0]]) if len(above) else float("inf")


@pytest.fixture(scope="module")
def coarse(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    scene = load_scene(cases_dir() / "kleefsman_3d.toml",
                       [f"simulation.dx={DX!r}", f"simulation.t_end={SPHERIC2_T_END}",
                        *spheric2_probe_overrides(DX)])
    out = tmp_path_factory.mktemp("kleefsman")
    result = run(scene, out / "run", threads=2)
    assert result.ok, result.summary["status"]
    png = spheric2_comparison([(f"dx = {DX:.4f} m", result)], out / "kleefsman_vs_record.png")
    print(f"\nkleefsman at dx = {DX:.4f} m: {result.summary['steps']} steps, {result.summary['wall_s']:.1f} s wall, "
          f"{result.summary['particles']} particles; computed against measured: {png}")
    return result


def test_water_heights_follow_the_record(coarse: RunResult) -> None:
    rec = load_spheric2()
    ts = coarse.timeseries
    rms = {g: spheric2_height_rms(coarse, g) for g in HEIGHT_RMS_TOLERANCE}
    arrival = _first_above(ts["t"], ts["H2.surface"], 0.02)
    measured_arrival = _first_above(rec["t"], rec["H2"], 0.02)
    at_2s = float(np.interp(2.0, ts["t"], ts["H4.surface"]))
    print(f"RMS against the record over 0-2 s: {', '.join(f'{g} {v * 100:.2f} cm' for g, v in rms.items())}; "
          f"front at H2 {arrival:.3f} s (measured {measured_arrival:.3f} s); H4 at 2 s {at_2s:.3f} m "
          f"(measured {np.interp(2.0, rec['t'], rec['H4']):.3f} m)")
    for g, tol in HEIGHT_RMS_TOLERANCE.items():
        assert rms[g] <= tol, g
    assert abs(arrival - measured_arrival) <= ARRIVAL_TOLERANCE


def test_pressures_on_the_box_follow_the_record(coarse: RunResult) -> None:
    rec = load_spheric2()
    ts = coarse.timeseries
    means = {p: (spheric2_pressure_mean(coarse, p), spheric2_measured_pressure_mean(p))
             for p in PRESSURE_MEAN_TOLERANCE}
    impact = _first_above(ts["t"], ts["P1.p"], 1000.0)
    measured_impact = _first_above(rec["t"], rec["P1"], 1000.0)
    print("mean over 0.5-1.5 s: " + ", ".join(f"{p} {c:.0f} Pa vs {m:.0f} ({c / m - 1:+.1%})"
                                               for p, (c, m) in means.items())
          + f"; impact at P1 {impact:.3f} s (measured {measured_impact:.3f} s)")
    for p, (computed, measured) in means.items():
        assert abs(computed / measured - 1) <= PRESSURE_MEAN_TOLERANCE[p], p
    assert abs(impact - measured_impact) <= ARRIVAL_TOLERANCE


def test_the_plot_shows_computed_against_measured(coarse: RunResult) -> None:
    assert coarse.out is not None
    png = Path(coarse.out).parent / "kleefsman_vs_record.png"
    print(png, png.stat().st_size, "bytes")
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_validate_draws_the_case_against_the_record(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`picin validate --case kleefsman` writes its runs against the record; here the
    quick cell sizes for 0.3 s, before any window the quantities need (so they are
    NaN, which the report says)."""
    import dataclasses

    from picin_rs import validate as v

    case = v.CASES["kleefsman"]()
    short = dataclasses.replace(case, scene=lambda: load_scene(cases_dir() / "kleefsman_3d.toml",
                                                               ["simulation.t_end=0.3"]))
    monkeypatch.setitem(v.CASES, "kleefsman", lambda: short)
    studies = v.validate(tmp_path / "v", quick=True, cases=["kleefsman"], threads=2)
    png = tmp_path / "v" / "kleefsman_vs_experiment.png"
    print([s.case for s in studies], png.stat().st_size, "bytes")
    assert [s.case for s in studies] == ["kleefsman/H4", "kleefsman/H2", "kleefsman/P1", "kleefsman/P3"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(not np.isfinite(s.values).any() for s in studies)   # the runs end before the windows
