"""The run driver: step a scene from output time to output time and record it."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, TextIO

import numpy as np

from .checkpoint import (
    Checkpoint,
    CheckpointSchedule,
    cut_timeseries,
    drop_later_checkpoints,
    latest_checkpoint,
    write_checkpoint,
)
from .errors import CheckpointError, PicinError, UnstableError
from .outputs import (
    FRAME_FIELDS,
    SCENE_FILE,
    SUMMARY_FILE,
    TIMESERIES_FILE,
    RunResult,
    TimeseriesWriter,
    describe_columns,
    write_summary,
)
from .scene import Scene, load_scene

__all__ = ["run", "resume", "output_times"]

#: Columns every timeseries.csv starts with.
BASE_COLUMNS = ("t", "dt", "step", "wall_s")


def output_times(t_end: float, interval: float) -> list[float]:
    """Times of the rows of ``timeseries.csv``, s.

    ``k * interval`` from 0, and ``t_end`` exactly as the last one even when it is not
    a multiple of ``interval`` (a remainder below 1e-9 interval is merged into it).

    Examples
    --------
    >>> output_times(0.25, 0.1)
    [0.0, 0.1, 0.2, 0.25]
    """
    n = math.floor(t_end / interval + 1e-9)
    # 12 significant digits: 3 * 0.1 is written 0.3, not 0.30000000000000004.
    times = [float(f"{k * interval:.12g}") for k in range(n + 1)]
    if t_end - times[-1] <= 1e-9 * interval:
        times[-1] = t_end if n > 0 else 0.0
    if times[-1] < t_end:
        times.append(t_end)
    return times


#: Seconds of wall time between the plain progress lines written when stderr is not
#: a terminal (a log file under nohup or SLURM); ``$PICIN_PROGRESS_INTERVAL`` overrides.
PROGRESS_INTERVAL_S = 15.0


def _progress_interval() -> float:
    text = os.environ.get("PICIN_PROGRESS_INTERVAL")
    if not text:
        return PROGRESS_INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value >= 0):
        raise PicinError(f"PICIN_PROGRESS_INTERVAL: must be a number of seconds >= 0, got {text!r}")
    return value


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class _Progress:
    """Progress of a run, measured in simulated time, sampled at each output row.

    On a terminal, a tqdm bar (simulated seconds done, their rate per wall second,
    the ETA); elsewhere (a pipe, nohup, a batch job's log) a plain line at most every
    ``interval`` wall seconds, which a log keeps readable where a redrawn bar would not.
    """

    def __init__(self, t_end: float, stream: TextIO, *, interval: float | None = None) -> None:
        self.t_end, self.stream, self.done = t_end, stream, 0.0
        self.interval = _progress_interval() if interval is None else interval
        self.last_line = 0.0
        self.bar: Any = None
        if stream.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=t_end, file=stream, unit="s", unit_scale=False, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}, "
                                       "{rate_fmt}{postfix}]")

    def update(self, t: float, steps: int, wall: float, force: bool = False) -> None:
        """Record that the run reached simulated time ``t`` (s) after ``steps`` steps and
        ``wall`` s; ``force`` writes a plain line regardless of the interval."""
        if self.bar is not None:
            self.bar.set_postfix_str(f"step {steps}", refresh=False)
            self.bar.update(min(t, self.t_end) - self.done)
            self.done = min(t, self.t_end)
            return
        if not force and wall - self.last_line < self.interval:
            return
        self.last_line = wall
        rate = t / wall if wall > 0 else float("nan")
        eta = (self.t_end - t) / rate if rate > 0 else float("nan")
        self.stream.write(f"picin: t = {t:.4g} / {self.t_end:.4g} s ({100 * min(t / self.t_end, 1.0):.0f}%), "
                          f"{steps} steps, {rate:.3g} simulated s per wall s, elapsed {_duration(wall)}, "
                          f"ETA {_duration(eta)}\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar (a plain log needs nothing more: the run's summary line follows)."""
        if self.bar is not None:
            self.bar.close()


def _core_module() -> Any:
    try:
        from . import _core
    except ImportError as e:
        raise PicinError(f"the compiled core picin_rs._core is not available ({e}); "
                         "build it with `maturin develop --release` or `pip install .`") from None
    return _core


def run(scene: Scene | str | Path, out: str | Path | None = None, *, threads: int = 0,
        progress: bool = False) -> RunResult:
    """Run a scene to ``simulation.t_end``, recording one row per ``output.interval``.

    Parameters
    ----------
    scene : Scene, str or Path
        A validated scene, or the path of a scene file.
    out : str, Path or None
        Folder to write ``scene.toml``, ``timeseries.csv`` and ``summary.json`` into
        (created; the three files are overwritten), with ``output.frames`` the
        ``frames/`` folder of :mod:`picin_rs.frames`, and with
        ``output.checkpoint_interval`` the ``checkpoints/`` of :mod:`picin_rs.checkpoint`
        (an earlier run's checkpoints there are removed). None keeps the run in memory
        (and writes no frames or checkpoints).
    threads : int
        Worker threads of the core; 0 uses every core.
    progress : bool
        Report progress on stderr: a bar with rate and ETA on a terminal, else a plain
        line every ``$PICIN_PROGRESS_INTERVAL`` (default 15) wall seconds. Updated at
        each output row, so a long ``output.interval`` updates it seldom.

    Returns
    -------
    RunResult
        Columns ``t`` (s), ``dt`` (s), ``step``, ``wall_s`` (s), then the core's
        diagnostics; rows at ``t = k * interval`` and at ``t_end``.

    Raises
    ------
    SceneError
        Before anything is created or written.
    UnstableError
        The run blew up; ``summary.json`` holds the message as ``status``, the rows
        written so far stay, and the exception carries the partial ``RunResult`` as
        its ``result`` attribute. Other errors are handled the same way. A row with a
        non-finite value is never written: it stops the run instead. If the initial
        (hydrostatic) solve fails, ``scene.toml`` and ``summary.json`` are still written.

    Examples
    --------
    >>> r = run(load_scene("cases/dam_break_2d.toml"), "runs/dam_break_2d")  # doctest: +SKIP
    >>> r.summary["steps"]  # doctest: +SKIP
    """
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    _check_threads(threads)
    out_dir = None if out is None else Path(out)
    if out_dir is not None and out_dir.exists() and not out_dir.is_dir():
        raise PicinError(f"{out_dir}: exists and is not a directory")
    return _run(scene, out_dir, threads, progress, None)


def resume(out: str | Path, *, threads: int = 0, progress: bool = False) -> RunResult:
    """Continue the run in ``out`` from its newest checkpoint (``output.checkpoint_interval``).

    The scene is the one the run wrote (``out/scene.toml``). Rows of ``timeseries.csv``
    and frames written after the checkpoint are dropped and written again, so the
    outputs end as the unbroken run's would (every row and frame; the ``wall_s``
    column and the summary's wall times are the two runs' own).

    Parameters
    ----------
    out : str or Path
        The folder of a run made with ``output.checkpoint_interval``.
    threads, progress
        As for :func:`run`.

    Returns
    -------
    RunResult
        The whole run, its rows from t = 0.

    Raises
    ------
    CheckpointError
        No checkpoint that reads back whole, one written for another scene, or outputs
        shorter than the checkpoint.

    Examples
    --------
    >>> r = resume("runs/caisson")  # doctest: +SKIP
    """
    out_dir = Path(out)
    if not out_dir.is_dir():
        raise PicinError(f"{out_dir}: no such run folder")
    _check_threads(threads)
    if not (out_dir / SCENE_FILE).is_file():
        raise CheckpointError(f"{out_dir}: no {SCENE_FILE}, so not a run folder to resume")
    scene = load_scene(out_dir / SCENE_FILE)
    return _run(scene, out_dir, threads, progress, latest_checkpoint(out_dir))


def _check_threads(threads: int) -> None:
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
        raise PicinError(f"threads: must be an integer >= 0, got {threads!r}")


def _run(scene: Scene, out_dir: Path | None, threads: int, progress: bool,
         restart: Checkpoint | None) -> RunResult:
    """Run from t = 0, or from the checkpoint ``restart`` in ``out_dir``."""
    core = _core_module()
    sim_cfg = scene.data["simulation"]
    times = output_times(sim_cfg["t_end"], scene.data["output"]["interval"])

    start = time.perf_counter()
    try:
        if restart is None:
            sim = core.Simulation(scene.to_json(), threads)  # the core's own scene checks run here
        else:
            sim, _ = core.Simulation.restore(scene.to_json(), str(restart.path), threads)
    except UnstableError as e:
        if restart is not None:  # the folder holds the run's outputs: leave them
            raise
        # The initial (hydrostatic) solve failed: nothing ran, but the folder says why.
        unstarted = SimpleNamespace(time=0.0, steps=0, num_particles=None, num_cells=None,
                                    phases=dict)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / SCENE_FILE).write_text(scene.to_toml(), encoding="utf-8")
            (out_dir / TIMESERIES_FILE).unlink(missing_ok=True)  # of an earlier run
        e.result = _finish(scene, unstarted, core, out_dir, [], [], None, None, start,  # type: ignore[attr-defined]
                           0.0, str(e))
        raise
    t_output = 0.0  # seconds Python spends on rows and files, beyond the core's own phases
    columns: list[str] = []
    rows: list[list[float]] = []
    writer: TimeseriesWriter | None = None
    bar = _Progress(sim_cfg["t_end"], sys.stderr) if progress else None
    status = "ok"
    frames = None
    t_frames = 0.0  # wall seconds the run spent on frames (their own phase, `frames`)
    out_cfg = scene.data["output"]
    schedule = None
    if out_dir is not None and out_cfg.get("checkpoint_interval") is not None:
        schedule = CheckpointSchedule(out_cfg["checkpoint_interval"], sim_cfg["t_end"],
                                      None if restart is None else restart.meta["next_checkpoint"])
    phases_before: dict[str, float] = {}  # the core's phases before the checkpoint resumed from
    if restart is not None:
        start -= restart.meta["wall_s"]
        t_output, t_frames = restart.meta["t_output"], restart.meta["t_frames"]
        phases_before = restart.meta["phases"]
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        if restart is None:
            (out_dir / SCENE_FILE).write_text(scene.to_toml(), encoding="utf-8")
            for stale in (TIMESERIES_FILE, SUMMARY_FILE):  # of an earlier run in the same folder
                (out_dir / stale).unlink(missing_ok=True)
            drop_later_checkpoints(out_dir, -1)
        else:
            columns, rows = cut_timeseries(out_dir / TIMESERIES_FILE, restart.rows)
            (out_dir / SUMMARY_FILE).unlink(missing_ok=True)
            writer = TimeseriesWriter(out_dir / TIMESERIES_FILE, columns, append=True)
            drop_later_checkpoints(out_dir, restart.rows)
        if out_cfg["frames"]:
            from .frames import FrameWriter
            frames = FrameWriter(out_dir, scene, sim,
                                 resume_after=None if restart is None else restart.rows)
    try:
        for t in times[len(rows):]:
            if t > 0.0:
                sim.advance_to(t)
            t0 = time.perf_counter()
            diag = sim.diagnostics()
            t_diag = time.perf_counter() - t0  # the core times this itself (its own phases)
            names = [name for name, _ in diag]
            if not columns:
                columns = [*BASE_COLUMNS, *names]
                if out_dir is not None:
                    writer = TimeseriesWriter(out_dir / TIMESERIES_FILE, columns)
            elif names != columns[len(BASE_COLUMNS):]:
                raise PicinError(f"the core's diagnostics changed from {columns[4:]} to {names}")
            # A scene without water has no front: its fluid.x_max is NaN by design.
            bad = [name for name, v in diag if not math.isfinite(v)
                   and not (name == "fluid.x_max" and sim.num_particles == 0)]
            if bad:  # the core's own checks missed it: stop before a NaN reaches a file
                raise UnstableError(f"unstable at t = {sim.time:.6f} s (step {sim.steps}): "
                                    f"{', '.join(bad)} not finite; reduce simulation.cfl "
                                    "or simulation.dx")
            row = [sim.time, sim.last_dt, sim.steps, t0 - start, *(v for _, v in diag)]
            rows.append(row)
            if writer is not None:
                writer.write(row)
            if frames is not None:
                t1 = time.perf_counter()
                frames.write(sim, sim.time, dict(diag))
                t_frames += time.perf_counter() - t1
            if schedule is not None and out_dir is not None and schedule.due(sim.time):
                if frames is not None:
                    frames.flush()  # every row and frame before it is on disk
                if writer is not None:
                    writer.sync()
                meta = {"wall_s": time.perf_counter() - start, "next_checkpoint": schedule.next_due,
                        "t_output": t_output, "t_frames": t_frames,
                        "phases": _add(phases_before, dict(sim.phases()))}
                write_checkpoint(sim, out_dir, len(rows), meta, out_cfg["checkpoint_keep"])
            if bar is not None:
                bar.update(sim.time, sim.steps, t0 - start)
            t_output += time.perf_counter() - t0 - t_diag
        if frames is not None:
            t1 = time.perf_counter()
            frames.close()  # the last frames are written in the background
            t_frames += time.perf_counter() - t1
            t_output += time.perf_counter() - t1
    except BaseException as e:
        if frames is not None:
            frames.close_quietly()
        status = str(e) or type(e).__name__
        if isinstance(e, KeyboardInterrupt):
            status = "interrupted"
        result = _finish(scene, sim, core, out_dir, columns, rows, writer, bar, start,
                         t_output, status, t_frames, phases_before)
        if isinstance(e, Exception):
            e.result = result  # type: ignore[attr-defined]
        raise
    return _finish(scene, sim, core, out_dir, columns, rows, writer, bar, start, t_output, status,
                   t_frames, phases_before)


def _finish(scene: Scene, sim: Any, core: Any, out_dir: Path | None, columns: list[str],
            rows: list[list[float]], writer: TimeseriesWriter | None, bar: _Progress | None,
            start: float, t_output: float, status: str, t_frames: float = 0.0,
            phases_before: dict[str, float] | None = None) -> RunResult:
    """Close the files and write summary.json; also on failure, so nothing written is lost."""
    if bar is not None:
        bar.close()
    if writer is not None:
        writer.close()
    table = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    timeseries = {c: table[:, i] for i, c in enumerate(columns)}
    if "step" in timeseries:
        timeseries["step"] = timeseries["step"].astype(np.int64)
    s = scene.data["simulation"]
    summary: dict[str, Any] = {
        "status": status,
        "version": getattr(core, "__version__", "unknown"),
        "dimension": s["dimension"],
        "dx": s["dx"],
        "t_end": s["t_end"],
        "t_reached": sim.time,
        "steps": sim.steps,
        "rows": len(rows),
        "wall_s": time.perf_counter() - start,
        "particles": sim.num_particles,
        "cells": sim.num_cells,
        # dict or (name, s) pairs; `output` includes `frames`, present only with frames
        "phases": {**_add(phases_before or {}, dict(sim.phases())), "output": t_output,
                   **({"frames": t_frames} if t_frames else {})},
        # What each column of timeseries.csv (and each field of the frames) is, and its unit.
        "columns": describe_columns(columns, scene),
    }
    if scene.data["output"]["frames"]:
        summary["frame_fields"] = FRAME_FIELDS
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_summary(out_dir / SUMMARY_FILE, summary)
    return RunResult(timeseries, summary, out_dir, scene)


def _add(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    """Phase times of a run resumed from a checkpoint: before it (a) and since (b)."""
    return {**a, **{k: a.get(k, 0.0) + v for k, v in b.items()}}
