"""Where runs execute: in this process one after another, or on a Dask cluster.

``picin sweep``, ``picin validate`` and :func:`picin_rs.convergence.convergence_study`
hand their runs to :func:`map_jobs`. Without a client the runs go one after another
here (today's behaviour, and what CI uses); with a ``dask.distributed`` client each
run is a task on a worker. Each task calls the core in the worker's process: a Rust
panic is caught at the binding and becomes an error of that run only, and a worker
that dies (killed, out of memory) has its task re-run by the scheduler on another
worker, up to ``distributed.scheduler.allowed-failures`` times (3 by default), so
no other run is lost.

Examples
--------
>>> with open_client(workers=2) as client:  # doctest: +SKIP
...     study = convergence_study("cases/hydrostatic.toml", [0.1, 0.05, 0.025],
...                               probe_mean("deep"), client=client)
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Union

from .errors import PicinError
from .outputs import SCENE_FILE, RunResult, read_run
from .run import run
from .scene import Scene

__all__ = ["ClientLike", "open_client", "map_jobs", "run_scenes", "finished_run", "usable_cores",
           "threads_for_run"]

#: A ``distributed.Client``, a scheduler address (``"tcp://host:8786"``), or None to
#: run in this process, one run after another.
ClientLike = Union[Any, str, None]


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def open_client(client: ClientLike = None, *, workers: int | None = None) -> Iterator[Any]:
    """The Dask client to run on, for the duration of a ``with`` block.

    Parameters
    ----------
    client : Client, str or None
        A client (used as it is, not closed), or a scheduler's address (connected to,
        and disconnected at the end), or None.
    workers : int, optional
        With ``client=None``: start a ``LocalCluster`` of this many worker processes,
        one task each (closed at the end). None with ``client=None``: no cluster; the
        block gets None and runs go in this process.

    Raises
    ------
    PicinError
        ``workers`` < 1, or dask.distributed not installed, or the scheduler cannot be reached.
    """
    if client is not None and not isinstance(client, str):
        yield client
        return
    if client is None and workers is None:
        yield None
        return
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PicinError(f"workers: must be an integer >= 1, got {workers!r}")
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise PicinError("running on a cluster needs dask.distributed: pip install 'dask[distributed]'") from None
    if isinstance(client, str):
        try:
            c = Client(client, timeout="20s")
        except (OSError, TimeoutError) as e:
            raise PicinError(f"--scheduler {client}: cannot connect ({e})") from None
        try:
            yield c
        finally:
            c.close()
        return
    # One task per worker process: a run is already parallel inside (threads_per_run),
    # and a process per run keeps one run's crash from touching another's state.
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR,
                           env={_THREADS_ENV: str(max(1, usable_cores() // workers))})
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


#: Set in a LocalCluster's workers: core threads per run (the machine's cores over
#: its workers, which share them).
_THREADS_ENV = "PICIN_RUN_THREADS"


def threads_for_run(threads: int) -> int:
    """Core threads for a run: ``threads`` if > 0; else on a LocalCluster's worker its
    share of the machine, on another cluster's worker its cores over the tasks it runs
    at once (a worker of a SLURM job owns its cores), and here 0 (every core)."""
    if threads > 0:
        return threads
    if os.environ.get(_THREADS_ENV):
        return int(os.environ[_THREADS_ENV])
    try:
        from distributed import get_worker
        worker = get_worker()
    except (ImportError, ValueError):
        return 0
    return max(1, usable_cores() // max(1, int(getattr(getattr(worker, "state", None), "nthreads", 1))))


def map_jobs(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]], *, client: Any = None,
             names: Sequence[str] | None = None,
             on_done: Callable[[int, Any], None] | None = None,
             on_lost: Callable[[int, BaseException], Any] | None = None) -> list[Any]:
    """``[fn(*job) for job in jobs]``, here or as tasks of a Dask client.

    Parameters
    ----------
    fn : callable
        A module-level function (a Dask worker imports it by name).
    jobs : sequence of tuple
        The arguments of each call.
    client : Client or None
        None: call in order in this process.
    names : sequence of str, optional
        A name per job, in the tasks' keys (the dashboard shows them).
    on_done : callable, optional
        ``on_done(index, result)`` as each call finishes (in order of finishing on a cluster).
    on_lost : callable, optional
        ``on_lost(index, exception) -> result`` for a task the cluster could not finish
        (its workers died ``allowed-failures`` times, or ``fn`` raised); None re-raises.

    Returns
    -------
    list
        The results, in the order of ``jobs``.
    """
    results: list[Any] = [None] * len(jobs)
    if client is None:
        for i, job in enumerate(jobs):
            results[i] = fn(*job)
            if on_done is not None:
                on_done(i, results[i])
        return results
    from uuid import uuid4

    from distributed import as_completed

    tag = uuid4().hex[:8]
    futures = [client.submit(fn, *job, pure=False,
                             key=f"picin-{tag}-{i}-{names[i] if names else i}")
               for i, job in enumerate(jobs)]
    index = {f.key: i for i, f in enumerate(futures)}
    for future in as_completed(futures):
        i = index[future.key]
        try:
            results[i] = future.result()
        except Exception as e:
            if on_lost is None:
                raise
            results[i] = on_lost(i, e)
        if on_done is not None:
            on_done(i, results[i])
    return results


def _run_keeping_partial(scene: Scene, out: Path | None, threads: int) -> RunResult:
    """Run a scene; a run that fails part way returns its partial result (its
    ``summary["status"]`` says why) instead of raising. Errors before the run started
    (a scene the core refuses, a folder that cannot be written) still raise."""
    try:
        return run(scene, out, threads=threads_for_run(threads))
    except PicinError as e:
        partial = getattr(e, "result", None)
        if partial is None:
            raise
        return partial  # type: ignore[no-any-return]


def finished_run(folder: Path, scene: Scene) -> RunResult | None:
    """The run in ``folder`` if it finished (status ok) and ran exactly ``scene``
    (``scene.toml`` identical to the resolved scene); else None."""
    try:
        if (folder / SCENE_FILE).read_text(encoding="utf-8") != scene.to_toml():
            return None
        result = read_run(folder)
    except (OSError, ValueError, PicinError):
        return None
    return result if result.summary.get("status") == "ok" else None


def run_scenes(jobs: Sequence[tuple[Scene, Path | None]], *, threads: int = 0, client: Any = None,
               reuse: bool = False, names: Sequence[str] | None = None,
               on_done: Callable[[int, RunResult], None] | None = None) -> list[RunResult]:
    """Run each ``(scene, out)``; see :func:`map_jobs` for ``client``.

    With ``reuse``, a job whose ``out`` holds a finished run of the same scene is read
    back instead (:func:`finished_run`). A run that fails part way is kept with its
    partial result; a job the cluster could not finish (its worker died repeatedly)
    raises PicinError naming it.
    """
    results: list[RunResult | None] = [None] * len(jobs)
    todo: list[int] = []
    for i, (scene, out) in enumerate(jobs):
        done = finished_run(out, scene) if reuse and out is not None else None
        if done is not None:
            results[i] = done
            if on_done is not None:
                on_done(i, done)
        else:
            todo.append(i)

    def lost(k: int, e: BaseException) -> RunResult:
        what = names[todo[k]] if names else str(jobs[todo[k]][1] or f"run {todo[k]}")
        raise PicinError(f"{what}: the cluster could not finish the run: {type(e).__name__}: {e}") from e

    def done_one(k: int, r: RunResult) -> None:
        if on_done is not None:
            on_done(todo[k], r)

    ran = map_jobs(_run_keeping_partial, [(jobs[i][0], jobs[i][1], threads) for i in todo],
                   client=client, names=[names[i] for i in todo] if names else None,
                   on_done=done_one, on_lost=lost)
    for i, r in zip(todo, ran):
        results[i] = r
    return [r for r in results if r is not None]
