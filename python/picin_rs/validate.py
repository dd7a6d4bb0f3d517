"""The validation cases as convergence studies (``picin validate``).

Each case is a scene (from the package's ``data/cases/``, which a checkout's ``cases/``
links to, or built here, sized small), the cell sizes to
run it at (a quick set and a full one), and one or more quantities measured from
the same runs, each with its reference and a one-line definition of its error
(``picin_rs/data/validation/README.md`` has the references). Where an experiment exists
(Martin & Moyce's dam break), or a theory the solver need not converge to
(the linear standing-wave force on the caisson), the difference to it is reported beside the
error, not instead of it.

Examples
--------
>>> from picin_rs.validate import CASES, validate
>>> sorted(CASES)  # doctest: +SKIP
>>> studies = validate("out/validate", quick=True, cases=["friction"])  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .analysis import (
    _harmonic_fit,
    load_reference,
    load_spheric2,
    oscillation_amplitudes,
    standing_wave_force_amplitude,
    wave_height,
    zero_crossing_period,
)
from .convergence import (
    ERROR_FLOOR,
    ConvergenceStudy,
    measured,
    plot_error_vs_runtime,
    resolution_jobs,
    study_from_runs,
    write_csv,
)
from .errors import PicinError
from .executor import ClientLike, open_client, run_scenes
from .outputs import RunResult
from .scene import Scene, load_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Quantity", "ValidationCase", "NoiseFloor", "falls_verdict", "layer_front", "CASES", "cases_dir", "validate", "write_summary",
           "CSV_NAME", "PLOT_NAME", "SUMMARY_NAME"]

CSV_NAME = "error_vs_runtime.csv"
PLOT_NAME = "error_vs_runtime.png"
SUMMARY_NAME = "summary.md"

G, RHO = 9.81, 1000.0
Measure = Callable[[RunResult], float]


def cases_dir() -> Path:
    """The folder of the case files: ``picin_rs/data/cases`` in the installed package
    (a checkout's ``cases/`` is a link to it), so that ``picin validate`` runs from a
    wheel in any folder; ``$PICIN_CASES_DIR`` overrides it."""
    env = os.environ.get("PICIN_CASES_DIR")
    if env:
        return Path(env)
    folder = Path(__file__).resolve().parent / "data" / "cases"
    if not (folder / "dam_break_2d.toml").is_file():
        raise PicinError(f"{folder}: the package's case files are missing (a broken install?); "
                         "reinstall picin_rs or set PICIN_CASES_DIR")
    return folder


@dataclass(frozen=True)
class Quantity:
    """One quantity measured from a case's runs, and what its error is.

    Attributes
    ----------
    name : str
        Short name; the study is called ``CASE/NAME`` (or ``CASE`` if it is the only one).
    measure : callable
        ``measure(result) -> float``.
    reference : float or None
        The analytic value; None for the Richardson extrapolate of the three finest runs.
    relative : bool
        Errors relative to ``|reference|``.
    definition : str
        One line: what the error is.
    comparison : callable or None
        A difference to an experiment or outside theory, reported beside the error.
    comparison_definition : str
        One line: what ``comparison`` returns.
    limit : str
        Why the error may stop falling above the noise floor: what in the reference
        or the measure stops it (empty: nothing known; the report says so).
    """

    name: str
    measure: Measure
    reference: float | None
    relative: bool
    definition: str
    comparison: Measure | None = None
    comparison_definition: str = ""
    limit: str = ""


@dataclass(frozen=True)
class ValidationCase:
    """A validation case: a scene, its cell sizes and what is measured.

    Attributes
    ----------
    name : str
        The name ``picin validate --case`` takes.
    description : str
        One line for the summary.
    scene : callable
        ``scene() -> Scene`` at any dx (the dx is overridden per run).
    quick, full : tuple of float
        Cell sizes, m, of ``--quick`` and of the full run (three or more each). Each
        divides the domain's extents: the core rounds the number of cells, so a dx
        that does not divide them moves the walls (a sloshing tank 1% short makes
        its period 0.5% short).
    quantities : tuple of Quantity
    overrides : callable
        ``overrides(dx) -> list of str``: per-run overrides beside ``simulation.dx``.
    variants : dict of str to list of str
        Runs of the same case with other settings (e.g. transfer schemes); each is a
        separate study ``CASE_VARIANT``. Empty: one study with the scene as it is.
    full_variants : tuple of str
        Variants run only in the full set.
    noise_seeds : tuple of int
        Further jitter seeds the finest cell size runs at: the scatter of the values
        between seeds is the noise floor under which the error cannot be told from
        the particles' noise. Empty for a case without particles.
    picture : callable or None
        ``picture(runs, path)``, runs as ``(label, RunResult)``: draws the runs against
        an experiment's record into ``path`` (``out/CASE_vs_experiment.png``).
    """

    name: str
    description: str
    scene: Callable[[], Scene]
    quick: tuple[float, ...]
    full: tuple[float, ...]
    quantities: tuple[Quantity, ...]
    overrides: Callable[[float], list[str]] = field(default=lambda dx: [])
    variants: dict[str, list[str]] = field(default_factory=dict)
    full_variants: tuple[str, ...] = ()
    noise_seeds: tuple[int, ...] = (1, 2)
    picture: Callable[[Sequence[tuple[str, RunResult]], Path], Any] | None = None


@dataclass(frozen=True)
class NoiseFloor:
    """The scatter of a quantity between jitter seeds at one cell size.

    Attributes
    ----------
    dx : float
        Cell size, m (the study's finest).
    seeds : tuple of int
        The seeds compared with the study's own run.
    error : float
        Largest difference of a seed's value from the study's run, in the error's
        units (relative to ``|reference|`` where the error is relative).
    """

    dx: float
    seeds: tuple[int, ...]
    error: float


def falls_verdict(errors: np.ndarray, floor: NoiseFloor | None, limit: str = "",
                  values: np.ndarray | None = None) -> str:
    """Whether an error falls at each refinement, and if not, why.

    "yes" when it falls at every refinement, where a step between two errors that
    both lie within the noise floor counts as falling to it; "yes (but for a rise
    ...)" when every rise is smaller than the floor, which the seeds cannot order (the
    floor is taken at the finest cell size, where the seeds scatter least), unless the
    quantity states a ``limit``, the traced reason its error stalls, which then stands;
    "exact" when every error is at round-off; otherwise "no", with the ``limit`` or
    "not traced". Without errors (a Richardson reference that the three finest
    ``values`` do not give), "converged within the noise" when those values lie
    within twice the floor of one another (each may sit one floor from the mean),
    relative to the finest, and "no" with the ``limit`` or "not traced" when they
    spread wider; "n/a" when there are no three finest values to judge.

    Examples
    --------
    >>> falls_verdict(np.array([1e-2, 1e-3, 2e-4, 3e-4]), NoiseFloor(0.01, (1, 2), 5e-4))
    'yes (to the noise floor, 5e-04)'
    >>> falls_verdict(np.array([0.066, 0.025, 0.027, 0.0013]), NoiseFloor(0.014, (1, 2), 0.014))
    'yes (but for a rise of 2.0e-03 within the noise floor, 1.4e-02)'
    >>> falls_verdict(np.array([1e-2, 2e-2]), None, "the reference is linear")
    'no: the reference is linear'
    >>> falls_verdict(np.full(3, np.nan), NoiseFloor(0.01, (1, 2), 3e-3), values=np.array([3.35, 3.36, 3.355]))
    'converged within the noise (the three finest within 3.0e-03)'
    """
    e = np.asarray(errors, dtype=float)
    if not np.isfinite(e).all():
        v = np.asarray(values if values is not None else [], dtype=float)[-3:]
        if floor is not None and len(v) == 3 and np.isfinite(v).all() and v[-1] != 0:
            spread = float(np.ptp(v) / abs(v[-1]))
            if spread <= 2 * floor.error:
                return f"converged within the noise (the three finest within {spread:.1e})"
            return (f"no: {limit}" if limit else
                    f"no: the three finest do not converge monotonically (within {spread:.1e} of one "
                    f"another, above twice the noise floor), so there is no reference to fall to (not traced)")
        return "n/a"
    if bool(np.all(e < ERROR_FLOOR)):
        return "exact"
    level = floor.error if floor is not None and math.isfinite(floor.error) else 0.0
    rises = [i for i in range(1, len(e)) if e[i] >= e[i - 1]]
    if not rises:
        return "yes"
    if all(e[i] <= level and e[i - 1] <= level for i in rises):
        return f"yes (to the noise floor, {level:.0e})"
    largest = max(e[i] - e[i - 1] for i in rises)
    if largest < level and not limit:
        return f"yes (but for a rise of {largest:.1e} within the noise floor, {level:.1e})"
    return f"no: {limit}" if limit else "no (not traced)"


# ----------------------------------------------------------------------------- still water

HYDRO_DEPTH, HYDRO_Z = 0.5, 0.1
# Measured: at dx = 0.0125 m the pressure error is 3.7e-11 with `auto` and 2.5e-14 with
# pressure_solver = "cholesky"; the rms speed 3.2e-10 and 7.7e-15.
SOLVER_TOLERANCE_LIMIT = ("the pressure solve's tolerance: above 3,000 unknowns (here from dx = 0.0125 m) "
                          "`auto` solves by multigrid-preconditioned CG to a relative residual of "
                          "simulation.pressure_tolerance (1e-8), not to round-off as Cholesky does below")


def _still_water() -> ValidationCase:
    exact = RHO * G * (HYDRO_DEPTH - HYDRO_Z)
    window = (0.5, 1.0)  # after the start-up transient of the first pressure solves, s

    def pressure(result: RunResult) -> float:
        ts = result.timeseries
        late = ts["t"] >= window[0]
        return float(ts["deep.p"][late].mean())

    def rms_speed(result: RunResult) -> float:
        ts = result.timeseries
        late = ts["t"] >= window[0]
        volume = float(ts["fluid.volume"][0])
        return float(np.sqrt(2 * ts["fluid.kinetic_energy"][late] / (RHO * volume)).mean())

    return ValidationCase(
        name="still_water",
        description=f"still water {HYDRO_DEPTH} m deep (cases/hydrostatic.toml, {window[1]:g} s)",
        scene=lambda: load_scene(cases_dir() / "hydrostatic.toml", [f"simulation.t_end={window[1]}"]),
        quick=(0.1, 0.05, 0.025),
        full=(0.1, 0.05, 0.025, 0.0125, 0.00625),
        quantities=(
            Quantity("pressure", pressure, exact, True,
                     f"|p - rho g (h - z)| / (rho g (h - z)) at probe 'deep' (z = {HYDRO_Z} m, {exact:.0f} Pa), "
                     f"mean over {window[0]:g} to {window[1]:g} s", limit=SOLVER_TOLERANCE_LIMIT),
            Quantity("speed", rms_speed, 0.0, False,
                     f"rms spurious speed of the water (m/s; exact 0), mean over {window[0]:g} to {window[1]:g} s",
                     limit=SOLVER_TOLERANCE_LIMIT),
        ),
    )


# ----------------------------------------------------------------------------- dam break

DAM_A = 0.25          # column width, m (cases/dam_break_2d.toml)
DAM_T = 2.5           # dimensionless time T = t sqrt(2 g / a) of the front's measure
# The "layer" front: where the liquid on the bed is last at least DAM_LAYER deep, read
# from gauges DAM_GAUGE_DX apart. a/20 is the coarsest cell of the three finest runs (the
# Richardson triple), so that each of them resolves the layer with a cell or more.
# a/160 puts a gauge on the centre of every column of a/10 ... a/80, where a gauge reads
# that column alone, so the front is the crossing of the columns' heights joined
# linearly, at every dx of the study.
DAM_LAYER = DAM_A / 20
DAM_GAUGE_DX = DAM_A / 160
DAM_GAUGES = range(320, 705)   # x = 0.5 ... 1.1 m: the layer's front at T = 2.5 lies near 0.8 m
# Measured with benchmarks/dam_break_fronts.py: seeds 0, 1, 2 at a/10 ... a/80 and seed 0
# at a/160, FLIP and APIC (BENCHMARKS.md, "The dam break's front").
DAM_FRONT_LIMIT = ("a/20 and a/40 are outside the asymptotic range at T = 2.5: against a run at a/160 (seed 0) "
                   "their error shrinks and grows again over the record (FLIP's a/20 -3.7% at T = 0.6, -0.03% at "
                   "1.8, -0.3% at 2.5; its a/40 -1.1%, +0.1% at 1.0, -0.6% at 2.5), so at T = 2.5 FLIP's a/20 sits "
                   "nearer the limit than its a/40 and APIC's steps grow (+0.18%, +0.35%); a/80 is within 0.07% "
                   "(FLIP) and 0.12% (APIC) of a/160, and a/40, a/80, a/160 converge monotonically (order 2.8, "
                   "1.5) to Z = 3.367 and 3.368; the seeds also scatter more on the coarser grids (FLIP 0.4% at "
                   "a/20, 0.11% at a/80)")
DAM_LAYER_LIMIT = ("as the front's: against a/160 (seed 0) the layer lags early at every dx (T = 1: -4.6, -2.3, "
                   "-1.0% at a/10, a/20, a/40) and comes within 0.3% of it by T = 2.2, the remainder at T = 2.5 "
                   "of either sign (FLIP +0.15, +0.09, -0.13%; APIC -0.22, -0.05, +0.01%); a/80 is within 0.03% "
                   "(FLIP) and 0.01% (APIC) of a/160, where the two agree to 0.02% (Z = 3.277), and FLIP's a/40, "
                   "a/80, a/160 converge monotonically (order 1.4)")


def _front(result: RunResult) -> float:
    ts = result.timeseries
    T = ts["t"] * math.sqrt(2 * G / DAM_A)
    if T[-1] < DAM_T:
        raise ValueError(f"the run ends at T = {T[-1]:.3f}, before T = {DAM_T}")
    return float(np.interp(DAM_T, T, ts["fluid.x_max"] / DAM_A))


def _front_lead(result: RunResult) -> float:
    return _front(result) / _martin_moyce_front() - 1.0


def _martin_moyce_front() -> float:
    ref = load_reference("martin_moyce_1952_n2_2")
    return float(np.interp(DAM_T, ref["T"], ref["Z"]))


def layer_front(x: np.ndarray, heights: np.ndarray, depth: float) -> float:
    """The largest x (m) where the surface ``heights`` (m, at increasing ``x``) is at
    least ``depth`` above the bed, linear between the gauges; NaN where no gauge reads
    that deep or the last gauge does (the front lies beyond the gauges).

    Examples
    --------
    >>> layer_front(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.3, 0.2, 0.05, 0.0]), 0.1)
    1.6666666666666665
    """
    deep = np.nonzero(np.asarray(heights) >= depth)[0]
    if len(deep) == 0 or deep[-1] == len(x) - 1:
        return math.nan
    i = deep[-1]
    return float(x[i] + (x[i + 1] - x[i]) * (heights[i] - depth) / (heights[i] - heights[i + 1]))


def _layer(result: RunResult) -> float:
    """Z = x / a at T = DAM_T of the layer's front, from the rows either side of it."""
    ts = result.timeseries
    T = ts["t"] * math.sqrt(2 * G / DAM_A)
    if T[-1] < DAM_T:
        raise ValueError(f"the run ends at T = {T[-1]:.3f}, before T = {DAM_T}")
    k = int(np.searchsorted(T, DAM_T))
    rows = [max(k - 1, 0), k]
    x = np.array([j * DAM_GAUGE_DX for j in DAM_GAUGES])
    fronts = [layer_front(x, np.array([ts[f"layer{j}.surface"][r] for j in DAM_GAUGES]), DAM_LAYER) for r in rows]
    if not all(map(math.isfinite, fronts)):
        raise ValueError(f"the layer's front at T = {DAM_T} lies outside the gauges ({x[0]:g} to {x[-1]:g} m)")
    return float(np.interp(DAM_T, T[rows], np.array(fronts) / DAM_A))


def _layer_lead(result: RunResult) -> float:
    return _layer(result) / _martin_moyce_front() - 1.0


def _dam_break_scene(t_end: float) -> Scene:
    scene = load_scene(cases_dir() / "dam_break_2d.toml", [f"simulation.t_end={t_end:.4f}"])
    data = dict(scene.data)
    data["gauge"] = [*data["gauge"], *({"name": f"layer{j}", "x": j * DAM_GAUGE_DX} for j in DAM_GAUGES)]
    return Scene.from_dict(data, source=scene.source)


def _dam_break() -> ValidationCase:
    t_end = 1.05 * DAM_T / math.sqrt(2 * G / DAM_A)
    return ValidationCase(
        name="dam_break",
        description=f"Martin & Moyce dam break, a = {DAM_A} m (cases/dam_break_2d.toml): "
                    f"front Z = x/a at T = t sqrt(2g/a) = {DAM_T}, as the largest particle x (front) and as "
                    f"the end of the layer at least a/{DAM_A / DAM_LAYER:.0f} deep (layer)",
        scene=lambda: _dam_break_scene(t_end),
        # a/10 is outside the asymptotic range (the front moves more from a/20 to a/40
        # than from a/10 to a/20: no Richardson order), so the quick set starts at a/20.
        quick=(DAM_A / 20, DAM_A / 40, DAM_A / 80),
        full=(DAM_A / 10, DAM_A / 20, DAM_A / 40, DAM_A / 80),
        quantities=(
            Quantity("front", _front, None, True,
                     f"|Z - Z*| / Z*, front Z = x_max / a (the largest particle x) at T = {DAM_T}; "
                     "Z* the Richardson extrapolate",
                     _front_lead, f"Z / Z_Martin&Moyce - 1 at T = {DAM_T} (signed lead over the experiment)",
                     limit=DAM_FRONT_LIMIT),
            Quantity("layer", _layer, None, True,
                     f"|Z - Z*| / Z*, Z = x / a where the level set's layer on the bed ends a/"
                     f"{DAM_A / DAM_LAYER:.0f} deep, at T = {DAM_T}; Z* the Richardson extrapolate",
                     _layer_lead, f"Z_layer / Z_Martin&Moyce - 1 at T = {DAM_T}",
                     limit=DAM_LAYER_LIMIT),
        ),
        # The transfer matters here: PIC's dissipation slows the front by some 10%.
        variants={"flip": ["simulation.transfer=flip"], "apic": ["simulation.transfer=apic"],
                  "pic": ["simulation.transfer=pic"]},
        full_variants=("pic",),
    )


# ----------------------------------------------------------------------------- sloshing

SLOSH_L, SLOSH_H, SLOSH_A = 1.0, 0.5, 0.03


def _slosh_theory() -> tuple[float, float]:
    """Period (s) with the third-order correction (Tadjbakhsh & Keller 1960), and k (1/m)."""
    k = math.pi / SLOSH_L
    s = math.tanh(k * SLOSH_H)
    w0 = math.sqrt(G * k * s)
    w = w0 * (1 + (k * SLOSH_A) ** 2 / 64 * (9 / s**4 - 12 / s**2 - 3 - 2 * s**2))
    return 2 * math.pi / w, k


def _sloshing() -> ValidationCase:
    period, k = _slosh_theory()

    def measured_period(result: RunResult) -> float:
        ts = result.timeseries
        return zero_crossing_period(ts["t"], ts["left.surface"] - SLOSH_H)

    def amplitude_kept(result: RunResult) -> float:
        ts = result.timeseries
        dx = result.summary["dx"]
        # The gauge sits dx/2 from the wall, where the first mode is a cos(k dx / 2).
        amps = oscillation_amplitudes(ts["t"], ts["left.surface"] - SLOSH_H)
        if len(amps) < 4:
            raise ValueError(f"only {len(amps)} full periods recorded")
        return float(amps[-1] / (SLOSH_A * math.cos(k * dx / 2)))

    return ValidationCase(
        name="sloshing",
        description=f"first sloshing mode, L = {SLOSH_L} m, h = {SLOSH_H} m, a = {SLOSH_A} m "
                    "(cases/standing_wave.toml), 5 periods",
        scene=lambda: load_scene(cases_dir() / "standing_wave.toml", [f"simulation.t_end={5.1 * period:.4f}"]),
        quick=(1 / 40, 1 / 60, 1 / 80),
        full=(1 / 20, 1 / 40, 1 / 80, 1 / 160),
        overrides=lambda dx: [f"gauge.left.x={dx / 2!r}"],
        # The transfer matters for the amplitude: APIC keeps it without FLIP's noise.
        variants={"flip": ["simulation.transfer=flip"], "apic": ["simulation.transfer=apic"]},
        full_variants=("apic",),
        quantities=(
            Quantity("period", measured_period, period, True,
                     f"|T - T_theory| / T_theory, first-mode period at the left wall; T_theory = {period:.4f} s "
                     "(linear + third order)",
                     limit="the step does not shrink with dx: the 0.01 s output interval caps it down to L/80, "
                           "so the time integration's error stays"),
            Quantity("amplitude", amplitude_kept, 1.0, True,
                     "|A_5 / a - 1|: amplitude of the 5th period over the initial (inviscid: no decay)",
                     limit="the FLIP/PIC blend's damping falls with dx, but at L/160 the step falls below the "
                           "output interval and follows the largest speed, which swings twice a period; a step "
                           "modulated so pumps the wave (BENCHMARKS.md, \"Waves' energy and the step\": at "
                           "a = 0.02 m and L/128, 1.086 of the amplitude after 5 periods, 1.034 with a constant "
                           "step)"),
        ),
    )


# ----------------------------------------------------------------------------- floating box

BOX_W, BOX_C, BOX_RHO = 0.3, 0.2, 500.0
TANK_L, TANK_DEPTH = 1.0, 0.4
BOX_T_END, BOX_T_MEAN = 4.0, 2.0


def _tank_box_scene() -> Scene:
    draft = BOX_C * BOX_RHO / RHO
    d: dict[str, Any] = {
        "simulation": {"dimension": 2, "dx": 0.02, "t_end": BOX_T_END, "seed": 1},
        "domain": {"min": [0.0, 0.0], "max": [TANK_L, 0.8]},
        "fluid": {"region": [{"box": {"min": [0.0, 0.0], "max": [TANK_L, TANK_DEPTH]}}]},
        # released at its draft (the water's region overlaps it, so the level stays
        # TANK_DEPTH), free to heave only: any sinking is the solver's; released
        # higher, its lightly damped heave would not settle in a few seconds
        "body": [{"name": "box", "box": {"size": [BOX_W, BOX_C]},
                  "center": [0.5, TANK_DEPTH - draft + BOX_C / 2], "density": BOX_RHO, "dofs": ["z"]}],
        # the still level, away from the box's near field
        "gauge": [{"name": "left", "x": 0.1}, {"name": "right", "x": 0.9}],
        "output": {"interval": 0.02},
    }
    return Scene.from_dict(d)


def _draft(result: RunResult) -> float:
    """Draft d (m): the still level at the two gauges minus the box's bottom, mean over the window."""
    ts = result.timeseries
    late = ts["t"] >= BOX_T_MEAN
    level = 0.5 * (ts["left.surface"][late] + ts["right.surface"][late])
    bottom = ts["box.z"][late] - BOX_C / 2
    return float((level - bottom).mean())


def _floating_box() -> ValidationCase:
    draft = BOX_C * BOX_RHO / RHO
    return ValidationCase(
        name="floating_box",
        description=f"box {BOX_W} x {BOX_C} m of density {BOX_RHO:.0f} heaving in a 1 m tank "
                    f"(the scene of tests/test_bodies.py), {BOX_T_END:g} s",
        scene=_tank_box_scene,
        quick=(0.04, 1 / 35, 0.02, 1 / 70),
        full=(0.04, 1 / 35, 0.02, 1 / 70, 0.01),
        quantities=(Quantity(
            "draft", _draft, draft, True,
            f"|d - d_Archimedes| / d_Archimedes, d_Archimedes = c rho_s / rho = {draft:g} m; d = level at gauges "
            f"x = 0.1, 0.9 m minus the box's bottom, mean over {BOX_T_MEAN:g} to {BOX_T_END:g} s"),),
    )


# ----------------------------------------------------------------------------- friction

def _friction() -> ValidationCase:
    path = cases_dir() / "friction_block.toml"
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    b = raw["body"][0]
    mass = b["density"] * b["box"]["size"][0] * b["box"]["size"][1]
    normal = mass * G
    force = b["force"][0]
    oracle = (force - b["friction"]["dynamic"] * normal) / mass

    def acceleration(result: RunResult) -> float:
        ts = result.timeseries
        return float(np.polyfit(ts["t"][1:], ts["block.vx"][1:], 1)[0])

    return ValidationCase(
        name="friction",
        description="block pushed along a bed with F = 2 mu_s N (cases/friction_block.toml), 0.2 s",
        scene=lambda: load_scene(path),
        quick=(0.025, 0.02, 0.0125),
        full=(0.025, 0.02, 0.0125, 0.01),
        noise_seeds=(),                  # no water: no jitter
        quantities=(Quantity(
            "acceleration", acceleration, oracle, True,
            f"|a - a_oracle| / a_oracle, a_oracle = (F - mu_d N) / M = {oracle:.4f} m/s^2, fitted a"),),
    )


# ----------------------------------------------------------------------------- wavemaker

WAVE_WINDOW = (4.0, 8.0)


def _wavemaker() -> ValidationCase:
    path = cases_dir() / "wavemaker.toml"
    target = tomllib.loads(path.read_text(encoding="utf-8"))["paddle"][0]["wave"]["height"]

    def height(result: RunResult) -> float:
        ts = result.timeseries
        return wave_height(ts["t"], ts["g1.surface"], t_start=WAVE_WINDOW[0], t_end=WAVE_WINDOW[1])

    return ValidationCase(
        name="wavemaker",
        description=f"piston paddle, T = 1 s, H = {target} m in h = 0.3 m (cases/wavemaker.toml), "
                    f"{WAVE_WINDOW[1]:g} s",
        scene=lambda: load_scene(path, [f"simulation.t_end={WAVE_WINDOW[1]}"]),
        quick=(0.5 / 12, 0.5 / 16, 0.5 / 24),
        full=(0.5 / 12, 0.5 / 16, 0.5 / 24, 0.5 / 36),
        quantities=(Quantity(
            "height", height, target, True,
            f"|H - H_Biesel| / H_Biesel at gauge g1 (x = 1.5 m), mean zero-crossing height over "
            f"{WAVE_WINDOW[0]:g} to {WAVE_WINDOW[1]:g} s; H_Biesel = {target} m (the stroke is set for it)"),),
    )


# ----------------------------------------------------------------------------- caisson

CAISSON = dict(period=1.3, height=0.15, depth_over_berm=0.35)


def _caisson_scene() -> Scene:
    path = cases_dir() / "caisson.toml"
    return load_scene(path, ["simulation.t_end=7.9", "body.caisson.dofs=[]"])


def _caisson_force(result: RunResult) -> float:
    """Amplitude (N/m) of the horizontal force's first harmonic at the wave period over
    5.3 to 7.9 s: two periods once the wave is established at the wall, before the
    wave the caisson reflects comes back from the paddle (the window of
    ``tests/test_caisson.py``). A least-squares fit, which a short peak cannot decide.
    """
    ts = result.timeseries
    t, fx = ts["t"], ts["caisson.fx"]
    m = (t >= 5.3) & (t < 7.9)
    return abs(_harmonic_fit(t[m], fx[m], 2 * math.pi / CAISSON["period"]))


def _caisson() -> ValidationCase:
    linear = standing_wave_force_amplitude(CAISSON["height"], CAISSON["period"], CAISSON["depth_over_berm"])

    def against_linear(result: RunResult) -> float:
        return _caisson_force(result) / linear - 1.0

    return ValidationCase(
        name="caisson",
        description="the caisson of cases/caisson.toml held fixed, 7.9 s: horizontal wave force amplitude",
        scene=_caisson_scene,
        # The coarsest keeps the 0.075 m berm over two cells; coarser, the force jumps
        # about (half its range: 0.039 m 200 N/m, 0.052 m 400 N/m).
        quick=(0.1 / 3, 0.025, 0.02),
        full=(0.1 / 3, 0.025, 0.1 / 6, 0.0125),
        quantities=(Quantity(
            "force", _caisson_force, None, True,
            "|F - F*| / F*, F the first-harmonic amplitude (T = 1.3 s) of the horizontal force on the fixed "
            "caisson over 5.3 to 7.9 s; F* the Richardson extrapolate",
            against_linear, f"F / F_linear - 1 (linear standing wave at the wall, rho g H tanh(kh) / k = "
                            f"{linear:.0f} N/m over the berm)"),),
    )


# ----------------------------------------------------------------------------- SPHERIC benchmark 2

#: The measured record's windows (s): the water heights from the release until the
#: reservoir has drained to about 0.13 m; the pressures' quasi-steady load after the
#: impact (the spike at 0.42 s depends on sampling and is not held).
SPHERIC2_T_END = 2.0
SPHERIC2_HEIGHT_WINDOW = (0.0, 2.0)
SPHERIC2_PRESSURE_WINDOW = (0.5, 1.5)
#: The box's front face (x) and top (z), m, and the sensors on them at y = 0.471.
SPHERIC2_FRONT_X, SPHERIC2_TOP_Z, SPHERIC2_SENSOR_Y = 0.8245, 0.161, 0.471
SPHERIC2_FRONT = {"P1": 0.021, "P2": 0.061, "P3": 0.101, "P4": 0.141}     # z on the front face
SPHERIC2_TOP = {"P5": 0.8035, "P6": 0.7635, "P7": 0.7235, "P8": 0.6835}   # x on the top


def spheric2_probe_overrides(dx: float) -> list[str]:
    """``--set`` overrides that put each pressure probe of ``cases/kleefsman_3d.toml``
    half a cell (``dx / 2``) into the water off its face of the box: a probe on the
    face itself would read the cut cell that straddles it, part of it box."""
    out = [f"probe.{n}.position=[{SPHERIC2_FRONT_X + dx / 2!r}, {SPHERIC2_SENSOR_Y}, {z}]"
           for n, z in SPHERIC2_FRONT.items()]
    out += [f"probe.{n}.position=[{x}, {SPHERIC2_SENSOR_Y}, {SPHERIC2_TOP_Z + dx / 2!r}]"
            for n, x in SPHERIC2_TOP.items()]
    return out


def spheric2_height_rms(result: RunResult, gauge: str,
                        window: tuple[float, float] = SPHERIC2_HEIGHT_WINDOW) -> float:
    """RMS difference (m) of the water height at gauge ``H1`` ... ``H4`` from the
    measured record (interpolated to the run's output times) over ``window``."""
    ts, rec = result.timeseries, load_spheric2()
    t = ts["t"]
    if t[-1] < window[1] - 1e-9:
        raise ValueError(f"the run ends at t = {t[-1]:.3f} s, before the window's end {window[1]} s")
    m = (t >= window[0]) & (t <= window[1] + 1e-9)
    diff = ts[f"{gauge}.surface"][m] - np.interp(t[m], rec["t"], rec[gauge])
    return float(np.sqrt(np.mean(diff**2)))


def spheric2_pressure_mean(result: RunResult, probe: str,
                           window: tuple[float, float] = SPHERIC2_PRESSURE_WINDOW) -> float:
    """Mean pressure (Pa) at probe ``P1`` ... ``P8`` over ``window``."""
    ts = result.timeseries
    t = ts["t"]
    if t[-1] < window[1] - 1e-9:
        raise ValueError(f"the run ends at t = {t[-1]:.3f} s, before the window's end {window[1]} s")
    m = (t >= window[0]) & (t <= window[1] + 1e-9)
    return float(ts[f"{probe}.p"][m].mean())


def spheric2_measured_pressure_mean(probe: str, window: tuple[float, float] = SPHERIC2_PRESSURE_WINDOW) -> float:
    """Mean measured pressure (Pa) at sensor ``P1`` ... ``P8`` over ``window``."""
    rec = load_spheric2()
    m = (rec["t"] >= window[0]) & (rec["t"] <= window[1])
    return float(rec[probe][m].mean())


def _kleefsman() -> ValidationCase:
    hw, pw = SPHERIC2_HEIGHT_WINDOW, SPHERIC2_PRESSURE_WINDOW
    pressures = tuple(
        Quantity(probe, lambda r, p=probe: spheric2_pressure_mean(r, p), spheric2_measured_pressure_mean(probe), True,
                 f"|p - p_measured| / p_measured, mean pressure at {probe} (dx / 2 off the box's face) over "
                 f"{pw[0]:g} to {pw[1]:g} s; p_measured = {spheric2_measured_pressure_mean(probe):.0f} Pa "
                 "(Kleefsman et al. 2005)",
                 limit="an experiment, not a limit the solver converges to: the air and the door's lifting "
                       "are not modelled, and the probe sits dx / 2 off the face, so it moves with dx")
        for probe in ("P1", "P3"))
    heights = tuple(
        Quantity(gauge, lambda r, g=gauge: spheric2_height_rms(r, g), 0.0, False,
                 f"RMS of h - h_measured (m) at gauge {gauge} over {hw[0]:g} to {hw[1]:g} s (Kleefsman et al. 2005)",
                 limit=limit)
        for gauge, limit in (
            ("H4", "the column is seeded to the nearest particle layer (dx / 2): 0.537 m at dx = 3.22 / 48, "
                   "0.553 m at 3.22 / 64, against 0.55 m (the record reads 0.547 m at rest)"),
            ("H2", "most of it is the bore back from the far wall, which reaches H2 later and higher than "
                   "measured (1.7 to 2 s), at every dx")))
    return ValidationCase(
        name="kleefsman",
        description="SPHERIC benchmark 2, the 3D dam break against a box measured by Kleefsman et al. (2005) "
                    f"(cases/kleefsman_3d.toml), {SPHERIC2_T_END:g} s: water heights and pressures against the record",
        scene=lambda: load_scene(cases_dir() / "kleefsman_3d.toml", [f"simulation.t_end={SPHERIC2_T_END}"]),
        # 3.22 / (16 k): the cells fit the tank (3.22 x 1.00625 x 1.00625 m) exactly. The
        # quick set is a smoke test of half a minute (at 3.22 / 16 the box is under a
        # cell); the full one takes some 25 minutes on 2 cores, most of it the finest.
        quick=(3.22 / 16, 3.22 / 32, 3.22 / 48),
        full=(3.22 / 32, 3.22 / 48, 3.22 / 64, 3.22 / 80, 3.22 / 96),
        overrides=spheric2_probe_overrides,
        noise_seeds=(),   # two more 3D runs at the finest dx cost more than the study
        quantities=heights + pressures,
        picture=_spheric2_picture,
    )


def _spheric2_picture(runs: Sequence[tuple[str, RunResult]], path: Path) -> Path:
    from .plot import spheric2_comparison
    return spheric2_comparison(runs, path, t_end=SPHERIC2_T_END)


def _registry() -> dict[str, Callable[[], ValidationCase]]:
    return {"still_water": _still_water, "dam_break": _dam_break, "sloshing": _sloshing,
            "floating_box": _floating_box, "friction": _friction, "wavemaker": _wavemaker,
            "caisson": _caisson, "kleefsman": _kleefsman}


#: Validation cases by name; each value builds its ValidationCase (lazily: reading
#: the case files only when asked).
CASES: dict[str, Callable[[], ValidationCase]] = _registry()


# ----------------------------------------------------------------------------- the run

def _log(stream: TextIO | None, text: str) -> None:
    if stream is not None:
        print(text, file=stream, flush=True)


def validate(
    out: str | Path,
    *,
    quick: bool = False,
    cases: Sequence[str] | None = None,
    threads: int = 0,
    log: TextIO | None = None,
    plot: bool = True,
    reuse: bool = False,
    client: ClientLike = None,
    workers: int | None = None,
) -> list[ConvergenceStudy]:
    """Run the validation cases as convergence studies and write the report.

    Writes ``out/error_vs_runtime.csv`` (one row per run and quantity: ``case, dx,
    error, wall_s, ...``, ``error_definition``), ``out/error_vs_runtime.png``
    (error against wall time and against dx, log-log), ``out/summary.md``, each
    run's outputs under ``out/runs/CASE/dx_<dx>/``, and for a case measured in a
    laboratory (``kleefsman``) ``out/CASE_vs_experiment.png``, its runs against the record.

    Parameters
    ----------
    out : str or Path
        Output folder (created).
    quick : bool
        The quick cell sizes (a few minutes on 2 cores) instead of the full ones.
    cases : sequence of str, optional
        Names from ``CASES``; default all.
    threads : int
        Worker threads of the core (0: all cores).
    log : text stream, optional
        Where progress lines go (e.g. ``sys.stderr``); None: silent.
    plot : bool
        Write the PNG (needs matplotlib).
    reuse : bool
        Read back the finished runs of identical scenes already under ``out/runs``
        instead of running them again (their recorded wall times are kept).
    client : distributed.Client, str or None
        Run every case's runs as tasks of this Dask client (or of the scheduler at this
        address), all submitted at once; None (the default) runs them here, one after
        another (:mod:`picin_rs.executor`).
    workers : int, optional
        With ``client=None``: run on a LocalCluster of this many worker processes.

    Returns
    -------
    list of ConvergenceStudy

    Raises
    ------
    PicinError
        An unknown case name (before anything runs), or matplotlib missing.
    """
    names = list(CASES) if not cases else list(dict.fromkeys(cases))
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise PicinError(f"unknown validation case {', '.join(map(repr, unknown))} "
                         f"(known: {', '.join(CASES)})")
    if plot:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise PicinError("the plot needs matplotlib: pip install picin_rs[plot]") from None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    built = [CASES[n]() for n in names]
    studies: list[ConvergenceStudy] = []
    descriptions: dict[str, str] = {}
    floors: dict[str, NoiseFloor] = {}
    limits: dict[str, str] = {}
    start = time.perf_counter()
    # Every run of every study first, so that a cluster gets them all at once; then the
    # studies, measured from their runs.
    plans: list[tuple[ValidationCase, str, list[tuple[float, Scene, Path | None]],
                      list[tuple[float, Scene, Path | None]]]] = []
    for case in built:
        dxs = case.quick if quick else case.full
        variants = {k: v for k, v in case.variants.items() if not quick or k not in case.full_variants}
        for variant, extra in (variants or {"": []}).items():
            label = f"{case.name}_{variant}" if variant else case.name
            scene = case.scene()
            jobs = resolution_jobs(scene, dxs, out=out / "runs" / label,
                                   overrides=lambda dx, e=extra, c=case: [*e, *c.overrides(dx)])
            # The noise floor: the finest run again at other seeds.
            finest = dxs[-1]
            seed_jobs = [(finest, scene.with_overrides([f"simulation.dx={finest!r}", *extra, *case.overrides(finest),
                                                         f"simulation.seed={seed}"]),
                          out / "runs" / label / f"dx_{finest:.6g}_seed_{seed}") for seed in case.noise_seeds]
            plans.append((case, label, jobs, seed_jobs))
    flat = [(label if j < len(jobs) else f"{label}_seed_{case.noise_seeds[j - len(jobs)]}", dx, scene, folder)
            for case, label, jobs, seed_jobs in plans for j, (dx, scene, folder) in enumerate((*jobs, *seed_jobs))]

    def on_run(i: int, r: RunResult) -> None:
        label, dx, _, _ = flat[i]
        s = r.summary
        _log(log, f"picin validate: {label} dx = {dx:.5g} m: {s['steps']} steps, "
                  f"{s['wall_s']:.1f} s ({s['status']})")

    with open_client(client, workers=workers) as c:
        ran = run_scenes([(scene, folder) for _, _, scene, folder in flat], threads=threads, client=c,
                         reuse=reuse, names=[f"{label}-dx_{dx:.6g}" for label, dx, _, _ in flat],
                         on_done=on_run)
    k = 0
    for case, label, jobs, seed_jobs in plans:
        runs = [(dx, ran[k + j]) for j, (dx, _, _) in enumerate(jobs)]
        k += len(jobs)
        seeded = ran[k:k + len(seed_jobs)]
        k += len(seed_jobs)
        if plot and case.picture is not None:
            finished = [(f"dx = {dx:.4g} m", r) for dx, r in runs if r.ok]
            if finished:
                path = case.picture(finished, out / f"{label}_vs_experiment.png")
                _log(log, f"picin validate: {label}: computed against measured -> {path}")
        for q in case.quantities:
            name = f"{label}/{q.name}" if len(case.quantities) > 1 else label
            study = study_from_runs(name, runs, q.measure, q.reference, relative=q.relative,
                                    error_definition=q.definition, comparison=q.comparison,
                                    comparison_definition=q.comparison_definition)
            studies.append(study)
            descriptions[name] = case.description
            limits[name] = q.limit
            if seeded:
                floors[name] = _noise_floor(study, q, seed_jobs[0][0], case.noise_seeds, seeded)
            errs = ", ".join(f"{e:.3g}" for e in study.errors)
            floor = f"; noise floor {floors[name].error:.2g}" if name in floors else ""
            _log(log, f"picin validate: {name}: errors {errs}{floor}; "
                      f"falls: {falls_verdict(study.errors, floors.get(name), q.limit, study.values)}; {study.note}")
    total = time.perf_counter() - start
    write_csv([r for s in studies for r in s.rows], out / CSV_NAME)
    if plot:
        if any(math.isfinite(r.error) for s in studies for r in s.rows):
            plot_error_vs_runtime(studies, out / PLOT_NAME,
                                  title=f"picin validate{' --quick' if quick else ''}: error against run time")
        else:  # e.g. one Richardson study that did not converge: nothing has an error
            _log(log, f"picin validate: no study has an error to plot; {PLOT_NAME} not written")
    write_summary(studies, out / SUMMARY_NAME, quick=quick, total_s=total, descriptions=descriptions,
                  floors=floors, limits=limits)
    _log(log, f"picin validate: {len(studies)} studies in {total:.0f} s -> {out}")
    return studies


def _noise_floor(study: ConvergenceStudy, q: Quantity, dx: float, seeds: tuple[int, ...],
                 seeded: Sequence[RunResult]) -> NoiseFloor:
    """The largest difference between the finest run's value and the same run at other
    seeds, in the error's units (NaN if a run gave no value)."""
    values = [measured(q.measure, r)[0] for r in seeded]
    own = study.rows[-1].value
    scale = 1.0
    if q.relative:
        ref = q.reference if q.reference is not None else study.reference
        scale = abs(ref) if ref is not None and math.isfinite(ref) and ref != 0 else abs(own)
    spread = max((abs(v - own) for v in values), default=math.nan) if all(map(math.isfinite, values)) else math.nan
    return NoiseFloor(dx, seeds, spread / scale if scale > 0 else math.nan)


def _fmt(v: float, spec: str = ".3g") -> str:
    return "n/a" if not math.isfinite(v) else format(v, spec)


def write_summary(studies: Sequence[ConvergenceStudy], path: str | Path, *, quick: bool = False,
                  total_s: float | None = None, descriptions: dict[str, str] | None = None,
                  floors: dict[str, NoiseFloor] | None = None, limits: dict[str, str] | None = None) -> Path:
    """A short markdown report: per study its reference, error definition, errors, order.

    Parameters
    ----------
    studies : sequence of ConvergenceStudy
    path : str or Path
        The ``.md`` file to write.
    quick : bool
        Say that the quick set ran.
    total_s : float, optional
        Total wall time, s.
    descriptions : dict, optional
        One line per study name, describing its case.
    floors : dict, optional
        The noise floor per study name (the scatter between seeds at the finest dx).
    limits : dict, optional
        Per study name, why its error may stop falling above the floor.
    """
    descriptions, floors, limits = descriptions or {}, floors or {}, limits or {}
    lines = [f"# picin validate{' --quick' if quick else ''}", ""]
    # Studies of one case share its runs (sloshing: period and amplitude): count each run once.
    runs = {(s.case.split("/")[0], r.dx): r.wall_s for s in studies for r in s.rows}
    if total_s is not None:
        lines.append(f"Elapsed {total_s:.0f} s; the {len(runs)} runs took {sum(runs.values()):.0f} s of wall "
                     "time between them. ")
    lines += ["Errors are measured against the reference each study names: an analytic value, "
              "or the Richardson extrapolate of the three finest runs (with their observed order); "
              "where those do not converge monotonically there is no extrapolate, no error and no order. "
              "The noise floor is the largest difference of the finest run's value from the same run at "
              "other jitter seeds: an error within it cannot be told from the particles' noise. Where an "
              "error rises above the floor, the report says what stops it, or that it is not traced.", ""]
    lines += ["| case | reference | dx (m) | error | noise floor | falls at each refinement | observed order | wall time (s) |",
              "|---|---|---|---|---|---|---|---|"]
    for s in studies:
        dx = ", ".join(f"{d:.4g}" for d in s.dxs)
        err = ", ".join(_fmt(e) for e in s.errors)
        wall = ", ".join(f"{r.wall_s:.1f}" for r in s.rows)
        floor = floors.get(s.case)
        falls = falls_verdict(s.errors, floor, limits.get(s.case, ""), s.values)
        level = _fmt(floor.error, ".2g") if floor is not None else "n/a"
        lines.append(f"| {s.case} | {s.reference_kind} | {dx} | {err} | {level} | {falls} | {_fmt(s.order, '.2f')} | {wall} |")
    lines.append("")
    for s in studies:
        lines += [f"## {s.case}", ""]
        if s.case in descriptions:
            lines += [descriptions[s.case], ""]
        ref = (f"{s.reference:.6g} ({s.reference_kind})" if s.reference_kind != "none"
               else "none (the runs did not converge monotonically)")
        lines += [f"- reference: {ref}", f"- error: {s.error_definition}", f"- {s.note}"]
        if s.case in floors:
            f = floors[s.case]
            lines.append(f"- noise floor: {_fmt(f.error, '.3g')}, the largest difference from seeds "
                         f"{', '.join(map(str, f.seeds))} at dx = {f.dx:.4g} m")
        if s.richardson is not None and s.reference_kind == "analytic" and s.richardson.kind == "monotone":
            lines.append(f"- Richardson extrapolate of the values: {s.richardson.extrapolate:.6g}")
        comp = s.rows[0].comparison_definition if s.rows else ""
        lines += ["", "| dx (m) | value | signed error | local order | wall (s) | steps | particles"
                  + (" | beside: " + comp if comp else "") + " |",
                  "|---|---|---|---|---|---|---|" + ("---|" if comp else "")]
        for i, r in enumerate(s.rows):
            # log(e_{i-1} / e_i) / log(dx_{i-1} / dx_i): the order between this run and the coarser one
            prev = s.rows[i - 1] if i else None
            local = (math.log(prev.error / r.error) / math.log(prev.dx / r.dx)
                     if prev is not None and prev.error > 0 and r.error > 0 else float("nan"))
            cells = [f"{r.dx:.4g}", _fmt(r.value, ".6g"), _fmt(r.signed_error, "+.3g"), _fmt(local, ".2f"),
                     f"{r.wall_s:.1f}", str(r.steps), str(r.particles)]
            if comp:
                cells.append(_fmt(r.comparison_difference, "+.3g"))
            lines.append("| " + " | ".join(cells) + " |")
            if r.status != "ok":
                lines.append(f"|  | run: {r.status} | | | | | |" + (" |" if comp else ""))
        lines.append("")
    p = Path(path)
    p.write_text("\n".join(lines), encoding="utf-8")
    return p
