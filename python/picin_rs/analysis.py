"""Small analysis helpers for time series and the validation references."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "zero_crossing_period",
    "oscillation_amplitudes",
    "front_position_dimensionless",
    "validation_dir",
    "load_reference",
]


def _upward_crossings(t: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Times (linear interpolation) and left sample indices where ``y - mean(y)`` goes up through 0."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be 1D arrays of one length, got {t.shape} and {y.shape}")
    y0 = y - y.mean()
    i = np.flatnonzero((y0[:-1] < 0) & (y0[1:] >= 0))
    tc = t[i] + (t[i + 1] - t[i]) * (-y0[i]) / (y0[i + 1] - y0[i])
    return tc, i


def zero_crossing_period(t: ArrayLike, y: ArrayLike) -> float:
    """Mean period of an oscillation from its upward zero crossings, s.

    Parameters
    ----------
    t : array_like
        Times, s, increasing.
    y : array_like
        The signal (e.g. a gauge's surface height, m); crossings are of ``y - mean(y)``,
        located by linear interpolation between samples.

    Returns
    -------
    float
        (last crossing - first crossing) / (number of crossings - 1).

    Raises
    ------
    ValueError
        Fewer than two upward crossings.

    Examples
    --------
    >>> t = np.linspace(0, 10, 2001)
    >>> round(zero_crossing_period(t, np.sin(2 * np.pi * t / 1.25)), 6)
    1.25
    """
    tc, _ = _upward_crossings(t, y)
    if len(tc) < 2:
        raise ValueError(f"need at least 2 upward zero crossings, found {len(tc)}")
    return float((tc[-1] - tc[0]) / (len(tc) - 1))


def oscillation_amplitudes(t: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """Amplitude of each full period: half the crest-to-trough height, in the units of ``y``.

    A period runs from one upward zero crossing of ``y - mean(y)`` to the next; the
    crest and trough are the largest and smallest samples in it.

    Examples
    --------
    >>> t = np.linspace(0, 10, 2001)
    >>> np.round(oscillation_amplitudes(t, 0.02 * np.sin(2 * np.pi * t)), 4)[:3]
    array([0.02, 0.02, 0.02])
    """
    y = np.asarray(y, dtype=float)
    _, i = _upward_crossings(t, y)
    return np.array([0.5 * (np.ptp(y[a + 1 : b + 1])) for a, b in zip(i[:-1], i[1:])], dtype=float)


def front_position_dimensionless(
    t: ArrayLike, x_max: ArrayLike, a: float, g: float = 9.81, *, x_wall: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Surge front of a dam break in Martin & Moyce's (1952) scaling.

    Parameters
    ----------
    t : array_like
        Times, s.
    x_max : array_like
        Front position (the ``fluid.x_max`` column), m.
    a : float
        Width of the initial column, m.
    g : float
        Magnitude of gravity, m/s^2.
    x_wall : float
        x of the wall behind the column, m (the front is measured from it).

    Returns
    -------
    T, Z : ndarray
        ``T = t sqrt(2 g / a)`` and ``Z = (x_max - x_wall) / a``.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x_max, dtype=float)
    return t * np.sqrt(2.0 * abs(g) / a), (x - x_wall) / a


def validation_dir() -> Path:
    """The folder of reference results, ``shared/validation``.

    ``$PICIN_VALIDATION_DIR`` if set; else the first ``shared/validation`` found
    walking up from this package and from the working directory (which finds a
    ``shared/`` beside the checkout, as CI has it).
    """
    env = os.environ.get("PICIN_VALIDATION_DIR")
    if env:
        return Path(env)
    for start in (Path(__file__).resolve().parent, Path.cwd().resolve()):
        for d in (start, *start.parents):
            cand = d / "shared" / "validation"
            if cand.is_dir():
                return cand
    raise FileNotFoundError("no shared/validation folder found; set PICIN_VALIDATION_DIR")


def load_reference(name: str) -> dict[str, NDArray[np.float64]]:
    """Read a reference CSV from ``shared/validation`` (lines starting with ``#`` are comments).

    Parameters
    ----------
    name : str
        File name, with or without ``.csv``, e.g. ``"martin_moyce_1952_n2_2"``.

    Returns
    -------
    dict of str to ndarray
        One float array per column, named by the header line.

    Examples
    --------
    >>> ref = load_reference("martin_moyce_1952_n2_2")  # doctest: +SKIP
    >>> ref["T"][:2], ref["Z"][:2]  # doctest: +SKIP
    """
    path = validation_dir() / (name if name.endswith(".csv") else name + ".csv")
    lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    header = [h.strip() for h in lines[0].split(",")]
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]], dtype=float)
    data = data.reshape(len(lines) - 1, len(header))
    return {h: data[:, i] for i, h in enumerate(header)}
