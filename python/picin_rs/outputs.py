"""What a run writes into its output folder, and reading it back.

``DIR/scene.toml`` (the resolved scene), ``DIR/timeseries.csv`` (one header line,
one row per output time) and ``DIR/summary.json``; see the README's "What a run writes".
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from .scene import Scene, load_scene

__all__ = ["RunResult", "read_run", "SCENE_FILE", "TIMESERIES_FILE", "SUMMARY_FILE"]

SCENE_FILE = "scene.toml"
TIMESERIES_FILE = "timeseries.csv"
SUMMARY_FILE = "summary.json"


@dataclass
class RunResult:
    """The outcome of a run, in memory or read back from its folder.

    Attributes
    ----------
    timeseries : dict of str to ndarray
        One array per column of ``timeseries.csv``, in column order: ``t`` (s),
        ``dt`` (s), ``step``, ``wall_s`` (s), ``fluid.volume`` (m^2 in 2D, m^3 in 3D),
        ``fluid.kinetic_energy`` (J, per m in 2D), ``fluid.x_max`` (m), ``G.surface``
        (m) per gauge, ``R.p`` (Pa) per probe.
    summary : dict
        The contents of ``summary.json`` (``steps``, ``wall_s``, ``status``, ``phases``, ...).
    out : Path or None
        The output folder, or None for a run kept in memory.
    scene : Scene or None
        The resolved scene that ran.
    """

    timeseries: dict[str, np.ndarray]
    summary: dict[str, Any]
    out: Path | None = None
    scene: Scene | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        """True if the run reached ``t_end``."""
        return self.summary.get("status") == "ok"


def _cell(v: float) -> str:
    return str(v) if isinstance(v, int) else repr(float(v))


class TimeseriesWriter:
    """Writes ``timeseries.csv`` a row at a time, flushed so a crash keeps every row."""

    def __init__(self, path: Path, columns: Sequence[str], append: bool = False) -> None:
        self.columns = list(columns)
        # append: a resumed run goes on after the header and rows already there.
        self._f: IO[str] = open(path, "a" if append else "w", encoding="utf-8", newline="")
        if not append:
            self._f.write(",".join(self.columns) + "\n")
            self._f.flush()

    def write(self, row: Sequence[float | int]) -> None:
        """Append one row (values in column order)."""
        self._f.write(",".join(_cell(v) for v in row) + "\n")
        self._f.flush()

    def sync(self) -> None:
        """Make the rows written so far last (before a checkpoint that counts them)."""
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        """Close the file."""
        self._f.close()


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` (non-finite floats become null, as strict JSON needs)."""

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        return v

    path.write_text(json.dumps(clean(summary), indent=2) + "\n", encoding="utf-8")


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``timeseries.csv`` into one float array per column (``step`` as int64)."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], [r for r in rows[1:] if r]
    data = np.array(body, dtype=float).reshape(len(body), len(header))
    cols = {name: data[:, i] for i, name in enumerate(header)}
    if "step" in cols:
        cols["step"] = cols["step"].astype(np.int64)
    return cols


def read_run(out: str | Path) -> RunResult:
    """Read a run's folder back.

    Parameters
    ----------
    out : str or Path
        The folder given to ``picin run --out``.

    Returns
    -------
    RunResult
        ``scene`` is None if ``scene.toml`` is absent; ``summary`` is empty if the run
        never wrote one.

    Examples
    --------
    >>> r = read_run("runs/dam_break")  # doctest: +SKIP
    >>> r.timeseries["fluid.x_max"][-1]  # doctest: +SKIP
    """
    out = Path(out)
    if not out.is_dir():
        raise FileNotFoundError(f"{out}: no such run folder")
    ts_path, sum_path, scene_path = out / TIMESERIES_FILE, out / SUMMARY_FILE, out / SCENE_FILE
    timeseries = read_timeseries(ts_path) if ts_path.exists() else {}
    summary = json.loads(sum_path.read_text(encoding="utf-8")) if sum_path.exists() else {}
    scene = load_scene(scene_path) if scene_path.exists() else None
    return RunResult(timeseries, summary, out, scene)
