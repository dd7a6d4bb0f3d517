"""Convergence studies: run a scene at several cell sizes and measure its error.

A study runs one scene at each ``dx`` (the ``simulation.dx`` override), reduces each
run to one number with a ``measure`` (a front position, a period, a draft, ...), and
holds each number against a reference the discretisation should converge to:

- an analytic value (``reference=...``): the error is ``|q - q_ref|`` (or relative
  to ``|q_ref|``), and the observed order is the least-squares slope of
  ``log error`` against ``log dx`` over the three finest runs (as Richardson's: the
  coarse ones are often outside the asymptotic range);
- none: the Richardson extrapolate ``q*`` of the three finest runs, with the order
  ``p`` they show (Roache 1998; Celik et al. 2008 for unequal ratios). For a
  constant ratio ``r = dx1/dx2 = dx2/dx3``,
  ``p = log((q1 - q2) / (q2 - q3)) / log r`` and ``q* = q3 + (q3 - q2) / (r^p - 1)``.
  Where the three do not converge monotonically there is no order to report, and
  none is made up: the study says so and has no extrapolate.

Examples
--------
>>> from picin_rs import load_scene
>>> from picin_rs.convergence import convergence_study, probe_mean
>>> scene = load_scene("cases/hydrostatic.toml", ["simulation.t_end=0.5"])  # doctest: +SKIP
>>> study = convergence_study(scene, [0.1, 0.05, 0.025], probe_mean("deep", "p", 0.25),
...                           reference=1000 * 9.81 * 0.4, relative=True)  # doctest: +SKIP
>>> study.to_csv("hydrostatic_convergence.csv")  # doctest: +SKIP
>>> plot_error_vs_runtime(study.rows, "hydrostatic_convergence.png")  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import IO, Literal

import numpy as np

from .errors import PicinError
from .executor import ClientLike, open_client, run_scenes
from .outputs import RunResult
from .scene import Scene, load_scene

__all__ = [
    "StudyRow",
    "ConvergenceStudy",
    "Richardson",
    "richardson",
    "fitted_order",
    "convergence_study",
    "run_resolutions",
    "study_from_runs",
    "probe_mean",
    "write_csv",
    "plot_error_vs_runtime",
    "CSV_COLUMNS",
    "ERROR_FLOOR",
]

Measure = Callable[[RunResult], float]

#: Errors below this are exact to round-off: the plot names such a case in its legend
#: instead of drawing it (it would stretch the error axis over ten decades).
ERROR_FLOOR = 1e-12
ReferenceKind = Literal["analytic", "richardson", "none"]

@dataclass(frozen=True)
class StudyRow:
    """One run of a study.

    Attributes
    ----------
    case : str
        The study's name.
    dx : float
        Cell size, m.
    error : float
        ``|value - reference|``, divided by ``|reference|`` when the study is relative;
        NaN when there is no reference (a Richardson study that did not converge).
    wall_s : float
        Wall time of the run, s.
    value : float
        What the measure returned (in the measure's units).
    reference : float
        The analytic value or the Richardson extrapolate (NaN if none).
    reference_kind : {"analytic", "richardson", "none"}
        Where ``reference`` came from.
    signed_error : float
        ``value - reference`` (relative when the study is), so that a bias shows its side.
    observed_order : float
        The study's observed order of convergence (NaN when there is none); the same on
        every row of a study.
    comparison_difference : float
        The run's difference to an experiment or to a theory the discretisation need
        not converge to, as the study's ``comparison`` defines it (e.g. the relative
        lead of a dam-break front over Martin & Moyce), reported beside the error, not
        in place of it; NaN when there is none.
    steps : int
        Time steps of the run.
    particles : int
        Particles at the end of the run.
    status : str
        ``"ok"``, or why the run gave no value (the run's own status or the measure's error).
    error_definition : str
        One line: what ``error`` is.
    comparison_definition : str
        One line: what ``comparison_difference`` is (empty when there is none).
    """

    case: str
    dx: float
    error: float
    wall_s: float
    value: float
    reference: float
    reference_kind: str
    signed_error: float
    observed_order: float
    comparison_difference: float
    steps: int
    particles: int
    status: str
    error_definition: str
    comparison_definition: str


#: Columns of a study's CSV, in order: ``StudyRow``'s fields.
CSV_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(StudyRow))


@dataclass(frozen=True)
class Richardson:
    """Richardson extrapolation of three solutions, coarse to fine.

    Attributes
    ----------
    order : float
        Observed order ``p``; NaN unless ``kind == "monotone"``.
    extrapolate : float
        ``q*``, the estimate of the converged value; NaN unless ``kind == "monotone"``.
    kind : {"monotone", "oscillatory", "diverging", "converged"}
        ``"monotone"``: ``q1 - q2`` and ``q2 - q3`` have one sign and shrink, so ``p > 0``;
        ``"oscillatory"``: they change sign (no order can be read);
        ``"diverging"``: they grow (``p <= 0``);
        ``"converged"``: ``q2 == q3`` to round-off, the extrapolate is ``q3``, no order.
    ratios : tuple of float
        ``(dx1 / dx2, dx2 / dx3)``.
    """

    order: float
    extrapolate: float
    kind: str
    ratios: tuple[float, float]

    @property
    def ok(self) -> bool:
        """True if there is an extrapolate to measure errors against."""
        return self.kind in ("monotone", "converged")


def _richardson_ratio(p: float, r21: float, r32: float) -> float:
    """(q1 - q2) / (q2 - q3) for exact convergence at order p: r32^p (r21^p - 1) / (r32^p - 1)."""
    if abs(p) < 1e-12:  # the limit p -> 0
        return math.log(r21) / math.log(r32)
    return r32**p * math.expm1(p * math.log(r21)) / math.expm1(p * math.log(r32))


def richardson(dxs: Sequence[float], values: Sequence[float], *, max_order: float = 20.0) -> Richardson:
    """Observed order and Richardson extrapolate of the three finest solutions.

    Assumes ``q(dx) = q* + C dx^p`` for the three finest; with unequal ratios
    ``r21 = dx1/dx2`` and ``r32 = dx2/dx3``, ``p`` solves
    ``(q1 - q2) / (q2 - q3) = r32^p (r21^p - 1) / (r32^p - 1)`` (bisection; the right
    side increases with ``p``), and ``q* = q3 + (q3 - q2) / (r32^p - 1)``.

    Parameters
    ----------
    dxs : sequence of float
        Cell sizes, m, at least three, all different (any order).
    values : sequence of float
        The measured quantity at each ``dx``.
    max_order : float
        Largest order searched; a ratio that needs more is reported as ``"monotone"``
        with ``order = max_order``.

    Returns
    -------
    Richardson

    Raises
    ------
    PicinError
        Fewer than three cell sizes, repeated or non-positive ones, lengths that differ,
        or a value that is not finite.

    Examples
    --------
    >>> r = richardson([0.4, 0.2, 0.1], [1 + 0.4**2, 1 + 0.2**2, 1 + 0.1**2])
    >>> round(r.order, 12), round(r.extrapolate, 12), r.kind
    (2.0, 1.0, 'monotone')
    >>> richardson([0.4, 0.2, 0.1], [1.1, 0.95, 1.02]).kind
    'oscillatory'
    """
    h, q = _check_series(dxs, values, need=3)
    order = np.argsort(-h)  # coarse to fine
    h, q = h[order][-3:], q[order][-3:]
    if not np.all(np.isfinite(q)):
        raise PicinError(f"richardson: values must be finite, got {q.tolist()}")
    r21, r32 = h[0] / h[1], h[1] / h[2]
    d21, d32 = q[0] - q[1], q[1] - q[2]
    scale = max(abs(q).max(), 1e-300)
    nan = float("nan")
    if abs(d32) <= 1e-13 * scale:  # the two finest agree: nothing left to extrapolate
        return Richardson(nan, float(q[2]), "converged", (r21, r32))
    ratio = d21 / d32
    if ratio <= 0:
        return Richardson(nan, nan, "oscillatory", (r21, r32))
    lo, hi = 0.0, max_order
    if ratio <= _richardson_ratio(0.0, r21, r32):
        return Richardson(nan, nan, "diverging", (r21, r32))
    if ratio >= _richardson_ratio(hi, r21, r32):
        p = hi
    else:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if _richardson_ratio(mid, r21, r32) < ratio:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-14 * max(1.0, hi):
                break
        p = 0.5 * (lo + hi)
    extrapolate = q[2] + (q[2] - q[1]) / math.expm1(p * math.log(r32))
    return Richardson(float(p), float(extrapolate), "monotone", (r21, r32))


def fitted_order(dxs: Sequence[float], errors: Sequence[float]) -> float:
    """Observed order: the least-squares slope of ``log error`` against ``log dx``.

    Parameters
    ----------
    dxs : sequence of float
        Cell sizes, m (at least two, all different).
    errors : sequence of float
        Errors at each ``dx``; only positive finite ones are used.

    Returns
    -------
    float
        The slope; NaN when fewer than two errors are positive and finite.

    Examples
    --------
    >>> round(fitted_order([0.4, 0.2, 0.1], [0.16, 0.04, 0.01]), 12)
    2.0
    """
    h, e = _check_series(dxs, errors, need=2)
    keep = np.isfinite(e) & (e > 0)
    if keep.sum() < 2:
        return float("nan")
    slope = np.polyfit(np.log(h[keep]), np.log(e[keep]), 1)[0]
    return float(slope)


def _check_series(dxs: Sequence[float], values: Sequence[float], need: int) -> tuple[np.ndarray, np.ndarray]:
    h = np.asarray(list(dxs), dtype=float)
    q = np.asarray(list(values), dtype=float)
    if h.ndim != 1 or q.shape != h.shape:
        raise PicinError(f"dxs and values must be 1D and of one length, got {h.shape} and {q.shape}")
    if len(h) < need:
        raise PicinError(f"need at least {need} cell sizes, got {len(h)}: {h.tolist()}")
    if not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise PicinError(f"cell sizes must be finite and > 0, got {h.tolist()}")
    if len(np.unique(h)) != len(h):
        raise PicinError(f"cell sizes must all differ, got {h.tolist()}")
    return h, q


@dataclass
class ConvergenceStudy:
    """The outcome of a convergence study: one row per ``dx``, coarse to fine.

    Attributes
    ----------
    case : str
        Name of the study.
    rows : list of StudyRow
        One per run, coarse to fine.
    reference : float
        The analytic value, or the Richardson extrapolate, or NaN.
    reference_kind : {"analytic", "richardson", "none"}
    order : float
        Observed order: fitted to the errors of the three finest runs against an
        analytic reference, or Richardson's ``p``; NaN when there is none.
    richardson : Richardson or None
        The Richardson analysis of the three finest values (also made beside an
        analytic reference, as a check that does not need it); None when fewer than
        three runs gave a value.
    note : str
        What to know in one line (e.g. "oscillatory: no observed order").
    error_definition : str
        One line: what the error is.
    relative : bool
        Whether errors are divided by ``|reference|``.
    """

    case: str
    rows: list[StudyRow]
    reference: float
    reference_kind: str
    order: float
    richardson: Richardson | None
    note: str
    error_definition: str
    relative: bool
    runs: list[RunResult] = field(default_factory=list, repr=False)

    @property
    def dxs(self) -> np.ndarray:
        """Cell sizes, m, coarse to fine."""
        return np.array([r.dx for r in self.rows])

    @property
    def errors(self) -> np.ndarray:
        """Errors, coarse to fine (NaN where there is none)."""
        return np.array([r.error for r in self.rows])

    @property
    def values(self) -> np.ndarray:
        """Measured values, coarse to fine."""
        return np.array([r.value for r in self.rows])

    def to_csv(self, path: str | Path) -> Path:
        """Write the rows to ``path`` (columns ``CSV_COLUMNS``); returns the path."""
        return write_csv(self.rows, path)


def write_csv(rows: Iterable[StudyRow], path: str | Path) -> Path:
    """Write study rows as CSV with the columns ``CSV_COLUMNS`` (header first).

    Floats are written with ``repr`` (round-trip exact); NaN is written ``nan``.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "w", encoding="utf-8", newline="") as f:
        _write_rows(f, rows)
    return p


def _write_rows(f: IO[str], rows: Iterable[StudyRow]) -> None:
    w = csv.writer(f)
    w.writerow(CSV_COLUMNS)
    for r in rows:
        d = asdict(r)
        w.writerow([repr(float(d[c])) if isinstance(d[c], float) else d[c] for c in CSV_COLUMNS])


def run_resolutions(
    scene: Scene | str | Path,
    dxs: Sequence[float],
    *,
    overrides: Callable[[float], Sequence[str]] | Sequence[str] | None = None,
    out: str | Path | None = None,
    threads: int = 0,
    on_run: Callable[[float, RunResult], None] | None = None,
    reuse: bool = False,
    client: ClientLike = None,
) -> list[tuple[float, RunResult]]:
    """Run ``scene`` once at each cell size (coarse first).

    Parameters
    ----------
    scene : Scene, str or Path
        The scene (or its file).
    dxs : sequence of float
        Cell sizes, m; at least two, all different and > 0.
    overrides : callable, sequence of str or None
        Further ``--set``-style overrides for each run, or a function of ``dx`` that
        returns them (e.g. a gauge kept half a cell from a wall:
        ``lambda dx: [f"gauge.left.x={dx / 2}"]``).
    out : str, Path or None
        Folder for the runs' outputs (one subfolder ``dx_<dx>`` per run); None keeps
        them in memory.
    threads : int
        Worker threads of the core; 0 uses every core.
    on_run : callable, optional
        Called as ``on_run(dx, result)`` after each run (progress reporting).
    reuse : bool
        Read a run back from ``out`` instead of running it again where that folder
        holds a finished run (status ok) of the very same resolved scene
        (``scene.toml`` identical): a report can then be remade, or an interrupted
        study resumed, without rerunning what is done.
    client : distributed.Client, str or None
        Run the resolutions as tasks of this Dask client (or of the scheduler at this
        address), all at once; None runs them here, one after another
        (:mod:`picin_rs.executor`).

    Returns
    -------
    list of (dx, RunResult)
        Coarse to fine. A run that blows up is kept with its partial result (its
        ``summary["status"]`` says why), so one bad resolution does not lose the others.

    Raises
    ------
    PicinError
        Bad ``dxs``; SceneError when an override makes the scene invalid.
    """
    jobs = resolution_jobs(scene, dxs, overrides=overrides, out=out)
    with open_client(client) as c:
        ran = run_scenes([(s, o) for _, s, o in jobs], threads=threads, client=c, reuse=reuse,
                         on_done=None if on_run is None else lambda i, r: on_run(jobs[i][0], r))
    return [(dx, r) for (dx, _, _), r in zip(jobs, ran)]


def resolution_jobs(
    scene: Scene | str | Path,
    dxs: Sequence[float],
    *,
    overrides: Callable[[float], Sequence[str]] | Sequence[str] | None = None,
    out: str | Path | None = None,
) -> list[tuple[float, Scene, Path | None]]:
    """The runs of :func:`run_resolutions`, coarse first: ``(dx, scene, folder)`` each,
    the folder ``out/dx_<dx>`` (None without ``out``)."""
    h, _ = _check_series(dxs, list(dxs), need=2)
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    jobs: list[tuple[float, Scene, Path | None]] = []
    for dx in sorted(h.tolist(), reverse=True):
        extra = overrides(dx) if callable(overrides) else (overrides or [])
        s = scene.with_overrides([f"simulation.dx={dx!r}", *extra])
        jobs.append((dx, s, None if out is None else Path(out) / f"dx_{dx:.6g}"))
    return jobs


def measured(measure: Measure, result: RunResult) -> tuple[float, str]:
    """``measure(result)`` and the run's status: NaN, and why, where the run did not
    finish or the measure failed or was not finite."""
    status = str(result.summary.get("status", "ok"))
    if status != "ok":
        return float("nan"), status
    try:
        value = float(measure(result))
    except (ValueError, KeyError, IndexError, ZeroDivisionError, PicinError) as e:
        return float("nan"), f"measure failed: {e}"
    return value, "ok" if math.isfinite(value) else f"measure gave {value}"


def study_from_runs(
    case: str,
    runs: Sequence[tuple[float, RunResult]],
    measure: Measure,
    reference: float | None = None,
    *,
    relative: bool = False,
    error_definition: str = "",
    comparison: Measure | None = None,
    comparison_definition: str = "",
) -> ConvergenceStudy:
    """Measure runs made at several ``dx`` and hold them against a reference.

    Parameters
    ----------
    case : str
        Name of the study (the ``case`` column).
    runs : sequence of (dx, RunResult)
        As ``run_resolutions`` returns them.
    measure : callable
        ``measure(result) -> float``: the quantity whose convergence is studied.
    reference : float, optional
        The analytic value it should converge to; None for the Richardson extrapolate
        of the three finest runs.
    relative : bool
        Divide errors by ``|reference|``.
    error_definition : str
        One line saying what the error is; a generic one is made when empty.
    comparison : callable, optional
        ``comparison(result) -> float``: the run's difference to an experiment (or a
        theory it need not converge to), reported beside the error
        (``comparison_difference``).
    comparison_definition : str
        One line: what ``comparison`` returns.

    Returns
    -------
    ConvergenceStudy

    Examples
    --------
    >>> import numpy as np
    >>> fake = lambda v, dx: RunResult({"t": np.zeros(1)}, {"wall_s": 1.0, "steps": 10,
    ...                                "particles": 100, "status": "ok", "q": v, "dx": dx})
    >>> runs = [(dx, fake(2 + dx**2, dx)) for dx in (0.4, 0.2, 0.1)]
    >>> s = study_from_runs("toy", runs, lambda r: r.summary["q"])
    >>> s.reference_kind, round(s.reference, 12), round(s.order, 12)
    ('richardson', 2.0, 2.0)
    """
    if not runs:
        raise PicinError(f"{case}: no runs to measure")
    ordered = sorted(runs, key=lambda x: -x[0])
    values: list[float] = []
    statuses: list[str] = []
    compared: list[float] = []
    for dx, result in ordered:
        value, status = measured(measure, result)
        values.append(value)
        statuses.append(status)
        diff = float("nan")
        if comparison is not None and status == "ok":
            try:
                diff = float(comparison(result))
            except (ValueError, KeyError, IndexError, ZeroDivisionError, PicinError):
                diff = float("nan")
        compared.append(diff)

    dxs = [dx for dx, _ in ordered]
    good = [i for i, s in enumerate(statuses) if s == "ok"]
    rich = None
    if len(good) >= 3:
        rich = richardson([dxs[i] for i in good], [values[i] for i in good])

    nan = float("nan")
    if reference is not None:
        ref, kind = float(reference), "analytic"
        if not math.isfinite(ref):
            raise PicinError(f"{case}: reference must be finite, got {reference!r}")
    elif rich is not None and rich.ok:
        ref, kind = rich.extrapolate, "richardson"
    else:
        ref, kind = nan, "none"
    if relative and kind != "none" and ref == 0.0:
        raise PicinError(f"{case}: a relative error needs a non-zero reference")

    def err(v: float) -> float:
        if kind == "none" or not math.isfinite(v):
            return nan
        d = v - ref
        return d / abs(ref) if relative else d

    signed = [err(v) for v in values]
    errors = [abs(s) for s in signed]

    if kind == "analytic":
        ok_e = [(dxs[i], errors[i]) for i in good if errors[i] > 0][-3:]   # the three finest
        order = fitted_order([d for d, _ in ok_e], [e for _, e in ok_e]) if len(ok_e) >= 2 else nan
        scale = abs(ref) if not relative else 1.0
        if good and max(errors[i] for i in good) <= 1e-9 * max(scale, 1e-300):
            order, note = nan, "error at round-off at every dx: nothing to converge"
        elif not math.isfinite(order):
            note = "fewer than two runs gave an error: no observed order"
        else:
            fine = [errors[i] for i in good]
            mono = all(b < a for a, b in zip(fine, fine[1:]))
            note = (f"observed order {order:.2f} (least-squares slope of log error on log dx, "
                    f"{len(ok_e)} finest)"
                    + ("" if mono else "; the error does not fall at every refinement"))
        if rich is not None:
            note += (f"; Richardson on the values: p = {rich.order:.2f}" if rich.kind == "monotone"
                     else f"; Richardson on the values: {rich.kind}")
    elif kind == "richardson":
        assert rich is not None
        order = rich.order
        note = (f"Richardson: observed order {order:.2f} from the three finest "
                f"(ratios {rich.ratios[0]:.3g}, {rich.ratios[1]:.3g})" if rich.kind == "monotone"
                else "Richardson: the two finest agree to round-off; no order")
    else:
        order = nan
        if rich is None:
            note = f"{len(good)} of {len(dxs)} runs gave a value: Richardson needs three, no error or order"
        else:
            note = (f"Richardson: the three finest converge non-monotonically ({rich.kind}): "
                    "no extrapolate, no observed order, no error")

    if not error_definition:
        what = "relative " if relative else ""
        against = {"analytic": f"the analytic value {ref:.6g}",
                   "richardson": "the Richardson extrapolate of the three finest runs",
                   "none": "(no reference)"}[kind]
        error_definition = f"{what}|q - q_ref| of the measure, q_ref {against}"

    rows = []
    for i, (dx, result) in enumerate(ordered):
        s = result.summary
        rows.append(StudyRow(
            case=case, dx=float(dx), error=errors[i], wall_s=float(s.get("wall_s", nan)), value=values[i],
            reference=ref, reference_kind=kind, signed_error=signed[i], observed_order=order,
            comparison_difference=compared[i], steps=int(s.get("steps", 0)),
            particles=int(s.get("particles", 0)), status=statuses[i], error_definition=error_definition,
            comparison_definition=comparison_definition if comparison is not None else "",
        ))
    return ConvergenceStudy(case, rows, ref, kind, order, rich, note, error_definition, relative,
                            [r for _, r in ordered])


def convergence_study(
    scene: Scene | str | Path,
    dxs: Sequence[float],
    measure: Measure,
    reference: float | None = None,
    *,
    case: str | None = None,
    relative: bool = False,
    error_definition: str = "",
    comparison: Measure | None = None,
    comparison_definition: str = "",
    overrides: Callable[[float], Sequence[str]] | Sequence[str] | None = None,
    out: str | Path | None = None,
    threads: int = 0,
    on_run: Callable[[float, RunResult], None] | None = None,
    reuse: bool = False,
    client: ClientLike = None,
) -> ConvergenceStudy:
    """Run a scene at several cell sizes and measure how its error falls.

    Parameters
    ----------
    scene : Scene, str or Path
        The scene, or its file; ``simulation.dx`` is overridden for each run.
    dxs : sequence of float
        Cell sizes, m: at least three, all different (any order; run coarse first).
    measure : callable
        ``measure(result) -> float``, the quantity studied (e.g. ``probe_mean(...)``).
    reference : float, optional
        The analytic value the measure should converge to. None: the Richardson
        extrapolate of the three finest runs, with their observed order.
    case : str, optional
        Name for the ``case`` column; default the scene file's stem.
    relative : bool
        Errors relative to ``|reference|``.
    error_definition : str
        One line: what the error is (written beside every row).
    comparison : callable, optional
        ``comparison(result) -> float``: a difference to an experiment, reported beside
        the error.
    comparison_definition : str
        One line: what ``comparison`` returns.
    overrides : callable, sequence of str or None
        Further overrides for every run, or a function of ``dx`` returning them.
    out : str, Path or None
        Folder for each run's outputs (``out/dx_<dx>/``); None keeps them in memory.
    threads : int
        Worker threads of the core (0: all cores).
    on_run : callable, optional
        ``on_run(dx, result)`` after each run.
    reuse : bool
        Reuse finished runs of the same scene found in ``out`` (see ``run_resolutions``).
    client : distributed.Client, str or None
        Run on this Dask client or scheduler address (see ``run_resolutions``); None: here.

    Returns
    -------
    ConvergenceStudy
        ``.rows`` (case, dx [m], value, reference, error, wall_s [s], steps, particles,
        ...), ``.order``, ``.note``, ``.to_csv(path)``.

    Raises
    ------
    PicinError
        Fewer than three cell sizes, repeated or non-positive ones.

    Examples
    --------
    >>> study = convergence_study("cases/hydrostatic.toml", [0.1, 0.05, 0.025],
    ...                           probe_mean("deep", "p", t_start=0.25),
    ...                           reference=1000 * 9.81 * 0.4, relative=True,
    ...                           overrides=["simulation.t_end=0.5"])  # doctest: +SKIP
    >>> study.errors, study.order  # doctest: +SKIP
    >>> study.to_csv("out/hydrostatic.csv")  # doctest: +SKIP
    """
    _check_series(dxs, list(dxs), need=3)
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    name = case or (scene.source.stem if scene.source is not None else "scene")
    runs = run_resolutions(scene, dxs, overrides=overrides, out=out, threads=threads, on_run=on_run,
                           reuse=reuse, client=client)
    return study_from_runs(name, runs, measure, reference, relative=relative,
                           error_definition=error_definition, comparison=comparison,
                           comparison_definition=comparison_definition)


def probe_mean(name: str, quantity: str = "p", t_start: float = 0.0, t_end: float | None = None) -> Measure:
    """A measure: the time mean of a column ``NAME.QUANTITY`` over ``[t_start, t_end]``.

    Parameters
    ----------
    name : str
        Probe, gauge or body name (``"deep"``, ``"mid"``, ``"box"``).
    quantity : str
        Column suffix: ``"p"`` (Pa), ``"surface"`` (m), ``"z"`` (m), ...
    t_start, t_end : float
        Window, s (``t_end`` None: to the end).

    Examples
    --------
    >>> import numpy as np
    >>> r = RunResult({"t": np.array([0.0, 1.0, 2.0]), "deep.p": np.array([0.0, 3.0, 5.0])}, {})
    >>> probe_mean("deep", "p", t_start=0.5)(r)
    4.0
    """
    column = f"{name}.{quantity}"

    def measure(result: RunResult) -> float:
        ts = result.timeseries
        if column not in ts:
            raise KeyError(f"no column {column!r} in the run (has {sorted(ts)})")
        t = ts["t"]
        m = (t >= t_start) & (t <= (t[-1] if t_end is None else t_end))
        if not m.any():
            raise ValueError(f"no rows of {column!r} in [{t_start}, {t_end}]")
        return float(ts[column][m].mean())

    return measure


def plot_error_vs_runtime(
    rows: Iterable[StudyRow] | Iterable[ConvergenceStudy],
    path: str | Path,
    *,
    title: str | None = None,
) -> Path:
    """Log-log plot of error against wall time (and against dx), one line per case.

    Parameters
    ----------
    rows : iterable of StudyRow or ConvergenceStudy
        What to plot; rows without a finite error are left out; a case whose errors
        are all below ``ERROR_FLOOR`` is named in the legend as exact, not drawn.
    path : str or Path
        The image to write (its extension picks the format, e.g. ``.png``).
    title : str, optional
        Figure title.

    Returns
    -------
    Path

    Raises
    ------
    PicinError
        matplotlib is not installed (``pip install picin_rs[plot]``), or there is
        nothing to plot.

    Examples
    --------
    >>> plot_error_vs_runtime(study.rows, "convergence.png")  # doctest: +SKIP
    """
    try:
        import matplotlib
        matplotlib.use("Agg")  # files only; never needs a display
        import matplotlib.pyplot as plt
    except ImportError:
        raise PicinError("plotting needs matplotlib: pip install picin_rs[plot]") from None
    flat: list[StudyRow] = []
    for item in rows:
        flat.extend(item.rows if isinstance(item, ConvergenceStudy) else [item])
    cases: dict[str, list[StudyRow]] = {}
    for r in flat:
        cases.setdefault(r.case, []).append(r)
    drawn = {c: [r for r in rs if math.isfinite(r.error) and math.isfinite(r.wall_s) and r.wall_s > 0]
             for c, rs in cases.items()}
    if not any(drawn.values()):
        raise PicinError("nothing to plot: no row has a finite error and wall time")
    fig, (ax_t, ax_h) = plt.subplots(1, 2, figsize=(11, 5.6), constrained_layout=True)
    markers = "osD^v<>pP*Xh"
    colors = plt.get_cmap("tab20").colors  # 20 distinct: the default cycle repeats after 10
    for i, (case, rs) in enumerate(drawn.items()):
        rs = sorted(rs, key=lambda r: -r.dx)
        if not rs:  # e.g. a Richardson study whose runs did not converge monotonically
            ax_t.plot([], [], " ", label=f"{case}: no error (no converged reference; not drawn)")
            continue
        if all(r.error < ERROR_FLOOR for r in rs):
            ax_t.plot([], [], " ", label=f"{case}: exact to round-off (not drawn)")
            continue
        order = rs[0].observed_order
        falls = all(b.error < a.error for a, b in zip(rs, rs[1:]))
        label = case + (f" (p = {order:.2f}" + ("" if falls else ", not monotone") + ")"
                        if math.isfinite(order) else "")
        style = dict(marker=markers[i % len(markers)], color=colors[(2 * i) % 20 if i < 10 else (2 * i + 1) % 20],
                     linestyle="-" if rs[0].reference_kind == "analytic" else "--")
        err = [max(r.error, ERROR_FLOOR) for r in rs]
        ax_t.loglog([r.wall_s for r in rs], err, label=label, **style)
        ax_h.loglog([r.dx for r in rs], err, **style)
    ax_t.set_xlabel("wall time per run (s)")
    ax_h.set_xlabel("cell size dx (m)")
    for ax in (ax_t, ax_h):
        ax.set_ylabel("error (as each case defines it)")
        ax.grid(True, which="both", alpha=0.3)
    ax_h.invert_xaxis()  # finer to the right, as on the wall-time panel
    handles, labels = ax_t.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle(title or "error against run time (solid: analytic reference, dashed: Richardson)")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
