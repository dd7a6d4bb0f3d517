"""picin: PIC/FLIP free-surface flow (the PICIN method) with a Rust core.

Examples
--------
>>> import picin_rs
>>> scene = picin_rs.load_scene("cases/dam_break_2d.toml", ["simulation.dx=0.02"])  # doctest: +SKIP
>>> result = picin_rs.run(scene, "runs/dam_break")  # doctest: +SKIP
>>> result.timeseries["fluid.x_max"]  # doctest: +SKIP
>>> result.to_pandas()  # doctest: +SKIP
>>> picin_rs.sweep("cases/dam_break_2d.toml", "runs/sweep",
...                vary={"simulation.transfer": ["flip", "apic"]})  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

from .errors import CheckpointError, PicinError, SceneError, UnstableError
from .outputs import RunResult, read_run
from .run import resume, run
from .scene import Scene, load_scene, scene_defaults, scene_limits
from .sweep import sweep

__all__ = [
    "PicinError", "SceneError", "UnstableError", "CheckpointError",
    "Scene", "load_scene", "scene_defaults", "scene_limits", "run", "resume", "RunResult", "read_run", "sweep", "__version__",
]


def _version() -> str:
    # The core's version is the one runs record; fall back to the installed metadata
    # where the extension is not built (the package imports; nothing loads or runs).
    try:
        from ._core import __version__ as v
        return str(v)
    except ImportError:
        pass
    try:
        from importlib.metadata import PackageNotFoundError, version
        return version("picin_rs")
    except (ImportError, PackageNotFoundError):
        return "0+unknown"


def __getattr__(name: str) -> Any:
    # Lazy: the version is looked up when asked for.
    if name == "__version__":
        return _version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
