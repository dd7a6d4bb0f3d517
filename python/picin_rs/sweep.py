"""Parameter sweeps (``picin sweep``): one scene, many sets of overrides, on Dask.

A sweep runs a scene once per *case*, a set of ``--set``-style overrides: the product
of ``vary`` lists, or the rows of a table. Each case gets its own folder under
``out/cases/`` named after its overrides, and ``out/sweep.csv`` gets a row per case
(its overrides, ``status`` ``done`` or ``failed``, the one-line ``error``, and the
chosen metrics); ``out/sweep.png`` draws the metrics. A case whose folder already holds
a finished run of the same resolved scene is read back, not run again.

Metrics (``metrics=[...]``, ``picin sweep --metric NAME``):

- an entry of ``summary.json``: ``steps``, ``wall_s``, ``t_reached``, ``particles``,
  ``cells``; a dotted path reaches into tables (``phases.pressure``);
- a reduction of a column of ``timeseries.csv``, ``REDUCTION:COLUMN``, REDUCTION one of
  ``max``, ``min``, ``mean``, ``first``, ``last``, ``range`` (max - min), ``std``,
  ``argmax``/``argmin`` (the time ``t`` of the extreme), e.g. ``max:fluid.x_max`` or
  ``last:box.z``. NaN values (a dry scene's ``fluid.x_max``) are left out.

Examples
--------
>>> df = sweep("cases/dam_break_2d.toml", "runs/sweep",
...            vary={"simulation.transfer": ["flip", "apic"], "simulation.dx": [0.02, 0.01]},
...            metrics=["max:fluid.x_max", "wall_s"], workers=2)  # doctest: +SKIP
>>> df[["simulation.transfer", "simulation.dx", "status", "max:fluid.x_max"]]  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .errors import PicinError
from .executor import ClientLike, finished_run, map_jobs, open_client, threads_for_run, usable_cores
from .outputs import SUMMARY_FILE, read_run
from .run import run
from .scene import Scene, _parse_value, _toml_value, load_scene

__all__ = ["sweep", "Case", "product_cases", "read_cases", "parse_vary", "metric_value", "check_metric",
           "REDUCTIONS", "SWEEP_CSV", "SWEEP_PLOT", "CASES_DIR"]

SWEEP_CSV = "sweep.csv"
SWEEP_PLOT = "sweep.png"
CASES_DIR = "cases"

#: Reductions of a timeseries column a metric may name (``REDUCTION:COLUMN``).
REDUCTIONS = ("max", "min", "mean", "first", "last", "range", "std", "argmax", "argmin")


@dataclass(frozen=True)
class Case:
    """One run of a sweep: its overrides (dotted key -> value, in the sweep's key order)."""

    overrides: tuple[tuple[str, Any], ...]

    @property
    def name(self) -> str:
        """The case's folder name: ``key=value`` pairs joined by ``__``, stable for the
        same overrides. Characters a file name should not hold become ``_`` (and a short
        hash of the exact overrides is appended, so that two cases never share a name);
        so does a name over 120 characters."""
        if not self.overrides:
            return "base"
        # A string as it is (transfer=apic), anything else as TOML.
        text = "__".join(f"{k}={v if isinstance(v, str) else _toml_value(v)}" for k, v in self.overrides)
        safe = re.sub(r"[^A-Za-z0-9._=+\-]", "_", text)
        if safe != text or len(safe) > 120:
            digest = hashlib.sha1(text.encode("utf-8")).hexdigest()[:10]
            safe = f"{safe[:100]}-{digest}"
        return safe


def _split_top_level(text: str) -> list[str]:
    """Split at commas outside brackets, braces and quotes (``[1, 2],[3, 4]`` is two values)."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts]


def parse_vary(items: Sequence[str]) -> dict[str, list[Any]]:
    """``["simulation.dx=0.02,0.01", "simulation.transfer=flip,apic"]`` -> key: values.

    Values are TOML, as ``--set`` takes them (a bare word is a string); commas inside
    ``[...]`` do not split.

    Raises
    ------
    PicinError
        ``--vary ITEM: ...`` for a missing ``=``, an empty value or a repeated key.
    """
    vary: dict[str, list[Any]] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise PicinError(f"--vary {item}: expected KEY=V1,V2,...")
        if key in vary:
            raise PicinError(f"--vary {key}: given twice")
        values = _split_top_level(text)
        if any(v == "" for v in values):
            raise PicinError(f"--vary {item}: an empty value")
        try:
            vary[key] = [_parse_value(key, v) for v in values]
        except PicinError as e:  # its message names --set; this came from --vary
            raise PicinError(f"--vary {key}: {str(e).split(': ', 1)[-1]}") from None
    return vary


def product_cases(vary: Mapping[str, Sequence[Any]]) -> list[Case]:
    """Every combination of the values (the last key varying fastest)."""
    keys = list(vary)
    for k in keys:
        if isinstance(vary[k], (str, bytes)) or not isinstance(vary[k], Sequence) or not vary[k]:
            raise PicinError(f"vary {k}: must be a non-empty list of values")
    return [Case(tuple(zip(keys, combo))) for combo in itertools.product(*(vary[k] for k in keys))]


def read_cases(path: str | Path) -> list[Case]:
    """The cases of a CSV table: a header of dotted keys, one row per case, each cell a
    TOML value as ``--set`` takes it (an empty cell leaves that key as the scene has it).

    Raises
    ------
    PicinError
        ``--cases FILE: ...`` when the file cannot be read, has no rows, or a row has
        the wrong number of cells.
    """
    p = Path(path)
    try:
        with open(p, encoding="utf-8", newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except OSError as e:
        raise PicinError(f"--cases {p}: cannot read: {e.strerror or e}") from None
    if len(rows) < 2:
        raise PicinError(f"--cases {p}: needs a header of keys and at least one row")
    header = [h.strip() for h in rows[0]]
    if any(not h for h in header) or len(set(header)) != len(header):
        raise PicinError(f"--cases {p}: the header must name each key once, got {','.join(header)}")
    cases = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise PicinError(f"--cases {p}: row {line} has {len(row)} cells, the header {len(header)}")
        try:
            cases.append(Case(tuple((k, _parse_value(k, v.strip())) for k, v in zip(header, row) if v.strip())))
        except PicinError as e:
            raise PicinError(f"--cases {p}: row {line}: {str(e).removeprefix('--set ')}") from None
    return cases


# ----------------------------------------------------------------------------- metrics

def check_metric(name: str) -> None:
    """Raise PicinError naming ``--metric NAME`` if it is neither form of a metric."""
    if ":" in name:
        red, _, col = name.partition(":")
        if red not in REDUCTIONS or not col:
            raise PicinError(f"--metric {name}: expected REDUCTION:COLUMN with REDUCTION one of "
                             f"{', '.join(REDUCTIONS)}, or a summary.json entry (e.g. wall_s)")
    elif not name or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", name):
        raise PicinError(f"--metric {name!r}: not a summary.json entry or REDUCTION:COLUMN")


def metric_value(name: str, summary: Mapping[str, Any], timeseries: Mapping[str, np.ndarray]) -> float:
    """The metric ``name`` (see the module's docstring) of one run.

    Raises
    ------
    KeyError
        The run has no such summary entry or column (the message says which).
    """
    if ":" in name:
        red, _, col = name.partition(":")
        if col not in timeseries:
            raise KeyError(f"no column {col!r} in timeseries.csv")
        y = np.asarray(timeseries[col], dtype=float)
        t = np.asarray(timeseries["t"], dtype=float)
        ok = np.isfinite(y)
        if not ok.any():
            return math.nan
        y, t = y[ok], t[ok]
        if red == "argmax":
            return float(t[int(np.argmax(y))])
        if red == "argmin":
            return float(t[int(np.argmin(y))])
        fn = {"max": np.max, "min": np.min, "mean": np.mean, "std": np.std,
              "first": lambda a: a[0], "last": lambda a: a[-1], "range": np.ptp}[red]
        return float(fn(y))
    node: Any = summary
    for part in name.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise KeyError(f"no entry {name!r} in summary.json")
        node = node[part]
    if node is None:
        return math.nan
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise KeyError(f"summary.json entry {name!r} is not a number")
    return float(node)


# ----------------------------------------------------------------------------- running

def _run_case(scene: Scene, out: str, threads: int) -> tuple[str, str]:
    """Run one case on a worker; never raises for the run's own failure:
    ``("done", "")`` or ``("failed", the one-line error)``."""
    try:
        run(scene, out, threads=threads_for_run(threads))
    except Exception as e:  # every failure of one case is that case's, recorded
        return "failed", _one_line(e)
    return "done", ""


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text


def _log(stream: TextIO | None, text: str) -> None:
    if stream is not None:
        print(text, file=stream, flush=True)


def sweep(
    scene: Scene | str | Path,
    out: str | Path,
    *,
    vary: Mapping[str, Sequence[Any]] | None = None,
    cases: str | Path | Sequence[Case] | Sequence[Mapping[str, Any]] | None = None,
    metrics: Sequence[str] = (),
    client: ClientLike = None,
    workers: int | None = None,
    threads: int = 0,
    log: TextIO | None = None,
    plot: bool = True,
) -> Any:
    """Run a scene once per case, on Dask, and tabulate the cases.

    Parameters
    ----------
    scene : Scene, str or Path
        The base scene (or its file).
    out : str or Path
        Folder (created): ``cases/NAME/`` per case (a run's folder), ``sweep.csv``,
        ``sweep.png``.
    vary : mapping of str to list, optional
        Dotted key -> values; the cases are every combination (``--vary``).
    cases : CSV path, sequence of Case or of mappings, optional
        The cases as a table instead (``--cases``); each mapping is one case's overrides.
    metrics : sequence of str
        Metrics per case (the module's docstring: a summary.json entry or
        ``REDUCTION:COLUMN``), as columns of the table.
    client : distributed.Client, str or None
        An existing client, or a scheduler's address; None starts a LocalCluster.
    workers : int, optional
        Worker processes of that LocalCluster; default as many as there are cases to
        run, at most the cores (each runs one case at a time, its share of the cores
        as core threads).
    threads : int
        Core threads per run; 0: the worker's share of its machine's cores.
    log : text stream, optional
        One line per case as it finishes (e.g. ``sys.stderr``); None: silent.
    plot : bool
        Write ``sweep.png``.

    Returns
    -------
    pandas.DataFrame
        One row per case, in case order: ``case`` (the folder name), one column per
        varied key (the value), ``status`` (``done`` / ``failed``), ``error`` (the
        one-line message of a failed case, else empty), ``reused`` (True where a
        finished run was read back), ``steps``, ``t_reached`` (s), ``wall_s`` (s),
        then each metric. Also written to ``out/sweep.csv``.

    Raises
    ------
    PicinError
        No cases, both or neither of ``vary`` and ``cases``, a bad metric, or a bad
        base scene: before anything runs. A case's own failure is never raised: it is
        its row's ``status``.
    """
    import pandas as pd

    if (vary is None) == (cases is None):
        raise PicinError("give the cases either as vary (--vary) or as a table (--cases), not both")
    todo = product_cases(vary) if vary is not None else _cases_from(cases)
    if not todo:
        raise PicinError("the sweep has no cases")
    for m in metrics:
        check_metric(m)
    names = [c.name for c in todo]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise PicinError(f"two cases have the same overrides ({dup})")
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for c in todo for k, _ in c.overrides))

    status: dict[int, tuple[str, str]] = {}
    reused: set[int] = set()
    to_run: list[tuple[int, Scene, Path]] = []
    for i, case in enumerate(todo):
        folder = out / CASES_DIR / case.name
        try:
            resolved = scene.with_overrides(dict(case.overrides))
        except PicinError as e:  # a bad override fails its case only
            status[i] = ("failed", _one_line(e))
            _log(log, f"picin sweep: {case.name}: failed: {status[i][1]}")
            continue
        if finished_run(folder, resolved) is not None:
            status[i] = ("done", "")
            reused.add(i)
            _log(log, f"picin sweep: {case.name}: done before, skipped")
        else:
            to_run.append((i, resolved, folder))

    start = time.perf_counter()

    def done(k: int, result: tuple[str, str]) -> None:
        i = to_run[k][0]
        status[i] = result
        _log(log, f"picin sweep: {todo[i].name}: {result[0]}" + (f": {result[1]}" if result[1] else ""))

    def lost(k: int, e: BaseException) -> tuple[str, str]:
        return "failed", f"the cluster could not run it ({type(e).__name__}: {_one_line(e)})"

    if to_run:
        n_workers = workers if workers is not None else min(len(to_run), usable_cores())
        with open_client(client, workers=None if client is not None else n_workers) as c:
            map_jobs(_run_case, [(s, str(f), threads) for _, s, f in to_run], client=c,
                     names=[todo[i].name for i, _, _ in to_run], on_done=done, on_lost=lost)
    _log(log, f"picin sweep: {len(to_run)} case(s) run in {time.perf_counter() - start:.1f} s, "
              f"{len(reused)} done before")

    rows = []
    warned: set[str] = set()
    for i, case in enumerate(todo):
        st, err = status[i]
        row: dict[str, Any] = {"case": case.name}
        given = dict(case.overrides)
        for k in keys:
            v = given.get(k)
            row[k] = v if v is None or isinstance(v, (int, float, str, bool)) else _toml_value(v)
        row.update(status=st, error=err, reused=i in reused)
        summary: dict[str, Any] = {}
        timeseries: dict[str, np.ndarray] = {}
        folder = out / CASES_DIR / case.name
        if (folder / SUMMARY_FILE).is_file():
            r = read_run(folder)
            summary, timeseries = r.summary, r.timeseries
        for name in ("steps", "t_reached", "wall_s"):
            row[name] = summary.get(name, math.nan) if st == "done" else math.nan
        for m in metrics:
            value = math.nan
            if st == "done":
                try:
                    value = metric_value(m, summary, timeseries)
                except KeyError as e:
                    if m not in warned:
                        warned.add(m)
                        _log(log, f"picin sweep: --metric {m}: {e.args[0]} of case {case.name}; left empty")
            row[m] = value
        rows.append(row)
    df = pd.DataFrame(rows)
    df["steps"] = df["steps"].astype("Int64")  # empty for a failed case, not 20.0
    df.to_csv(out / SWEEP_CSV, index=False)
    if plot:
        _plot(df, keys, list(metrics) or ["wall_s"], out / SWEEP_PLOT)
    return df


def _cases_from(cases: str | Path | Sequence[Case] | Sequence[Mapping[str, Any]] | None) -> list[Case]:
    if isinstance(cases, (str, Path)):
        return read_cases(cases)
    out = []
    for c in cases or []:
        out.append(c if isinstance(c, Case) else Case(tuple(dict(c).items())))
    return out


def _plot(df: Any, keys: Sequence[str], metrics: Sequence[str], path: Path) -> None:
    """One panel per metric against the first varied key (numeric: its values; else the
    cases in order), one line per combination of the other keys."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x_key = keys[0] if keys else None
    others = list(keys[1:])
    numeric = x_key is not None and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                        for v in df[x_key] if v is not None)
    fig, axes = plt.subplots(len(metrics), 1, figsize=(6.4, 2.6 * len(metrics) + 0.6), squeeze=False)
    groups = df.groupby(others, dropna=False, sort=False) if others else [((), df)]
    for ax, m in zip(axes[:, 0], metrics):
        for label, g in groups:
            if numeric:
                x = g[x_key].astype(float).to_numpy()
            else:
                x = np.arange(len(df))[g.index.to_numpy()]
            order = np.argsort(x, kind="stable")
            lab = ", ".join(f"{k}={v}" for k, v in zip(others, label if isinstance(label, tuple) else (label,)))
            ax.plot(x[order], g[m].astype(float).to_numpy()[order], "o-", label=lab or None)
        failed = df[df["status"] != "done"]
        for i in failed.index:
            xv = float(df[x_key][i]) if numeric and df[x_key][i] is not None else float(i)
            ax.axvline(xv, color="0.8", lw=0.8, ls=":")
        ax.set_ylabel(m)
        if others:
            ax.legend(fontsize="small")
        if not numeric:
            ax.set_xticks(np.arange(len(df)), df["case"], rotation=30, ha="right", fontsize="x-small")
    axes[-1, 0].set_xlabel(x_key if numeric else "case")
    fig.suptitle(f"picin sweep: {len(df)} cases ({int((df['status'] == 'done').sum())} done; "
                 "dotted: failed)", fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
