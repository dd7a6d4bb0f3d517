"""Pictures of a run: particle snapshots coloured by pressure, body and gauge time series,
and an animation (``picin plot DIR`` makes the standard set).

matplotlib is imported inside the functions (``pip install picin_rs[plot]``); snapshots
and animations read the frames of a run made with ``output.frames = true``.

Examples
--------
>>> from picin_rs import plot
>>> fig = plot.snapshot("runs/caisson", t=6.0, vmax=4.0)  # doctest: +SKIP
>>> fig.savefig("caisson.png", dpi=150)  # doctest: +SKIP
>>> plot.plot_run("runs/caisson")  # doctest: +SKIP
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PicinError
from .frames import Frame, frame_times, read_frame, read_solids
from .outputs import SCENE_FILE, TIMESERIES_FILE, RunResult, read_run
from .scene import Scene

__all__ = ["snapshot", "body_timeseries", "gauges", "fluid_timeseries", "sea_spectrum",
           "animation", "plot_run", "spheric2_comparison"]

#: Figure width, inches.
WIDTH = 9.0


def _pyplot() -> Any:
    try:
        import matplotlib
        matplotlib.use("Agg", force=False)  # no display needed; a no-op where one is set
        import matplotlib.pyplot as plt
    except ImportError:
        raise PicinError("plotting needs matplotlib: pip install picin_rs[plot]") from None
    return plt


def _load(run_dir: str | Path) -> RunResult:
    d = Path(run_dir)
    if not d.is_dir():
        raise PicinError(f"{d}: no such run folder")
    if not (d / TIMESERIES_FILE).is_file() or not (d / SCENE_FILE).is_file():
        raise PicinError(f"{d}: not a run folder (no {TIMESERIES_FILE} or {SCENE_FILE}; "
                         "make one with 'picin run SCENE --out DIR')")
    r = read_run(d)
    if not r.timeseries or len(r.timeseries.get("t", [])) == 0:
        raise PicinError(f"{d / TIMESERIES_FILE}: no rows")
    return r


def _scene(run: RunResult) -> Scene:
    if run.scene is None:  # _load checked that scene.toml exists
        raise PicinError(f"{run.out}: no {SCENE_FILE}")
    return run.scene


def _names(scene: Any, section: str) -> list[str]:
    return [e["name"] for e in scene.data.get(section, [])]


def _default_vmax(scene: Any) -> float:
    """rho |g| h of the deepest initial water, kPa: the bed pressure of still water."""
    d = scene.data
    dim = d["simulation"]["dimension"]
    floor = d["domain"]["min"][dim - 1]
    top = floor
    for r in d["fluid"]["region"]:
        if "box" in r:
            top = max(top, r["box"]["max"][dim - 1])
        elif "polygon" in r:
            top = max(top, max(v[dim - 1] for v in r["polygon"]))
    g = float(np.linalg.norm(d["domain"]["gravity"]))
    return max(d["fluid"]["density"] * g * (top - floor) / 1000.0, 1e-3)


class _Drawing:
    """One snapshot's artists on an axis, updatable frame by frame (for the animation)."""

    def __init__(self, ax: Any, run: RunResult, frame: Frame, vmin: float, vmax: float,
                 y_slice: float | None, cmap: str, xlim: tuple[float, float] | None = None,
                 zlim: tuple[float, float] | None = None) -> None:
        from matplotlib.collections import PolyCollection
        scene = _scene(run)
        self.ax, self.scene = ax, scene
        s = scene.data
        self.dim = s["simulation"]["dimension"]
        dx = s["simulation"]["dx"]
        lo, hi = s["domain"]["min"], s["domain"]["max"]
        if self.dim == 3:
            self.y_mid = 0.5 * (lo[1] + hi[1]) if y_slice is None else y_slice
            self.half = dx  # a slab two cells thick
        self.x0 = lo[0]
        xlim = (lo[0], hi[0]) if xlim is None else xlim
        ax.set_xlim(*xlim)
        ax.set_ylim(*((lo[-1], hi[-1]) if zlim is None else zlim))
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        # Marker area from the particle spacing in points (data width -> figure points).
        fig = ax.figure
        width_pt = fig.get_figwidth() * 72 * ax.get_position().width
        spacing = dx / s["simulation"]["particles_per_cell"] ** (1 / self.dim)
        self.size = max((1.6 * spacing * width_pt / (xlim[1] - xlim[0])) ** 2, 0.05)
        xz, p = self._select(frame)
        self.scatter = ax.scatter(xz[:, 0], xz[:, 1], c=p / 1000.0, s=self.size, cmap=cmap,
                                  vmin=vmin, vmax=vmax, linewidths=0, rasterized=True)
        cb = fig.colorbar(self.scatter, ax=ax, shrink=0.8, pad=0.02)
        cb.set_label("pressure (kPa)")
        for verts, tris in read_solids(run.out) if run.out else []:
            ax.add_collection(PolyCollection(self._polys(verts, tris), facecolors="0.55",
                                             edgecolors="0.3", linewidths=0.6, zorder=3))
        # 3D silhouettes are many projected triangles: no edges, or the mesh shows.
        self.parts = PolyCollection([], facecolors="0.25",
                                    edgecolors="k" if self.dim == 2 else "face",
                                    linewidths=0.8 if self.dim == 2 else 0.3, zorder=4)
        ax.add_collection(self.parts)
        self.lines: list[Any] = []
        self.title = ax.set_title("")
        self._parts(frame)
        self._title(frame)

    def _select(self, frame: Frame) -> tuple[np.ndarray, np.ndarray]:
        pts, p = frame.positions, frame.pressure
        if self.dim == 3:
            keep = np.abs(pts[:, 1] - self.y_mid) <= self.half
            pts, p = pts[keep], p[keep]
        return pts[:, [0, 2]], p

    def _polys(self, verts: np.ndarray, tris: np.ndarray) -> list[np.ndarray]:
        xz = verts[:, [0, 2]]
        if len(tris):  # 3D: the projected triangles fill the side-view silhouette
            return [xz[t] for t in tris]
        return [xz]

    def _parts(self, frame: Frame) -> None:
        for ln in self.lines:
            ln.remove()
        self.lines = []
        polys = []
        n_bodies = len(self.scene.data.get("body", []))
        for k, (verts, tris) in enumerate(frame.bodies):
            if k >= n_bodies and self.dim == 2:  # a paddle's face, the tank behind it solid
                (ln,) = self.ax.plot(verts[:, 0], verts[:, 2], color="k", lw=1.5, zorder=4)
                back = np.array([*verts[:, [0, 2]], [self.x0, verts[-1, 2]],
                                 [self.x0, verts[0, 2]]])
                (fill,) = self.ax.fill(back[:, 0], back[:, 1], color="0.8", zorder=3)
                self.lines += [ln, fill]
            else:
                polys.extend(self._polys(verts, tris))
        self.parts.set_verts(polys)

    def _title(self, frame: Frame) -> None:
        where = f", slab |y - {self.y_mid:.3g}| <= {self.half:.3g} m" if self.dim == 3 else ""
        self.title.set_text(f"t = {frame.t:.2f} s{where}")

    def update(self, frame: Frame) -> list[Any]:
        xz, p = self._select(frame)
        self.scatter.set_offsets(xz)
        self.scatter.set_array(p / 1000.0)
        self._parts(frame)
        self._title(frame)
        return [self.scatter, self.parts, self.title, *self.lines]


def _figure(run: RunResult, xlim: tuple[float, float] | None = None,
            zlim: tuple[float, float] | None = None) -> tuple[Any, Any]:
    plt = _pyplot()
    s = _scene(run).data
    lo, hi = s["domain"]["min"], s["domain"]["max"]
    (x0, x1), (z0, z1) = xlim or (lo[0], hi[0]), zlim or (lo[-1], hi[-1])
    if not (x1 > x0 and z1 > z0):
        raise PicinError(f"xlim {xlim}, zlim {zlim}: each must be (low, high) with high > low")
    aspect = (z1 - z0) / (x1 - x0)
    fig, ax = plt.subplots(figsize=(WIDTH, max(1.8, min(WIDTH, WIDTH * aspect * 0.85 + 1.0))),
                           layout="constrained")
    return fig, ax


def snapshot(run_dir: str | Path, t: float | None = None, *, vmin: float = 0.0,
             vmax: float | None = None, y_slice: float | None = None, cmap: str = "viridis",
             xlim: tuple[float, float] | None = None, zlim: tuple[float, float] | None = None,
             ax: Any = None) -> Any:
    """The particles of one frame coloured by pressure, with solids, bodies and paddles.

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder, made with ``output.frames = true``.
    t : float, optional
        Simulated time, s: the nearest frame. Default: the last.
    vmin, vmax : float
        Colour scale, kPa. ``vmax`` defaults to rho |g| h of the deepest initial water
        (the caisson: 4.2 kPa; the paper's Figure 2 uses 0 to 4 kPa).
    y_slice : float, optional
        3D only: the particles within two cells (``|y - y_slice| <= dx``) are drawn, in
        side view (x-z); default the middle of the tank. Bodies are drawn as their
        side-view silhouette.
    cmap : str
        A matplotlib colour map.
    xlim, zlim : (float, float), optional
        The window drawn, m; default the whole tank.
    ax : matplotlib Axes, optional
        Draw into it; by default a new figure sized to the tank.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> snapshot("runs/caisson", t=6.0, vmax=4.0).savefig("caisson.png")  # doctest: +SKIP
    """
    run = _load(run_dir)
    frame = read_frame(run_dir, t=t)
    if ax is None:
        _, ax = _figure(run, xlim, zlim)
    vmax = _default_vmax(_scene(run)) if vmax is None else vmax
    _Drawing(ax, run, frame, vmin, vmax, y_slice, cmap, xlim, zlim)
    return ax.figure


def _series_figure(rows: int) -> tuple[Any, Any]:
    plt = _pyplot()
    fig, axes = plt.subplots(rows, 1, figsize=(WIDTH, 2.6 * rows), sharex=True,
                             layout="constrained", squeeze=False)
    return fig, axes[:, 0]


def body_timeseries(run_dir: str | Path) -> Any:
    """Displacement and fluid force of each body against time (the paper's Figure 3).

    Displacements are from the initial centroid (m; 2D also the angle, rad, on the right
    axis); forces are the fluid's on the body (N per m of width in 2D, N in 3D), with the
    friction force where the body has friction.

    Returns
    -------
    matplotlib.figure.Figure or None
        None when the scene has no body.

    Examples
    --------
    >>> body_timeseries("runs/caisson").savefig("caisson_bodies.png")  # doctest: +SKIP
    """
    run = _load(run_dir)
    bodies = _names(_scene(run), "body")
    if not bodies:
        return None
    ts = run.timeseries
    t = ts["t"]
    dim = _scene(run).data["simulation"]["dimension"]
    axes_names = ["x", "z"] if dim == 2 else ["x", "y", "z"]
    unit = "N/m" if dim == 2 else "N"
    fig, (ax_d, ax_f) = _series_figure(2)
    for b in bodies:
        for a in axes_names:
            col = ts.get(f"{b}.{a}")
            if col is not None:
                ax_d.plot(t, col - col[0], label=f"{b} {a} - {a}0")
            f = ts.get(f"{b}.f{a}")
            if f is not None:
                ax_f.plot(t, f, label=f"{b} F{a}")
        if f"{b}.friction" in ts:
            ax_f.plot(t, ts[f"{b}.friction"], "--", label=f"{b} friction")
        if dim == 2 and f"{b}.angle" in ts and np.ptp(ts[f"{b}.angle"]) > 0:
            ax_r = ax_d.twinx()
            ax_r.plot(t, ts[f"{b}.angle"], ":", color="0.3", label=f"{b} angle")
            ax_r.set_ylabel("angle (rad)")
    ax_d.set_ylabel("displacement (m)")
    ax_f.set_ylabel(f"fluid force ({unit})")
    ax_f.set_xlabel("t (s)")
    for ax in (ax_d, ax_f):
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", ncol=3)
    ax_d.set_title("bodies")
    return fig


def gauges(run_dir: str | Path) -> Any:
    """Free-surface gauges (elevation above the initial level, m) and pressure probes (kPa).

    Returns
    -------
    matplotlib.figure.Figure or None
        None when the scene has neither gauges nor probes.

    Examples
    --------
    >>> gauges("runs/wavemaker").savefig("gauges.png")  # doctest: +SKIP
    """
    run = _load(run_dir)
    ts = run.timeseries
    g = [n for n in _names(_scene(run), "gauge") if f"{n}.surface" in ts]
    p = [n for n in _names(_scene(run), "probe") if f"{n}.p" in ts]
    if not g and not p:
        return None
    fig, axes = _series_figure(int(bool(g)) + int(bool(p)))
    k = 0
    if g:
        for n in g:
            s = ts[f"{n}.surface"]
            axes[k].plot(ts["t"], s - s[0], label=f"{n} (z0 = {s[0]:.3f} m)")
        axes[k].set_ylabel("surface elevation (m)")
        k += 1
    if p:
        for n in p:
            axes[k].plot(ts["t"], ts[f"{n}.p"] / 1000.0, label=n)
        axes[k].set_ylabel("pressure (kPa)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", ncol=4)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("gauges and probes")
    return fig


def sea_spectrum(run_dir: str | Path, t_start: float | None = None) -> Any:
    """Measured spectrum at each gauge against the paddle's target, for a run whose
    paddle makes an irregular sea (``paddle.P.wave.spectrum``).

    The record analysed is the last repeat period 1/df of the sea (df the spacing
    of its components) from ``t_start`` on, as one boxcar periodogram: over exactly
    a repeat period the components fall on the bins. A record shorter than that
    (from ``t_start``, default the end of the ramp) is analysed by Welch with Hann
    segments of half its length. Hm0 and Tp are over the sea's band.

    Returns
    -------
    matplotlib.figure.Figure or None
        None when the paddle makes no sea or the scene has no gauge.

    Examples
    --------
    >>> sea_spectrum("runs/irregular_waves").savefig("spectrum.png")  # doctest: +SKIP
    """
    from .analysis import jonswap_spectrum, spectral_parameters, wave_spectrum

    run = _load(run_dir)
    scene = _scene(run)
    paddles = scene.data.get("paddle", [])
    wave = paddles[0].get("wave") if paddles else None
    gauges_ = [n for n in _names(scene, "gauge") if f"{n}.surface" in run.timeseries]
    if not wave or "spectrum" not in wave or not gauges_:
        return None
    hs, tp = wave["hs"], wave["tp"]
    gamma = wave.get("gamma", 1.0)
    f_min, f_max = wave["f_min"], wave["f_max"]
    df = (f_max - f_min) / wave["components"]
    ts = run.timeseries
    t = ts["t"]
    start = paddles[0].get("ramp", 0.0) if t_start is None else t_start
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(WIDTH, 4.5))
    fine = np.linspace(0.5 * f_min, 1.2 * f_max, 800)
    target = jonswap_spectrum(fine, hs, tp, gamma, f_min=f_min, f_max=f_max, df=df)
    ax.plot(fine, target, "k-", lw=2, label=f"target {wave['spectrum']} (Hm0 {hs:g} m, Tp {tp:g} s)")
    for n in gauges_:
        eta = ts[f"{n}.surface"]
        if t[-1] - start >= 1.0 / df - 1e-9:
            m = t >= t[-1] - 1.0 / df + 0.5 * (t[1] - t[0])
            f, S = wave_spectrum(t[m], eta[m], window="boxcar")
        else:
            m = t >= start
            f, S = wave_spectrum(t[m], eta[m], segment=0.5 * (t[m][-1] - t[m][0]))
        p = spectral_parameters(f, S, f_min=f_min - 1e-9, f_max=f_max)
        ax.plot(f, S, label=f"{n}: Hm0 {p.hm0:.4f} m ({p.hm0 / hs - 1:+.1%}), Tp {p.tp:.3f} s ({p.tp / tp - 1:+.1%})")
    ax.set_xlim(0, 1.2 * f_max)
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel("S (m$^2$/Hz)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("sea spectrum: measured at the gauges against the paddle's target")
    return fig


def spheric2_comparison(runs: Sequence[tuple[str, RunResult]], out: str | Path, *,
                        gauges: Sequence[str] = ("H2", "H4"), probes: Sequence[str] = ("P1", "P3", "P5", "P7"),
                        t_end: float | None = None) -> Path:
    """Computed against measured for SPHERIC benchmark 2 (Kleefsman et al. 2005), the
    quantities the benchmark asks for: water heights (m) at H2 and H4 and pressures
    (kPa) at P1, P3, P5 and P7, one panel each.

    Parameters
    ----------
    runs : sequence of (label, RunResult)
        Runs of ``cases/kleefsman_3d.toml`` (e.g. one per cell size).
    out : str or Path
        The PNG to write.
    gauges, probes : sequence of str
        Which of H1-H4 and P1-P8 to draw.
    t_end : float, optional
        Right end of the time axis, s (default: the longest run's).

    Returns
    -------
    Path
        ``out``.

    Examples
    --------
    >>> spheric2_comparison([("dx = 0.05 m", read_run("runs/kl"))], "kl.png")  # doctest: +SKIP
    """
    from .analysis import load_spheric2

    plt = _pyplot()
    rec = load_spheric2()
    end = t_end if t_end is not None else max(float(r.timeseries["t"][-1]) for _, r in runs)
    panels = [(g, f"{g}.surface", 1.0, "water height (m)") for g in gauges]
    panels += [(p, f"{p}.p", 1e-3, "pressure (kPa)") for p in probes]
    fig, axes = plt.subplots(len(panels), 1, figsize=(WIDTH, 2.2 * len(panels)), sharex=True,
                             layout="constrained", squeeze=False)
    keep = rec["t"] <= end
    for ax, (name, column, scale, unit) in zip(axes[:, 0], panels):
        ax.plot(rec["t"][keep], rec[name][keep] * scale, color="0.2", lw=0.8, label=f"{name} measured")
        for label, r in runs:
            ts = r.timeseries
            if column in ts:
                ax.plot(ts["t"], ts[column] * scale, lw=1.2, label=f"{name} {label}")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", ncol=3)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title("SPHERIC benchmark 2: computed against measured (Kleefsman et al. 2005)")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def fluid_timeseries(run_dir: str | Path) -> Any:
    """Liquid volume (relative change), kinetic energy (J, per m in 2D) and surge front (m).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> fluid_timeseries("runs/dam_break").savefig("fluid.png")  # doctest: +SKIP
    """
    run = _load(run_dir)
    ts = run.timeseries
    fig, axes = _series_figure(3)
    v = ts["fluid.volume"]
    axes[0].plot(ts["t"], 100.0 * (v / v[0] - 1.0) if v[0] else v)
    axes[0].set_ylabel("volume change (%)")
    axes[1].plot(ts["t"], ts["fluid.kinetic_energy"])
    axes[1].set_ylabel("kinetic energy (J)" if _scene(run).data["simulation"]["dimension"] == 3
                       else "kinetic energy (J/m)")
    axes[2].plot(ts["t"], ts["fluid.x_max"])
    axes[2].set_ylabel("front x_max (m)")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("fluid")
    return fig


def animation(run_dir: str | Path, out: str | Path, *, fps: int = 10,
              max_frames: int = 120, vmin: float = 0.0, vmax: float | None = None,
              y_slice: float | None = None, dpi: int = 80) -> Path:
    """An animation of a run's frames, as GIF (Pillow) or MP4 (ffmpeg).

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder, made with ``output.frames = true``.
    out : str or Path
        The file to write; ``.gif`` or ``.mp4`` (needs ffmpeg on the PATH).
    fps : int
        Frames per second of the animation.
    max_frames : int
        At most this many frames, evenly spaced over the run (keeps a GIF small).
    vmin, vmax, y_slice
        As for :func:`snapshot` (kPa; m).
    dpi : int
        Resolution.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    PicinError
        No frames, an unknown suffix, or MP4 without ffmpeg.

    Examples
    --------
    >>> animation("runs/caisson", "caisson.gif", fps=15)  # doctest: +SKIP
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise PicinError(f"{out}: the animation must be a .gif or an .mp4 file")
    plt = _pyplot()
    from matplotlib import animation as anim
    if suffix == ".mp4" and not (anim.writers.is_available("ffmpeg") and shutil.which("ffmpeg")):
        raise PicinError(f"{out}: MP4 needs ffmpeg on the PATH; write a .gif instead")
    run = _load(run_dir)
    times = frame_times(run_dir)
    if max_frames < 1:
        raise PicinError(f"max_frames: must be >= 1, got {max_frames}")
    pick = np.unique(np.linspace(0, len(times) - 1, min(len(times), max_frames)).round()
                     .astype(int))
    fig, ax = _figure(run)
    vmax = _default_vmax(_scene(run)) if vmax is None else vmax
    drawing = _Drawing(ax, run, read_frame(run_dir, index=int(pick[0])), vmin, vmax, y_slice,
                       "viridis")

    def draw(i: int) -> list[Any]:
        return drawing.update(read_frame(run_dir, index=int(i)))

    movie = anim.FuncAnimation(fig, draw, frames=list(pick), blit=False)
    writer = anim.PillowWriter(fps=fps) if suffix == ".gif" else anim.FFMpegWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    movie.save(out, writer=writer, dpi=dpi)
    plt.close(fig)
    return out


_animation = animation  # plot_run's `animation` argument hides the function's name


def plot_run(run_dir: str | Path, out: str | Path | None = None, *, animation: bool = True) -> list[Path]:
    """The standard pictures of a run.

    ``fluid.png`` always; ``bodies.png`` with bodies; ``gauges.png`` with gauges or
    probes; ``spectrum.png`` when the paddle makes an irregular sea; with frames also ``snapshot.png`` (the last frame) and ``animation.gif``
    (``animation.mp4`` too when ffmpeg is installed).

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder.
    out : str or Path, optional
        Folder for the pictures (created); default ``run_dir/plots``.
    animation : bool
        Draw ``animation.gif`` (and ``.mp4``); False skips them, the slow part.

    Returns
    -------
    list of Path
        The files written.

    Examples
    --------
    >>> plot_run("runs/caisson")  # doctest: +SKIP
    [PosixPath('runs/caisson/plots/fluid.png'), ...]
    """
    plt = _pyplot()
    _load(run_dir)  # a clear error before anything is created
    folder = Path(run_dir) / "plots" if out is None else Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(fig: Any, name: str) -> None:
        if fig is None:
            return
        path = folder / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    save(fluid_timeseries(run_dir), "fluid.png")
    save(body_timeseries(run_dir), "bodies.png")
    save(gauges(run_dir), "gauges.png")
    save(sea_spectrum(run_dir), "spectrum.png")
    if has_frames(run_dir):
        save(snapshot(run_dir), "snapshot.png")
    if has_frames(run_dir) and animation:
        written.append(_animation(run_dir, folder / "animation.gif"))
        from matplotlib import animation as anim
        if anim.writers.is_available("ffmpeg") and shutil.which("ffmpeg"):
            written.append(_animation(run_dir, folder / "animation.mp4", dpi=110))
    return written


def has_frames(run_dir: str | Path) -> bool:
    """True if the run folder holds frames (``frames/particles.pvd`` with one or more)."""
    try:
        return len(frame_times(run_dir)) > 0
    except PicinError:
        return False

