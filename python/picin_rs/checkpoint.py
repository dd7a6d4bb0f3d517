"""Checkpoints of a run, and what resuming from one needs on the Python side.

A scene with ``output.checkpoint_interval = T`` (s) writes the core's whole state into
``DIR/checkpoints/checkpoint_NNNNNN.bin`` at the first output row at or after each
multiple of T (not at ``t_end``, where the run is done), NNNNNN being the number of
rows of ``timeseries.csv`` (and frames) written by then. The newest
``output.checkpoint_keep`` (default 2) are kept. The core writes each one atomically
(temporary file, fsync, rename) and checks its header, length and hash when it reads
it, so a write cut off half way never leaves a damaged file under a checkpoint's name.

``picin run --resume DIR`` (:func:`picin_rs.run.resume`) continues from the newest
checkpoint that reads back whole: ``timeseries.csv`` is cut back to the rows written
when it was taken and the frames after them are removed, so the resumed run writes
every later row and frame exactly as the unbroken run would have.

Examples
--------
>>> from picin_rs.checkpoint import latest_checkpoint
>>> latest_checkpoint("runs/caisson").rows  # doctest: +SKIP
250
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import CheckpointError

__all__ = ["CHECKPOINT_DIR", "Checkpoint", "CheckpointSchedule", "latest_checkpoint",
           "write_checkpoint", "drop_later_checkpoints", "cut_timeseries"]

#: Folder of the checkpoints inside a run's output folder.
CHECKPOINT_DIR = "checkpoints"
_NAME = re.compile(r"checkpoint_(\d{6,})\.bin\Z")


@dataclass
class Checkpoint:
    """A checkpoint file that read back whole.

    Attributes
    ----------
    path : Path
        The file.
    rows : int
        Rows of ``timeseries.csv`` (and frames, with ``output.frames``) written when it
        was taken; the run resumes with the next one.
    meta : dict
        What the Python side stored with the state: ``rows``, ``wall_s`` (s of wall time
        the run had taken), ``phases`` (s per phase), ``next_checkpoint`` (s).
    """

    path: Path
    rows: int
    meta: dict[str, Any]


class CheckpointSchedule:
    """When to checkpoint: at the first output row at or after each multiple of
    ``interval`` (s), never at ``t_end``.

    Examples
    --------
    >>> s = CheckpointSchedule(0.25, 1.0)
    >>> [t for t in (0.1, 0.2, 0.3, 0.5, 0.6, 1.0) if s.due(t)]
    [0.3, 0.5]
    """

    def __init__(self, interval: float, t_end: float, next_due: float | None = None) -> None:
        self.interval, self.t_end = interval, t_end
        self.next_due = interval if next_due is None else next_due

    def due(self, t: float) -> bool:
        """True if a checkpoint is to be written at the row of time ``t`` (s); advances
        the schedule past ``t`` when it is."""
        # A row within round-off of a multiple counts as on it (0.1 + 0.2 is 0.30000000000000004).
        if t < self.next_due * (1 - 1e-9) or t >= self.t_end * (1 - 1e-12):
            return False
        self.next_due = (math.floor(t / self.interval * (1 + 1e-9)) + 1) * self.interval
        return True


def _numbered(out_dir: Path) -> list[tuple[int, Path]]:
    d = out_dir / CHECKPOINT_DIR
    if not d.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in d.iterdir() if (m := _NAME.match(p.name))]
    return sorted(found)


def write_checkpoint(sim: Any, out_dir: Path, rows: int, meta: dict[str, Any], keep: int) -> Path:
    """Write the core's state as the checkpoint after ``rows`` rows and drop all but the
    newest ``keep``.

    Parameters
    ----------
    sim : picin_rs._core.Simulation
        The simulation, at the time of the last row written.
    out_dir : Path
        The run's output folder.
    rows : int
        Rows (and frames) written so far, all of them already on disk.
    meta : dict
        Stored with the state as JSON (:attr:`Checkpoint.meta`).
    keep : int
        Newest checkpoints to keep, >= 1.

    Returns
    -------
    Path
        The checkpoint written.
    """
    d = out_dir / CHECKPOINT_DIR
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"checkpoint_{rows:06d}.bin"
    sim.save_checkpoint(str(path), json.dumps({**meta, "rows": rows}))
    for _, old in _numbered(out_dir)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def latest_checkpoint(out_dir: str | Path, *, log: Any = sys.stderr) -> Checkpoint:
    """The newest checkpoint of the run in ``out_dir`` that reads back whole.

    A damaged one (cut off by a full disk, say) is reported on ``log`` and passed over.

    Raises
    ------
    CheckpointError
        The folder holds no checkpoint, or none that reads back.
    """
    from .run import _core_module

    core = _core_module()
    out_dir = Path(out_dir)
    found = _numbered(out_dir)
    if not found:
        raise CheckpointError(f"{out_dir}: no checkpoint to resume from (a run writes them "
                              f"into {CHECKPOINT_DIR}/ with output.checkpoint_interval set)")
    problems = []
    for rows, path in reversed(found):
        try:
            _, _, meta_json = core.checkpoint_info(str(path))
            meta = json.loads(meta_json)
        except (CheckpointError, ValueError) as e:
            problems.append(f"{path.name}: {e}")
            if log is not None:
                print(f"picin: note: {path}: {e}; trying an older checkpoint", file=log)
            continue
        if meta.get("rows") != rows:
            problems.append(f"{path.name}: its name says {rows} rows, its contents {meta.get('rows')}")
            continue
        return Checkpoint(path, rows, meta)
    raise CheckpointError(f"{out_dir}: no checkpoint reads back whole ({'; '.join(problems)})")


def drop_later_checkpoints(out_dir: Path, rows: int) -> None:
    """Remove the checkpoints taken after ``rows`` rows (damaged ones passed over by
    :func:`latest_checkpoint`): the resumed run writes them again."""
    for n, path in _numbered(out_dir):
        if n > rows:
            path.unlink(missing_ok=True)


def cut_timeseries(path: Path, rows: int) -> tuple[list[str], list[list[float]]]:
    """Cut ``timeseries.csv`` back to its header and first ``rows`` rows (rewritten
    atomically, the kept lines byte for byte) and return its columns and those rows.

    Raises
    ------
    CheckpointError
        The file holds fewer rows than the checkpoint was taken after.
    """
    if not path.is_file():
        raise CheckpointError(f"{path}: missing; the checkpoint was taken after {rows} rows of it")
    lines = path.read_bytes().split(b"\n")
    # A row cut off by the kill has no newline: only whole lines count.
    whole = lines[:-1]
    if len(whole) < rows + 1:
        raise CheckpointError(f"{path}: {max(len(whole) - 1, 0)} rows, but the checkpoint was "
                              f"taken after {rows}")
    kept = whole[:rows + 1]
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(b"\n".join(kept) + b"\n")
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)
    columns = kept[0].decode("utf-8").split(",")
    return columns, [[float(v) for v in line.decode("utf-8").split(",")] for line in kept[1:]]
