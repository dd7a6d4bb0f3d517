"""Restart (issue 12): ``output.checkpoint_interval`` and ``picin run --resume DIR``.

The reference is the unbroken run of the same scene; the tolerance is none: every row of
``timeseries.csv`` is compared as written (the ``wall_s`` column, wall-clock time, aside)
and every frame file byte for byte.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, run  # noqa: E402
from picin_rs.errors import CheckpointError  # noqa: E402
from picin_rs.run import resume  # noqa: E402

#: Particles, a piston paddle, a free body (implicit) and one coupled explicitly, a fixed
#: solid (its load is read from the checkpoint's pressure), an absorber, a gauge and a
#: probe, frames on: every kind of state a checkpoint carries.
FLUME_2D = {
    "simulation": {"dimension": 2, "dx": 0.05, "t_end": 0.6},
    "domain": {"min": [0.0, 0.0], "max": [1.6, 0.6]},
    "fluid": {"region": [{"box": {"min": [0.1, 0.0], "max": [1.6, 0.3]}}]},
    "paddle": [{"name": "pad", "kind": "piston", "x": 0.1,
                "wave": {"height": 0.04, "period": 0.8}, "ramp": 0.2}],
    "absorber": [{"x_min": 1.3, "x_max": 1.6}],
    "solid": [{"name": "step", "box": {"min": [1.15, 0.0], "max": [1.3, 0.1]}, "moment_about": [1.3, 0.0]}],
    "body": [{"name": "a", "box": {"size": [0.2, 0.1]}, "center": [0.6, 0.3], "density": 500.0},
             {"name": "b", "circle": {"radius": 0.06}, "center": [1.05, 0.35], "density": 700.0,
              "coupling": "explicit"}],
    "gauge": [{"name": "g", "x": 0.8}],
    "probe": [{"name": "p", "position": [0.8, 0.1]}],
    "output": {"interval": 0.05, "frames": True, "checkpoint_interval": 0.2,
               "checkpoint_keep": 100},
}

#: An absorbing piston making an irregular sea: the absorption's correction is state.
ABSORBING_SEA_2D = {
    "simulation": {"dimension": 2, "dx": 0.05, "t_end": 0.6},
    "domain": {"min": [0.0, 0.0], "max": [1.6, 0.6]},
    "fluid": {"region": [{"box": {"min": [0.1, 0.0], "max": [1.6, 0.3]}}]},
    "paddle": [{"name": "pad", "kind": "piston", "x": 0.1, "absorption": True, "ramp": 0.2,
                "wave": {"spectrum": "jonswap", "hs": 0.04, "tp": 0.8, "components": 20}}],
    "gauge": [{"name": "g", "x": 0.8}],
    "output": {"interval": 0.05, "checkpoint_interval": 0.2, "checkpoint_keep": 100},
}

#: A sphere dropped into water, 3D.
DROP_3D = {
    "simulation": {"dimension": 3, "dx": 0.05, "t_end": 0.4},
    "domain": {"min": [0.0, 0.0, 0.0], "max": [0.4, 0.3, 0.4]},
    "fluid": {"region": [{"box": {"min": [0.0, 0.0, 0.0], "max": [0.4, 0.3, 0.2]}}]},
    "body": [{"name": "s", "sphere": {"radius": 0.06}, "center": [0.2, 0.15, 0.3],
              "density": 800.0}],
    "output": {"interval": 0.05, "checkpoint_interval": 0.1, "checkpoint_keep": 100},
}


def _rows(run_dir: Path) -> list[str]:
    """timeseries.csv's lines as written, the wall_s column left out."""
    lines = (run_dir / "timeseries.csv").read_text(encoding="utf-8").splitlines()
    wall = lines[0].split(",").index("wall_s")
    return [",".join(c for i, c in enumerate(ln.split(",")) if i != wall) for ln in lines]


def assert_same_outputs(reference: Path, resumed: Path) -> int:
    """Every row and every frame file identical; returns the number of frame files."""
    a, b = _rows(reference), _rows(resumed)
    assert len(a) == len(b), f"{len(b) - 1} rows after resuming, {len(a) - 1} unbroken"
    for i, (x, y) in enumerate(zip(a, b)):
        assert x == y, f"row {i} differs:\n unbroken {x}\n resumed  {y}"
    frames_a = sorted(p.name for p in (reference / "frames").glob("*")) if (reference / "frames").is_dir() else []
    frames_b = sorted(p.name for p in (resumed / "frames").glob("*")) if (resumed / "frames").is_dir() else []
    assert frames_a == frames_b
    for name in frames_a:
        assert (reference / "frames" / name).read_bytes() == (resumed / "frames" / name).read_bytes(), name
    return len(frames_a)


def _checkpoints(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "checkpoints").glob("checkpoint_*.bin"))


@pytest.mark.parametrize("data", [FLUME_2D, DROP_3D, ABSORBING_SEA_2D], ids=["flume_2d", "drop_3d", "absorbing_sea_2d"])
def test_a_run_resumed_from_each_of_its_checkpoints_is_bit_identical(tmp_path: Path, data: dict) -> None:
    reference = tmp_path / "unbroken"
    assert run(Scene.from_dict(data), reference, threads=1).ok
    checkpoints = _checkpoints(reference)
    assert len(checkpoints) >= 2, checkpoints
    for c in checkpoints:
        d = tmp_path / c.stem
        shutil.copytree(reference, d)
        # As the run stood when this checkpoint was its newest: later ones not yet written.
        for later in _checkpoints(d):
            if later.name > c.name:
                later.unlink()
        (d / "summary.json").unlink()
        r = resume(d, threads=2)
        assert r.ok and r.summary["rows"] == len(_rows(reference)) - 1
        frames = assert_same_outputs(reference, d)
        print(f"{c.name}: resumed on 2 threads, {r.summary['rows']} rows and {frames} frame files "
              f"identical to the unbroken run's (1 thread)")


def _picin(*args: str | Path, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "picin_rs.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw)


def test_a_run_killed_mid_run_resumes_from_its_last_checkpoint_with_nothing_lost(tmp_path: Path) -> None:
    data = {**FLUME_2D, "simulation": {**FLUME_2D["simulation"], "t_end": 2.0},
            "output": {**FLUME_2D["output"], "checkpoint_interval": 0.25, "checkpoint_keep": 2}}
    scene = tmp_path / "flume.toml"
    scene.write_text(Scene.from_dict(data).to_toml(), encoding="utf-8")
    reference, killed = tmp_path / "unbroken", tmp_path / "killed"
    p = _picin("run", scene, "--out", reference, "--quiet", "--threads", "1")
    assert p.wait(timeout=300) == 0, p.stderr.read() if p.stderr else ""

    def rows_past_checkpoint() -> int:
        """Rows written after the newest checkpoint (-1 before the first)."""
        c = _checkpoints(killed)
        if not c or not (killed / "timeseries.csv").exists():
            return -1
        return len(_rows(killed)) - 1 - int(c[-1].stem.split("_")[1])

    p = _picin("run", scene, "--out", killed, "--quiet", "--threads", "1")
    deadline = time.monotonic() + 120
    # Killed once rows (and frames) past the checkpoint exist: the resumed run must drop them.
    while rows_past_checkpoint() < 2 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.005)
    assert p.poll() is None, "the run ended before it could be killed past a checkpoint"
    p.send_signal(signal.SIGKILL)
    p.wait()
    rows_at_kill = len(_rows(killed)) - 1
    kept = [c.name for c in _checkpoints(killed)]
    assert not (killed / "summary.json").exists() and rows_at_kill < len(_rows(reference)) - 1
    # A checkpoint write cut off half way leaves a partial temporary file (never the final
    # name); a damaged file under a checkpoint's name (a full disk) is passed over.
    newest = _checkpoints(killed)[-1]
    (newest.parent / (newest.name + ".tmp")).write_bytes(newest.read_bytes()[:1000])
    damaged = newest.parent / "checkpoint_999999.bin"
    damaged.write_bytes(newest.read_bytes()[:-10])

    q = _picin("run", "--resume", killed, "--quiet", "--threads", "2")
    out, err = q.communicate(timeout=300)
    assert q.returncode == 0, err
    assert "checkpoint_999999.bin" in err and "trying an older checkpoint" in err
    frames = assert_same_outputs(reference, killed)
    print(f"killed with {rows_at_kill} rows written and checkpoints {kept}; resumed from "
          f"{newest.name}: {len(_rows(killed)) - 1} rows and {frames} frame files identical")


def test_resume_refuses_a_folder_without_checkpoints_and_a_changed_scene(tmp_path: Path) -> None:
    data = {**DROP_3D, "simulation": {**DROP_3D["simulation"], "t_end": 0.2}}
    d = tmp_path / "run"
    run(Scene.from_dict({**data, "output": {"interval": 0.05}}), d)
    with pytest.raises(CheckpointError, match="no checkpoint to resume from"):
        resume(d)
    run(Scene.from_dict(data), d)
    text = (d / "scene.toml").read_text(encoding="utf-8")
    (d / "scene.toml").write_text(text.replace("density = 800.0", "density = 900.0"), encoding="utf-8")
    with pytest.raises(CheckpointError, match=r"the scene does not match the checkpoint's: body\.\[0\]\.density differs"):
        resume(d)
    p = _picin("run", "--resume", tmp_path / "nowhere")
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and err.strip() == f"picin: error: --resume {tmp_path / 'nowhere'}: no such run folder"


@pytest.mark.parametrize("value, message", [
    (0.0, "output.checkpoint_interval: must be > 0, got 0.0"),
    (-1.0, "output.checkpoint_interval: must be > 0, got -1.0"),
])
def test_a_bad_checkpoint_interval_is_refused_naming_the_key(value: float, message: str) -> None:
    from picin_rs import SceneError
    with pytest.raises(SceneError) as e:
        Scene.from_dict({**DROP_3D, "output": {"checkpoint_interval": value}})
    assert str(e.value) == message
