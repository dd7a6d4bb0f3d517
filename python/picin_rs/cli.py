"""The ``picin`` command.

Exit status: 0 success; 2 bad scene or usage (nothing written); 3 the run became
unstable (what was written is kept); 1 any other error (e.g. nothing to resume).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from .errors import PicinError, SceneError, UnstableError

__all__ = ["main"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_UNSTABLE = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error of every other picin failure."""

    def error(self, message: str) -> NoReturn:
        _die(f"{message} (see '{self.prog} --help')", EXIT_USAGE)


def _die(message: str, code: int) -> NoReturn:
    print(f"picin: error: {message}", file=sys.stderr)
    sys.exit(code)


def _integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {n}")
        return n
    return parse


_threads = _integer_at_least(0)
_workers = _integer_at_least(1)


def _version() -> str:
    from . import __version__
    return str(__version__)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="picin",
        description="PIC/FLIP free-surface flow (the PICIN method): run a scene file, plot a run, "
                    "validate, sweep.",
        epilog="Exit status: 0 ok, 2 bad scene or usage (nothing written), "
               "3 unstable run (outputs so far kept), 1 other error.",
    )
    p.add_argument("--version", action="version", version=f"picin {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    r = sub.add_parser(
        "run", help="run a scene and write its outputs",
        description="Run SCENE (a TOML file) to simulation.t_end and write into DIR:\n"
                    "  scene.toml       the scene as resolved (defaults and overrides)\n"
                    "  timeseries.csv   one row per output.interval, from t = 0 to t_end\n"
                    "  summary.json     steps, wall time, status, time per phase\n"
                    "  frames/          with output.frames = true: particle and grid\n"
                    "                   snapshots for ParaView (open frames/particles.pvd)\n"
                    "  checkpoints/     with output.checkpoint_interval: the state, to go on\n"
                    "                   from with --resume DIR after a crash or a kill",
        epilog="Examples:\n  picin run cases/dam_break_2d.toml --out runs/dam\n"
               "  picin run cases/wavemaker.toml --out runs/fine --set simulation.dx=0.01 "
               "--set gauge.g1.x=2.5\n"
               "  picin run cases/caisson.toml --out runs/caisson "
               "--set output.checkpoint_interval=1.0\n"
               "  picin run --resume runs/caisson",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("scene", metavar="SCENE", type=Path, nargs="?", help="scene file (TOML)")
    r.add_argument("--out", "-o", metavar="DIR", type=Path,
                   help="output folder (created; its three files are overwritten)")
    r.add_argument("--resume", metavar="DIR", type=Path,
                   help="continue the run in DIR from its newest checkpoint, with DIR's own "
                        "scene.toml (no SCENE, --out or --set)")
    r.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                   help="override a key by its dotted path, array entries by name "
                        "(e.g. simulation.dx=0.02, gauge.g1.x=2.5); the value is TOML; repeatable")
    r.add_argument("--threads", "-j", metavar="N", type=_threads, default=0,
                   help="worker threads (default 0: all cores)")
    r.add_argument("--quiet", "-q", action="store_true",
                   help="no progress (a bar on a terminal, else a line every 15 s), no summary line")
    pl = sub.add_parser(
        "plot", help="draw the standard pictures of a run",
        description="Draw the standard pictures of the run in DIR into FOLDER:\n"
                    "  fluid.png        liquid volume, kinetic energy, surge front\n"
                    "  bodies.png       body displacement and fluid force (with bodies)\n"
                    "  gauges.png       gauge elevations and probe pressures (with either)\n"
                    "  snapshot.png     the last frame, particles coloured by pressure\n"
                    "  animation.gif    the frames (and animation.mp4 where ffmpeg is found)\n"
                    "The last two need a run made with output.frames = true.",
        epilog="Examples:\n  picin plot runs/caisson\n  picin plot runs/dam --out figures/dam",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pl.add_argument("run_dir", metavar="DIR", type=Path, help="a run's output folder")
    pl.add_argument("--out", "-o", metavar="FOLDER", type=Path, default=None,
                    help="folder for the pictures (created; default DIR/plots)")
    pl.add_argument("--no-animation", action="store_true",
                    help="skip animation.gif / animation.mp4 (drawing them takes longer than most runs)")
    pl.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    _validate_parser(sub)
    _sweep_parser(sub)
    return p


def _cluster_arguments(p: argparse.ArgumentParser, default: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", metavar="N", type=_workers, default=None,
                   help=f"run on a local Dask cluster of N worker processes ({default})")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on the Dask cluster whose scheduler is at ADDRESS (e.g. tcp://10.0.0.5:8786); "
                        "its workers must see the same files")


def _sweep_parser(sub: argparse._SubParsersAction) -> None:
    from .sweep import CASES_DIR, REDUCTIONS, SWEEP_CSV, SWEEP_PLOT
    sw = sub.add_parser(
        "sweep", help="run a scene over a set of overrides, on a Dask cluster",
        description="Run SCENE once per case and write into DIR:\n"
                    f"  {CASES_DIR + '/NAME/':<14} each case's run (NAME from its overrides)\n"
                    f"  {SWEEP_CSV:<14} one row per case: its overrides, status (done / failed),\n"
                    "                 error (one line), reused, steps, t_reached, wall_s, metrics\n"
                    f"  {SWEEP_PLOT:<14} each metric against the first varied key\n"
                    "The cases are every combination of the --vary lists, or the rows of --cases\n"
                    "(a CSV: a header of keys, one row per case, values as --set takes them).\n"
                    "A case whose folder holds a finished run of the same scene is not run again;\n"
                    "a case that fails is recorded and the others go on.\n"
                    "Metrics: a summary.json entry (steps, wall_s, phases.pressure, ...) or\n"
                    f"REDUCTION:COLUMN of timeseries.csv, REDUCTION one of {', '.join(REDUCTIONS)}\n"
                    "(argmax/argmin: the time of the extreme).",
        epilog="Examples:\n  picin sweep cases/dam_break_2d.toml --out runs/sweep "
               "--vary simulation.transfer=flip,apic --vary simulation.dx=0.02,0.01 "
               "--metric max:fluid.x_max\n"
               "  picin sweep cases/floating_box.toml --out runs/boxes --cases boxes.csv --workers 4\n"
               "  picin sweep cases/wavemaker.toml --out runs/w --vary paddle.paddle.wave.height=0,0.03,0.05 "
               "--scheduler tcp://10.0.0.5:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sw.add_argument("scene", metavar="SCENE", type=Path, help="scene file (TOML)")
    sw.add_argument("--out", "-o", metavar="DIR", type=Path, required=True, help="output folder (created)")
    g = sw.add_mutually_exclusive_group(required=True)
    g.add_argument("--vary", metavar="KEY=V1,V2,...", action="append", default=None,
                   help="values of a key by its dotted path (TOML values, as --set takes them); "
                        "repeatable: the cases are the product of the lists")
    g.add_argument("--cases", metavar="FILE.csv", type=Path, default=None,
                   help="a table of cases: one column per key, one row per case")
    sw.add_argument("--metric", metavar="NAME", action="append", default=[], dest="metrics",
                    help="a column of sweep.csv per case (see above); repeatable")
    _cluster_arguments(sw, "default: as many as there are cases, at most the cores")
    sw.add_argument("--threads", "-j", metavar="N", type=_threads, default=0,
                    help="core threads per run (default 0: each worker's share of the cores)")
    sw.add_argument("--no-plot", action="store_true", help=f"do not draw {SWEEP_PLOT}")
    sw.add_argument("--quiet", "-q", action="store_true", help="no line per case, no summary line")


def _sweep(args: argparse.Namespace) -> int:
    from .scene import load_scene
    from .sweep import SWEEP_CSV, check_metric, parse_vary, read_cases, sweep

    out: Path = args.out
    if out.exists() and not out.is_dir():
        _die(f"--out {out}: exists and is not a directory", EXIT_USAGE)
    try:  # the command line's own mistakes: usage errors, before anything runs
        vary = parse_vary(args.vary) if args.vary else None
        cases = read_cases(args.cases) if args.cases is not None else None
        for m in args.metrics:
            check_metric(m)
    except PicinError as e:
        _die(str(e), EXIT_USAGE)
    scene = load_scene(args.scene)
    df = sweep(scene, out, vary=vary, cases=cases, metrics=args.metrics,
               client=args.scheduler, workers=args.workers, threads=args.threads,
               log=None if args.quiet else sys.stderr, plot=not args.no_plot)
    failed = df[df["status"] != "done"]
    if not args.quiet:
        print(f"picin: {len(df) - len(failed)} of {len(df)} cases done -> {out / SWEEP_CSV}")
    if len(failed):
        first = failed.iloc[0]
        _die(f"{len(failed)} case(s) failed, first {first['case']}: {first['error']} "
             f"(the table is in {out / SWEEP_CSV})", EXIT_ERROR)
    return EXIT_OK


def _validate_parser(sub: argparse._SubParsersAction) -> None:
    from .validate import CASES, CSV_NAME, PLOT_NAME, SUMMARY_NAME
    v = sub.add_parser(
        "validate", help="run the validation cases at several resolutions: error against run time",
        description="Run every validation case (or those named by --case) at three or more cell sizes,\n"
                    "measure each one's error against its reference (analytic, or the Richardson\n"
                    "extrapolate of the three finest runs) and write into DIR:\n"
                    f"  {CSV_NAME:<22} case, dx, error, wall_s, ..., error_definition\n"
                    f"  {PLOT_NAME:<22} error against wall time and against dx, log-log\n"
                    f"  {SUMMARY_NAME:<22} per case: reference, error, observed order\n"
                    f"  {'runs/CASE/dx_<dx>/':<22} each run's outputs\n"
                    f"Cases: {', '.join(CASES)}.",
        epilog="Examples:\n  picin validate --quick --out runs/validate-quick\n"
               "  picin validate --case sloshing --case still_water --out runs/v",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    v.add_argument("--out", "-o", metavar="DIR", type=Path, required=True, help="output folder (created)")
    v.add_argument("--quick", action="store_true",
                   help="the quick cell sizes (a few minutes on 2 cores) instead of the full set")
    v.add_argument("--case", metavar="NAME", action="append", default=[], dest="cases",
                   help="run only this case; repeatable (default: all)")
    v.add_argument("--threads", "-j", metavar="N", type=_threads, default=0,
                   help="worker threads (default 0: all cores)")
    v.add_argument("--reuse", action="store_true",
                   help="read back finished runs of identical scenes already in DIR/runs instead of "
                        "running them again (remake the report, or resume)")
    _cluster_arguments(v, "default: none, the runs go one after another in this process")
    v.add_argument("--quiet", "-q", action="store_true", help="no progress lines")


def _validate(args: argparse.Namespace) -> int:
    from .validate import CASES, validate

    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        _die(f"--case {unknown[0]}: unknown validation case (known: {', '.join(CASES)})", EXIT_USAGE)
    out: Path = args.out
    if out.exists() and not out.is_dir():
        _die(f"--out {out}: exists and is not a directory", EXIT_USAGE)
    studies = validate(out, quick=args.quick, cases=args.cases or None, threads=args.threads,
                       log=None if args.quiet else sys.stderr, reuse=args.reuse,
                       client=args.scheduler, workers=args.workers)
    # A run that blew up or could not be measured is an error; a study that does not
    # converge monotonically is a finding, and is in the report.
    failed = [r for s in studies for r in s.rows if r.status != "ok"]
    if failed:
        f = failed[0]
        _die(f"{len(failed)} run(s) gave no value, first {f.case} at dx = {f.dx:g}: {f.status} "
             f"(the report is in {out})", EXIT_ERROR)
    return EXIT_OK


def _run(args: argparse.Namespace) -> int:
    from .run import resume, run
    from .scene import load_scene

    # A bar on a terminal, else a plain line every PICIN_PROGRESS_INTERVAL seconds.
    progress = not args.quiet
    if args.resume is not None:
        if args.scene is not None or args.out is not None or args.overrides:
            _die("--resume DIR continues DIR's own scene: give no SCENE, --out or --set "
                 "(see 'picin run --help')", EXIT_USAGE)
        out: Path = args.resume
        if not out.is_dir():
            _die(f"--resume {out}: no such run folder", EXIT_USAGE)
        args.out = out  # for the messages below and in main()
        result = resume(out, threads=args.threads, progress=progress)
    else:
        missing = [n for n, v in (("SCENE", args.scene), ("--out/-o", args.out)) if v is None]
        if missing:
            _die(f"the following arguments are required: {', '.join(missing)} "
                 "(see 'picin run --help')", EXIT_USAGE)
        out = args.out
        if out.exists() and not out.is_dir():
            _die(f"--out {out}: exists and is not a directory", EXIT_USAGE)
        scene = load_scene(args.scene, args.overrides)
        result = run(scene, out, threads=args.threads, progress=progress)
    if not args.quiet:
        s = result.summary
        print(f"picin: {s['steps']} steps to t = {s['t_reached']:g} s in {s['wall_s']:.2f} s "
              f"({s['particles']} particles, {s['cells']} cells) -> {out}")
    return EXIT_OK


def _plot(args: argparse.Namespace) -> int:
    from .plot import has_frames, plot_run

    d: Path = args.run_dir
    if not d.is_dir():
        _die(f"{d}: no such run folder", EXIT_USAGE)
    if not (d / "timeseries.csv").is_file() or not (d / "scene.toml").is_file():
        _die(f"{d}: not a run folder (no timeseries.csv or scene.toml)", EXIT_USAGE)
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        _die(f"--out {args.out}: exists and is not a directory", EXIT_USAGE)
    if not has_frames(d) and not args.quiet:
        print(f"picin: note: {d} has no frames (run with --set output.frames=true): "
              "time series only", file=sys.stderr)
    written = plot_run(d, args.out, animation=not args.no_animation)
    if not args.quiet:
        for path in written:
            print(path)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``picin`` command; returns the exit status (errors exit directly)."""
    args = _parser().parse_args(argv)
    if args.command is None:
        _die("no command given (try 'picin run SCENE --out DIR', or 'picin --help')", EXIT_USAGE)
    try:
        if args.command == "plot":
            code = _plot(args)
        elif args.command == "validate":
            code = _validate(args)
        elif args.command == "sweep":
            code = _sweep(args)
        else:
            code = _run(args)
    except SceneError as e:
        _die(str(e), EXIT_USAGE)
    except UnstableError as e:
        msg = str(e) if str(e).startswith("unstable") else f"unstable run: {e}"
        _die(f"{msg} (outputs so far kept in {args.out})", EXIT_UNSTABLE)
    except PicinError as e:
        _die(str(e), EXIT_ERROR)
    except OSError as e:
        _die(f"{e.filename or ''}: {e.strerror or e}".lstrip(": "), EXIT_ERROR)
    except KeyboardInterrupt:
        _die("interrupted", 130)
    return code


if __name__ == "__main__":
    sys.exit(main())
