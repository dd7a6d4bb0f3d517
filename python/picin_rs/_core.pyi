"""Type stub of the compiled core, built from ``rust/src/bindings.rs`` by maturin."""


import os

import numpy as np
from numpy.typing import NDArray

__version__: str

class Simulation:
    """One simulation of a resolved scene (the JSON of :meth:`picin_rs.Scene.to_json`).

    Raises :class:`picin_rs.SceneError` on a bad scene; ``threads = 0`` uses all cores.
    """

    def __init__(self, scene_json: str, threads: int = 0) -> None: ...
    @staticmethod
    def restore(scene_json: str, path: str | os.PathLike[str],
                threads: int = 0) -> tuple[Simulation, str]:
        """Build the scene's simulation and continue it from the checkpoint at ``path``:
        (simulation, the metadata string stored with it). Raises
        :class:`picin_rs.errors.CheckpointError` for a damaged file or another scene."""
    def save_checkpoint(self, path: str | os.PathLike[str], meta: str) -> None:
        """Write the whole state to ``path`` atomically (temporary file, fsync, rename),
        with ``meta`` stored beside it."""
    @property
    def dimension(self) -> int: ...
    @property
    def time(self) -> float:
        """Simulated time reached, s."""
    @property
    def steps(self) -> int: ...
    @property
    def last_dt(self) -> float:
        """Last step size, s (0 before the first step)."""
    @property
    def num_particles(self) -> int: ...
    @property
    def num_cells(self) -> int: ...
    def advance_to(self, t: float) -> None:
        """Step with adaptive dt until exactly ``t`` (s); raises :class:`picin_rs.UnstableError`."""
    def diagnostics(self) -> list[tuple[str, float]]:
        """``fluid.volume``, ``fluid.kinetic_energy``, ``fluid.x_max``, then ``<gauge>.surface``, ``<probe>.p``."""
    def phases(self) -> list[tuple[str, float]]:
        """Wall seconds spent per phase so far, as (phase, s) pairs in first-use order."""
    def particle_positions(self) -> NDArray[np.float64]:
        """(N, D) positions, m."""
    def particle_velocities(self) -> NDArray[np.float64]:
        """(N, D) velocities, m/s."""
    def grid_velocity_at_particles(self) -> NDArray[np.float64]:
        """(N, D) grid velocity at each particle from the last grid-to-particle transfer, m/s:
        the velocity that advects it; `particle_velocities()` less this is FLIP's unresolved part."""
    def particle_pressure(self) -> NDArray[np.float64]:
        """(N,) pressure at each particle, Pa relative to the air: multilinear in the cell
        pressures of the last projection, with ghost-fluid values in the air cells next to
        the liquid and solid cells left out (exact for still water above the lowest cell
        centres; held constant below them)."""
    def grid_shape(self) -> tuple[list[int], float, list[float]]:
        """(cells per axis, dx in m, lower corner in m) of the grid."""
    def cell_fields(self) -> list[tuple[str, NDArray[np.float64]]]:
        """Per cell (axis 0 fastest), (name, (cells,) array): ``pressure`` (Pa, 0 off the
        liquid), ``level_set`` (m, negative in the liquid), ``solid_fraction`` (taken by
        solids, paddles and bodies, 0 to 1), ``kind`` (0 air, 1 liquid: an unknown of the
        last solve, 2 solid: at least half solid)."""
    def body_outlines(self) -> list[tuple[str, NDArray[np.float64], NDArray[np.int64]]]:
        """Per body, at its present pose: (name, (M, D) vertices in m, (K, 3) triangles).
        2D: a closed counter-clockwise polygon and no triangles; 3D: outward triangles."""
    def solid_outlines(self) -> list[tuple[str, NDArray[np.float64], NDArray[np.int64]]]:
        """Per fixed solid, as the scene gives it: as :meth:`body_outlines`."""
    def pressure_system(
        self,
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """Last pressure system as full symmetric CSC: (indptr, indices, data, rhs)."""
    def time_pressure_solve(self, solver: str) -> list[tuple[str, float, int]]:
        """Re-solve the last pressure system with ``solver`` ("cholesky", "multigrid", "pcg"),
        timed in the core: (label, seconds, iterations) per timing."""

def checkpoint_info(path: str | os.PathLike[str]) -> tuple[int, str, str]:
    """Check a checkpoint file (header, length, hash): (dimension, resolved scene JSON,
    metadata). Raises :class:`picin_rs.errors.CheckpointError` if it is damaged."""

def scene_keys() -> list[tuple[str, str, list[str]]]:
    """Each scene table by its path without entry selectors ("" the scene), parents
    first: "table" or "array" (of tables), and its keys."""

def check_scene(scene_json: str) -> None:
    """Check a resolved scene as the core does before building it (limits included);
    raises :class:`picin_rs.SceneError` naming the key."""
def second_order_harmonics(kind: str, depth: float, components: list[tuple[float, float]],
                           hinge: float = 0.0, g: float = 9.81,
                           ) -> list[tuple[float, tuple[float, float], tuple[float, float], tuple[float, float]]]:
    """Second-order wavemaker theory: per harmonic (omega, paddle, free, bound) as (re, im)."""
    ...
