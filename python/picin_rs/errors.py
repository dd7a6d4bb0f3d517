"""The picin exception tree.

The compiled core (``picin_rs._core``) imports this module and raises these very
classes, so ``except picin_rs.SceneError`` catches a bad scene whichever side
found it.
"""

from __future__ import annotations

__all__ = ["PicinError", "SceneError", "UnstableError", "CheckpointError"]


class PicinError(Exception):
    """Base of every error picin raises (a panic in the core arrives as this)."""


class SceneError(PicinError):
    """A scene is invalid; the message is one line that starts with the dotted key path."""


class UnstableError(PicinError):
    """A run blew up; the simulation state is left as it was when the core stopped."""


class CheckpointError(PicinError):
    """A checkpoint cannot be written or read, is damaged, or belongs to another scene."""
