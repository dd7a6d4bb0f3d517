"""Sweeps on Dask (issue 12, item 3): the table, skipped re-runs, failed cases, a killed
worker, and validate / convergence studies through the same executor.

One LocalCluster of 2 workers (one task each) serves the module; every case is a
10 x 10 to 50 x 50 cell tank of under two seconds.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("picin_rs._core")
distributed = pytest.importorskip("distributed")
pd = pytest.importorskip("pandas")

import picin_rs  # noqa: E402
from picin_rs import PicinError  # noqa: E402
from picin_rs.convergence import convergence_study, probe_mean  # noqa: E402
from picin_rs.sweep import Case, metric_value, parse_vary, read_cases  # noqa: E402

TANK = """\
[simulation]
dimension = 2
dx = 0.1
t_end = 0.3

[domain]
min = [0.0, 0.0]
max = [1.0, 1.0]

[[fluid.region]]
box = { min = [0.0, 0.0], max = [0.4, 0.5] }

[[gauge]]
name = "g1"
x = 0.5

[[probe]]
name = "deep"
position = [0.2, 0.1]

[output]
interval = 0.05
"""


@pytest.fixture(scope="module")
def client():
    import logging

    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR, env={"PICIN_RUN_THREADS": "1"})
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture
def tank(tmp_path: Path) -> Path:
    p = tmp_path / "tank.toml"
    p.write_text(TANK, encoding="utf-8")
    return p


def test_vary_is_split_at_top_level_commas_and_read_as_toml() -> None:
    v = parse_vary(["simulation.dx=0.1,0.05", "fluid.region[0].box.max=[0.4, 0.5],[0.3,0.6]",
                    "simulation.transfer=flip,\"apic\""])
    assert v == {"simulation.dx": [0.1, 0.05], "fluid.region[0].box.max": [[0.4, 0.5], [0.3, 0.6]],
                 "simulation.transfer": ["flip", "apic"]}
    for bad, msg in ((["simulation.dx"], "expected KEY=V1,V2"), (["simulation.dx=0.1,"], "an empty value"),
                     (["a=1", "a=2"], "given twice")):
        with pytest.raises(PicinError, match=msg):
            parse_vary(bad)
    # Names are stable, readable where they can be, and distinct where sanitised.
    assert Case((("simulation.dx", 0.05), ("simulation.transfer", "apic"))).name == \
        "simulation.dx=0.05__simulation.transfer=apic"
    a, b = Case((("k", "a b"),)).name, Case((("k", "a_b"),)).name
    assert a != b and a.startswith("k=a_b-")


def test_metrics_from_summary_and_columns() -> None:
    import numpy as np
    ts = {"t": np.array([0.0, 0.1, 0.2]), "c": np.array([1.0, 3.0, float("nan")])}
    s = {"wall_s": 2.5, "phases": {"pressure": 0.5}}
    got = {m: metric_value(m, s, ts) for m in ("wall_s", "phases.pressure", "max:c", "min:c", "last:c",
                                                "argmax:c", "range:c", "mean:c")}
    print("metrics:", got)
    assert got == {"wall_s": 2.5, "phases.pressure": 0.5, "max:c": 3.0, "min:c": 1.0, "last:c": 3.0,
                   "argmax:c": 0.1, "range:c": 2.0, "mean:c": 2.0}
    with pytest.raises(KeyError, match="no column 'x'"):
        metric_value("max:x", s, ts)


def test_sweep_on_two_workers_table_rerun_and_failures(client, tank: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    vary = {"simulation.dx": [0.1, 0.05], "simulation.transfer": ["flip", "apic"]}
    t0 = time.perf_counter()
    df = picin_rs.sweep(tank, out, vary=vary, metrics=["max:fluid.x_max", "mean:deep.p", "steps"],
                        client=client)
    first = time.perf_counter() - t0
    print(df.to_string(), f"\nfirst sweep {first:.1f} s")
    assert list(df["case"]) == [f"simulation.dx={dx}__simulation.transfer={tr}"
                                for dx in (0.1, 0.05) for tr in ("flip", "apic")]
    assert list(df.columns[:3]) == ["case", "simulation.dx", "simulation.transfer"]
    assert (df["status"] == "done").all() and (df["error"] == "").all() and not df["reused"].any()
    for _, row in df.iterrows():
        folder = out / "cases" / row["case"]
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["status"] == "ok" and summary["dx"] == row["simulation.dx"]
        assert row["steps"] == summary["steps"] and row["max:fluid.x_max"] > 0.4
        assert 0 < row["mean:deep.p"] < 9810 * 0.5  # below the column's first hydrostatic head
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["case"]) == list(df["case"]) and (out / "sweep.png").stat().st_size > 1000

    # Re-run, with one more value and a bad one: done cases are read back, not run.
    mtimes = {c: (out / "cases" / c / "summary.json").stat().st_mtime_ns for c in df["case"]}
    vary["simulation.dx"] = [0.1, 0.05, -1.0]
    df2 = picin_rs.sweep(tank, out, vary=vary, metrics=["max:fluid.x_max"], client=client)
    print(df2[["case", "status", "error", "reused"]].to_string())
    assert list(df2["reused"]) == [True] * 4 + [False] * 2
    assert {c: (out / "cases" / c / "summary.json").stat().st_mtime_ns for c in df["case"]} == mtimes
    assert list(df2["max:fluid.x_max"][:4]) == list(df["max:fluid.x_max"])
    bad = df2[df2["status"] == "failed"]
    assert len(bad) == 2 and (bad["error"] == "simulation.dx: must be > 0, got -1.0").all()


def test_a_case_the_core_refuses_is_recorded_and_the_others_run(client, tank: Path, tmp_path: Path) -> None:
    """The core (on the worker) refuses a region too small for one particle."""
    cases = tmp_path / "cases.csv"
    cases.write_text('simulation.dx,fluid.region[0].box.max\n0.1,\n0.1,"[0.01, 0.01]"\n0.05,\n',
                     encoding="utf-8")
    assert [c.name for c in read_cases(cases)][0] == "simulation.dx=0.1"
    df = picin_rs.sweep(tank, tmp_path / "s", cases=cases, client=client, plot=False)
    print(df[["case", "status", "error"]].to_string())
    assert list(df["status"]) == ["done", "failed", "done"]
    err = df["error"][1]
    assert err.startswith("fluid.region") and "\n" not in err


def test_a_worker_killed_mid_case_loses_nothing(client, tank: Path, tmp_path: Path) -> None:
    """SIGKILL the worker process while it runs a case: the scheduler re-runs that case
    on a worker that lives, and every case finishes."""
    pids = client.run(os.getpid)
    out = tmp_path / "kill"
    vary = {"simulation.dx": [0.025], "simulation.t_end": [1.0, 0.8]}
    result: dict[str, object] = {}
    thread = threading.Thread(target=lambda: result.update(df=picin_rs.sweep(
        tank, out, vary=vary, client=client, plot=False)))
    thread.start()
    victim, killed_at = None, 0.0
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline and thread.is_alive():
        for who, keys in client.processing().items():
            for key in keys:
                name = str(key).split("-", 3)[3] if str(key).startswith("picin-") else ""
                folder = out / "cases" / name
                # mid-run: the run has started writing and not finished
                if name and (folder / "timeseries.csv").exists() and not (folder / "summary.json").exists():
                    victim = name
                    os.kill(pids[who], signal.SIGKILL)
                    killed_at = time.time()
                    break
            if victim:
                break
        time.sleep(0.02)
    thread.join(timeout=120)
    assert victim is not None, "no case was caught running"
    df = result["df"]
    print(f"killed the worker running {victim}")
    print(df[["case", "status", "error", "steps", "wall_s"]].to_string())
    assert (df["status"] == "done").all()
    summary = out / "cases" / victim / "summary.json"
    assert summary.stat().st_mtime > killed_at  # the case ran again after the kill
    rows = (out / "cases" / victim / "timeseries.csv").read_text().splitlines()
    t_end = float(df.set_index("case")["simulation.t_end"][victim])
    assert len(rows) == 1 + round(t_end / 0.05) + 1 and json.loads(summary.read_text())["status"] == "ok"


def test_convergence_study_and_validate_through_the_cluster_match_serial(client, tank: Path,
                                                                         tmp_path: Path) -> None:
    """The same executor: by the client, or by the scheduler's address as
    `--scheduler` gives it; same scenes, same results as the serial runs."""
    from picin_rs.validate import validate

    args = dict(measure=probe_mean("deep", t_start=0.1), reference=9810 * 0.4, relative=True)
    serial = convergence_study(tank, [0.1, 0.05, 0.025], **args)
    dask = convergence_study(tank, [0.1, 0.05, 0.025], client=client.scheduler.address, out=tmp_path / "c",
                             **args)
    print("errors, serial:", serial.errors, "on the cluster:", dask.errors)
    assert list(serial.errors) == list(dask.errors)
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["dx_0.025", "dx_0.05", "dx_0.1"]
    # still_water also runs its finest cell size at two more seeds (the noise floor).
    here = validate(tmp_path / "v1", quick=True, cases=["friction", "still_water"], plot=False)
    there = validate(tmp_path / "v2", quick=True, cases=["friction", "still_water"], plot=False, client=client)
    print("friction, serial:", here[0].values, "on the cluster:", there[0].values)
    assert [list(s.values) for s in here] == [list(s.values) for s in there] and len(there[0].rows) == 3
    floors = [[line for line in (v / "summary.md").read_text().splitlines() if line.startswith("- noise floor")]
              for v in (tmp_path / "v1", tmp_path / "v2")]
    assert floors[0] == floors[1] and len(floors[0]) == 2


def test_cli_sweep_and_its_usage_errors(client, tank: Path, tmp_path: Path, capsys) -> None:
    from picin_rs import cli

    p = subprocess.run([sys.executable, "-m", "picin_rs.cli", "sweep", str(tank), "--out", str(tmp_path / "o"),
                        "--vary", "simulation.dx=0.1,0.05", "--metric", "last:g1.surface",
                        "--scheduler", client.scheduler.address, "--no-plot"],
                       capture_output=True, text=True, timeout=120)
    print(p.stdout, p.stderr)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"picin: 2 of 2 cases done -> {tmp_path / 'o' / 'sweep.csv'}"
    assert "simulation.dx=0.05: done" in p.stderr
    for args, msg in ((["--vary", "simulation.dx"], "--vary simulation.dx: expected KEY=V1,V2,..."),
                      (["--vary", "simulation.dx=1", "--metric", "top:t"], "--metric top:t: expected"),
                      (["--cases", tmp_path / "none.csv"], f"--cases {tmp_path / 'none.csv'}: cannot read"),
                      (["--vary", "simulation.dx=1", "--workers", "0"], "argument --workers")):
        with pytest.raises(SystemExit) as e:
            cli.main(["sweep", str(tank), "--out", str(tmp_path / "u"), *map(str, args)])
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.startswith(f"picin: error: {msg}"), err
        assert len(err.splitlines()) == 1
    assert not (tmp_path / "u").exists()
