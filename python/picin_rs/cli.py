"""The ``picin`` command.

Exit status: 0 success; 2 bad scene or usage (nothing written); 3 the run became
unstable (what was written is kept); 1 any other error (e.g. nothing to resume).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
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


def _threads(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {n}")
    return n


def _version() -> str:
    from . import __version__
    return str(__version__)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="picin",
        description="PIC/FLIP free-surface flow (the PICIN method): run a scene file, plot a run.",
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
    r.add_argument("--quiet", "-q", action="store_true", help="no progress bar, no summary line")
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
    pl.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    _validate_parser(sub)
    return p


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
                       log=None if args.quiet else sys.stderr, reuse=args.reuse)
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

    progress = not args.quiet and sys.stderr.isatty()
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
    written = plot_run(d, args.out)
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
