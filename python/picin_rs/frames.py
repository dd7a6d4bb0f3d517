"""Snapshots of a run for ParaView and for :mod:`picin_rs.plot` (``output.frames = true``).

At every row of ``timeseries.csv`` the run writes into ``DIR/frames/``, through meshio,
VTK XML unstructured grids (``.vtu``, zlib-compressed, float32):

- ``particles_NNNNNN.vtu``: one vertex per particle, with point data ``pressure`` (Pa,
  relative to the air), ``velocity`` (m/s, 3 components) and ``speed`` (m/s);
- ``grid_NNNNNN.vtu``: the cells (quads in 2D, hexahedra in 3D), with cell data
  ``pressure`` (Pa), ``level_set`` (m, negative in the liquid), ``solid_fraction`` and
  ``kind`` (0 air, 1 liquid, 2 solid);
- ``bodies_NNNNNN.vtu`` (when the scene has bodies or a paddle): each body's outline at
  its pose (2D: a polygon, 3D: triangles) and each paddle's face (a line in 2D, a quad in
  3D), with cell data ``part``: the body's index in the scene's ``[[body]]`` list, then
  the paddles' after them;
- ``solids.vtu`` (once, when the scene has solids): the fixed solids' outlines, ``part``
  their index in ``[[solid]]``;

and ``particles.pvd``, ``grid.pvd``, ``bodies.pvd``: collections with each frame's time,
rewritten after every frame, so ParaView (File > Open ``particles.pvd``) plays the run
even while it is still going. Coordinates are the scene's: a 2D run lies in the x-z plane
at y = 0 (in ParaView, view along +Y or -Y).

Examples
--------
>>> from picin_rs.frames import frame_times, read_frame
>>> times = frame_times("runs/caisson")  # doctest: +SKIP
>>> f = read_frame("runs/caisson", t=6.0)  # doctest: +SKIP
>>> f.positions.shape, f.pressure.max()  # doctest: +SKIP
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PicinError
from .scene import Scene

__all__ = ["FRAMES_DIR", "FrameWriter", "Frame", "frame_times", "read_frame", "read_solids",
           "paddle_face"]

#: Folder of the frames inside a run's output folder.
FRAMES_DIR = "frames"
#: Collections (``.pvd``) written, by the stem of their frame files.
COLLECTIONS = ("particles", "grid", "bodies")
#: meshio's compression of the .vtu arrays. zlib makes the caisson's frames 2.8 MB
#: instead of 8.7 MB but costs about 0.5 s of CPU per frame (on the worker thread);
#: None writes raw binary ten times faster.
COMPRESSION: str | None = "zlib"


def _meshio() -> Any:
    try:
        import meshio
    except ImportError:
        raise PicinError("output.frames needs meshio: pip install meshio") from None
    return meshio


def _to3(points: np.ndarray) -> np.ndarray:
    """(N, D) scene coordinates as (N, 3) VTK points; 2D (x, z) lies at y = 0."""
    points = np.asarray(points, dtype=np.float64)
    if points.shape[1] == 3:
        return points
    out = np.zeros((points.shape[0], 3))
    out[:, 0], out[:, 2] = points[:, 0], points[:, 1]
    return out


def paddle_face(paddle: dict[str, Any], displacement: float, domain_min: list[float],
                domain_max: list[float]) -> np.ndarray:
    """The water-side face of a paddle as a polyline in the x-z plane, m.

    Parameters
    ----------
    paddle : dict
        One resolved ``[[paddle]]`` entry (``kind``, ``x``, ``hinge_z``).
    displacement : float
        The ``P.x`` column: a piston's displacement from rest (m) or a flap's angle from
        the vertical (rad, positive with the top toward +x).
    domain_min, domain_max : list of float
        The tank's corners, m.

    Returns
    -------
    ndarray, shape (K, 2)
        Points (x, z) from the floor to the top of the tank; a flap bends at its hinge.

    Examples
    --------
    >>> paddle_face({"kind": "piston", "x": 0.2}, 0.05, [0.0, 0.0], [5.0, 1.0]).tolist()
    [[0.25, 0.0], [0.25, 1.0]]
    """
    z0, z1 = domain_min[-1], domain_max[-1]
    x0 = float(paddle["x"])
    if paddle["kind"] == "piston":
        return np.array([[x0 + displacement, z0], [x0 + displacement, z1]])
    hinge = paddle.get("hinge_z")
    hz = z0 if hinge is None else float(hinge)
    top = x0 + (z1 - hz) * math.tan(displacement)
    return np.array([[x0, z0], [x0, hz], [top, z1]])


def _write_pvd(path: Path, entries: list[tuple[float, str]]) -> None:
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=name)
    ET.indent(root)
    tmp = path.with_suffix(".pvd.tmp")
    ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    tmp.replace(path)  # atomic: ParaView never reads half a collection


class FrameWriter:
    """Writes one frame per output row into ``DIR/frames`` (see the module's docstring).

    Parameters
    ----------
    out_dir : Path
        The run's output folder; ``frames/`` is created in it, and frame files of an
        earlier run there are removed.
    scene : Scene
        The resolved scene that runs.
    sim : picin_rs._core.Simulation
        The simulation; its grid is read once here.
    resume_after : int or None
        A resumed run (:mod:`picin_rs.checkpoint`): keep the first ``resume_after``
        frames already in the folder, remove those after them, and number on from there.
    """

    def __init__(self, out_dir: Path, scene: Scene, sim: Any,
                 resume_after: int | None = None) -> None:
        self.meshio = _meshio()
        self.dir = Path(out_dir) / FRAMES_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        self.scene = scene
        self.dim = scene.data["simulation"]["dimension"]
        self.entries: dict[str, list[tuple[float, str]]] = {c: [] for c in COLLECTIONS}
        self.count = 0
        if resume_after is None:
            for old in [*self.dir.glob("*.vtu"), *self.dir.glob("*.pvd")]:
                old.unlink()
        else:
            self._keep_first(resume_after)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="picin-frames")
        self._pending: list[Future[None]] = []
        self._open_parts: set[int] = set()  # indices of parts drawn as open polylines
        self._grid_geometry(sim)
        self.has_parts = bool(scene.data.get("body") or scene.data.get("paddle"))
        solids = sim.solid_outlines() if scene.data.get("solid") else []
        if solids:
            self._write_parts(self.dir / "solids.vtu", [(v, t) for _, v, t in solids])

    def _keep_first(self, n: int) -> None:
        """Keep frames 0 to n - 1 and their collection entries; remove the rest."""
        for c in COLLECTIONS:
            pvd = self.dir / f"{c}.pvd"
            entries = _read_pvd(pvd) if pvd.is_file() else []
            if c == "particles" and len(entries) < n:
                raise PicinError(f"{pvd}: {len(entries)} frames, but the checkpoint was taken "
                                 f"after {n}")
            self.entries[c] = entries[:n]
            for _, name in entries[n:]:
                (self.dir / name).unlink(missing_ok=True)
            if pvd.is_file():
                _write_pvd(pvd, self.entries[c])
        for old in self.dir.glob("*_[0-9][0-9][0-9][0-9][0-9][0-9].vtu"):
            if int(old.stem.rsplit("_", 1)[1]) >= n:  # written after the last collection update
                old.unlink()
        self.count = n

    def flush(self) -> None:
        """Wait until every frame taken so far is on disk; raise the first error among them."""
        while self._pending:
            self._pending.pop(0).result()

    def _grid_geometry(self, sim: Any) -> None:
        n, dx, origin = sim.grid_shape()
        axes = [origin[a] + dx * np.arange(n[a] + 1) for a in range(self.dim)]
        nodes = np.stack([g.ravel(order="F") for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        self.grid_points = _to3(nodes).astype(np.float32)
        # Node (i, j[, k]) has index i + (n0 + 1) (j + (n1 + 1) k), as the cells (axis 0 fastest).
        cells = np.arange(int(np.prod(n)))
        idx = np.stack(np.unravel_index(cells, n, order="F"), axis=1)
        nd = np.array(n) + 1
        strides = np.cumprod(np.concatenate([[1], nd[:-1]]))

        def node(offset: tuple[int, ...]) -> np.ndarray:
            return ((idx + np.array(offset)) * strides).sum(axis=1)

        order: list[tuple[int, ...]]
        if self.dim == 2:
            order = [(0, 0), (1, 0), (1, 1), (0, 1)]
            self.grid_cells = [("quad", np.stack([node(o) for o in order], axis=1))]
        else:
            order = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                     (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]  # VTK_HEXAHEDRON
            self.grid_cells = [("hexahedron", np.stack([node(o) for o in order], axis=1))]

    def _write_parts(self, path: Path, parts: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Outlines as one cell block each (polygon, line or triangles), cell data ``part``."""
        points, blocks, part = [], [], []
        base = 0
        for k, (verts, tris) in enumerate(parts):
            verts = np.asarray(verts, dtype=float)
            tris = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
            if len(tris):
                cells = [("triangle", tris + base)]
            elif len(verts) < 3 or k in self._open_parts:
                # An open polyline (a 2D paddle's face): consecutive segments.
                seg = np.arange(base, base + len(verts) - 1)
                cells = [("line", np.stack([seg, seg + 1], axis=1))]
            else:
                cells = [("polygon", np.arange(base, base + len(verts))[None, :])]
            points.append(_to3(verts) if verts.shape[1] != 3 else verts)
            for c in cells:
                blocks.append(c)
                part.append(np.full(len(c[1]), k, dtype=np.int32))
            base += len(verts)
        pts = np.concatenate(points).astype(np.float32) if points else np.zeros((0, 3), np.float32)
        mesh = self.meshio.Mesh(pts, blocks, cell_data={"part": part})
        mesh.write(path, file_format="vtu", compression=COMPRESSION)

    def _paddle_parts(self, diag: dict[str, float]) -> list[tuple[np.ndarray, np.ndarray]]:
        d = self.scene.data["domain"]
        out = []
        for p in self.scene.data.get("paddle", []):
            face = paddle_face(p, diag.get(f"{p['name']}.x", 0.0), d["min"], d["max"])
            if self.dim == 2:
                out.append((face, np.zeros((0, 3))))
            else:
                y0, y1 = d["min"][1], d["max"][1]
                a, b = face[-2], face[-1]
                quad = np.array([[a[0], y0, a[1]], [b[0], y0, b[1]], [b[0], y1, b[1]],
                                 [a[0], y1, a[1]]])
                out.append((quad, np.array([[0, 1, 2], [0, 2, 3]])))
        return out

    def write(self, sim: Any, t: float, diag: dict[str, float]) -> None:
        """Take the frame of simulated time ``t`` (s) and write it in the background.

        The state is copied here (a few ms); compressing and writing the files, the
        slow part, runs on one worker thread while the solver goes on (zlib releases
        the GIL), frames in order. ``diag`` holds the row's diagnostics (for the
        paddles' ``P.x``). An error of an earlier frame is raised here or by
        :meth:`close`.
        """
        k = self.count
        pos, vel = sim.particle_positions(), sim.particle_velocities()
        particles = {"pressure": sim.particle_pressure().astype(np.float32),
                     "velocity": _to3(vel).astype(np.float32),
                     "speed": np.linalg.norm(vel, axis=1).astype(np.float32)}
        cells = {name: v.astype(np.int8 if name == "kind" else np.float32)
                 for name, v in sim.cell_fields()}
        parts = None
        if self.has_parts:
            bodies = [(v, tri) for _, v, tri in sim.body_outlines()]
            parts = (bodies, self._paddle_parts(diag))
        # At most two frames wait: memory stays bounded if the disk is slower than the run.
        while len(self._pending) >= 2:
            self._pending.pop(0).result()
        self._pending.append(self._pool.submit(self._write_files, k, t, _to3(pos), particles,
                                               cells, parts))
        self.count += 1

    def _write_files(self, k: int, t: float, pos: np.ndarray, particles: dict[str, np.ndarray],
                     cells: dict[str, np.ndarray], parts: Any) -> None:
        m = self.meshio
        names = {"particles": f"particles_{k:06d}.vtu", "grid": f"grid_{k:06d}.vtu",
                 "bodies": f"bodies_{k:06d}.vtu"}
        n = len(pos)
        mesh = m.Mesh(pos.astype(np.float32), [("vertex", np.arange(n, dtype=np.int64)[:, None])],
                      point_data=particles)
        mesh.write(self.dir / names["particles"], file_format="vtu", compression=COMPRESSION)
        grid = m.Mesh(self.grid_points, self.grid_cells,
                      cell_data={name: [v] for name, v in cells.items()})
        grid.write(self.dir / names["grid"], file_format="vtu", compression=COMPRESSION)
        written = ["particles", "grid"]
        if parts is not None:
            bodies, paddles = parts
            self._open_parts = set(range(len(bodies), len(bodies) + len(paddles)))
            self._write_parts(self.dir / names["bodies"], bodies + paddles)
            written.append("bodies")
        for c in written:
            self.entries[c].append((t, names[c]))
            _write_pvd(self.dir / f"{c}.pvd", self.entries[c])

    def close(self) -> None:
        """Wait for the frames still being written; raise the first error among them."""
        pending, self._pending = self._pending, []
        self._pool.shutdown(wait=True)
        for f in pending:
            f.result()

    def close_quietly(self) -> None:
        """Wait for the frames still being written, ignoring their errors (the run is
        already failing with its own)."""
        try:
            self.close()
        except Exception:  # noqa: BLE001 - the caller reports the first error
            pass


@dataclass
class Frame:
    """One frame read back.

    Attributes
    ----------
    t : float
        Simulated time, s.
    index : int
        Frame number (the row of ``timeseries.csv``).
    positions : ndarray, shape (N, 3)
        Particle positions, m (2D runs: y = 0).
    pressure : ndarray, shape (N,)
        Particle pressure, Pa relative to the air.
    velocity : ndarray, shape (N, 3)
        Particle velocity, m/s.
    bodies : list of (ndarray, ndarray)
        Per body, then per paddle: vertices (M, 3) in m and triangles (K, 3). In 2D there
        are no triangles: a body's vertices are its closed outline in order, a paddle's
        the open polyline of its face.
    """

    t: float
    index: int
    positions: np.ndarray
    pressure: np.ndarray
    velocity: np.ndarray
    bodies: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


def _frames_dir(run_dir: str | Path) -> Path:
    d = Path(run_dir) / FRAMES_DIR
    if not (d / "particles.pvd").is_file():
        raise PicinError(f"{run_dir}: no frames (run the scene with --set output.frames=true)")
    return d


def _read_pvd(path: Path) -> list[tuple[float, str]]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise PicinError(f"{path}: not a valid .pvd collection ({e})") from None
    return [(float(ds.get("timestep", "nan")), ds.get("file", ""))
            for ds in root.iter("DataSet")]


def frame_times(run_dir: str | Path) -> np.ndarray:
    """Times of a run's frames, s (from ``frames/particles.pvd``)."""
    return np.array([t for t, _ in _read_pvd(_frames_dir(run_dir) / "particles.pvd")])


def _parts(mesh: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    groups: dict[int, list[Any]] = {}
    part = mesh.cell_data.get("part", [np.arange(len(mesh.cells))])
    for block, p in zip(mesh.cells, part):
        groups.setdefault(int(p[0]), []).append(block)
    out = []
    for k in sorted(groups):
        blocks = groups[k]
        if blocks[0].type == "triangle":
            tris = np.concatenate([b.data for b in blocks])
            used = np.unique(tris)
            remap = np.full(len(mesh.points), -1, dtype=np.int64)
            remap[used] = np.arange(len(used))
            out.append((np.asarray(mesh.points[used], dtype=float), remap[tris]))
        elif blocks[0].type == "line":
            seg = blocks[0].data
            idx = np.concatenate([seg[:, 0], seg[-1:, 1]])
            out.append((np.asarray(mesh.points[idx], dtype=float), np.zeros((0, 3), np.int64)))
        else:
            idx = blocks[0].data[0]
            out.append((np.asarray(mesh.points[idx], dtype=float), np.zeros((0, 3), np.int64)))
    return out


def read_frame(run_dir: str | Path, t: float | None = None, index: int | None = None) -> Frame:
    """Read one frame of a run back.

    Parameters
    ----------
    run_dir : str or Path
        The run's output folder.
    t : float, optional
        Simulated time, s: the frame nearest to it. Default: the last frame.
    index : int, optional
        Frame number instead of a time (negative counts from the end).

    Returns
    -------
    Frame

    Raises
    ------
    PicinError
        The run has no frames, or a frame file cannot be read.

    Examples
    --------
    >>> read_frame("runs/dam_break", t=0.5).pressure.max()  # doctest: +SKIP
    """
    d = _frames_dir(run_dir)
    entries = _read_pvd(d / "particles.pvd")
    if not entries:
        raise PicinError(f"{d / 'particles.pvd'}: lists no frames")
    if index is None:
        times = np.array([e[0] for e in entries])
        index = len(entries) - 1 if t is None else int(np.argmin(np.abs(times - t)))
    elif not -len(entries) <= index < len(entries):
        raise PicinError(f"frame {index}: the run has {len(entries)} frames")
    index %= len(entries)
    m = _meshio()
    t_frame, name = entries[index]
    try:
        p = m.read(d / name)
        positions, pressure, velocity = p.points, p.point_data["pressure"], p.point_data["velocity"]
    except Exception as e:  # noqa: BLE001 - meshio raises ReadError, OSError, ValueError...
        # meshio writes a frame of no particle (a scene without water) but cannot read it back.
        if not _no_points(d / name):
            raise PicinError(f"{d / name}: cannot read ({e})") from None
        positions, pressure, velocity = np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3))
    bodies: list[tuple[np.ndarray, np.ndarray]] = []
    bodies_pvd = d / "bodies.pvd"
    if bodies_pvd.is_file():
        body_name = name.replace("particles_", "bodies_")
        if body_name in {f for _, f in _read_pvd(bodies_pvd)}:
            bodies = _parts(m.read(d / body_name))
    return Frame(t=t_frame, index=index, positions=np.asarray(positions, dtype=float),
                 pressure=np.asarray(pressure, dtype=float),
                 velocity=np.asarray(velocity, dtype=float), bodies=bodies)


def _no_points(path: Path) -> bool:
    """True for a .vtu file whose one piece holds no point."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.read(4096)
    except OSError:
        return False
    return re.search(r'<Piece\s+NumberOfPoints="0"', head) is not None


def read_solids(run_dir: str | Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The fixed solids' outlines of a run with frames (empty if it has none).

    Returns
    -------
    list of (ndarray, ndarray)
        Per solid: vertices (M, 3), m, and triangles (K, 3) (empty in 2D).
    """
    path = Path(run_dir) / FRAMES_DIR / "solids.vtu"
    if not path.is_file():
        return []
    return _parts(_meshio().read(path))
