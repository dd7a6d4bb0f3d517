"""A paddle's first harmonic in the near field (issue 15 item 2: why the bichromatic
carriers fall 0.3 to 0.9 m ahead of the piston).

References and tolerances, each in one place:
- Linear wavemaker theory with the evanescent modes (Dean & Dalrymple 1991, section
  6.2), `picin_rs.analysis.paddle_near_field`. Its own checks: the modes rebuild the
  face's velocity profile at x = 0 (the piston's uniform one, the flap's linear one) to
  `PROFILE_TOLERANCE` in the depth mean square with 400 modes (the piston's corner makes
  the series converge slowly); its far field is Biesel's wave, the core's
  ``height_to_stroke`` (written apart, in Rust), to `THEORY_TOLERANCE`; and the
  evanescent part has gone two depths from the face (under `FAR_TOLERANCE`: the first
  evanescent mode decays like e^{-k_1 x} with k_1 h > pi/2, so by more than e^{-pi}
  there, and its surface amplitude is a few percent of the propagating one's).
- The solver (slow, dx = 0.02 m): a regular wave of H = 0.02 m (the linear regime:
  what the free second harmonic does to the first grows like H^2), T = 1.5 s in
  h = 0.4 m (kh = 0.96, as the bichromatic case's longer carrier) from a piston,
  `benchmarks/near_field_decay.py`'s flume: its first harmonic at every column from
  0.3 to 3 m ahead of the face is the theory's within `LINEAR_TOLERANCE` (2.5%: the
  level set's reading of a 10 mm wave and the particles' noise in it; the grid's damping
  over 3 m at L/dx = 131; the beat with the free second harmonic, 2.4% at H = 0.06 m and
  so some 0.3% at 0.02 m by its H^2; measured -1.8% to +0.7% with the earlier defaults,
  BENCHMARKS.md). **At the defaults this slow test fails** (seed 0, session 19): 0.970
  to 1.000, the wave falling with distance from the face (BENCHMARKS.md, "The second
  harmonic's scatter, by seed and by key").
- The solver (quick, dx = 0.04 m, which gives the 0.02 m profile within 1% to 1.5 m from the
  face and 2-3.5% beyond, the coarser grid's damping): the same
  wave with H = 0.12 m (the bichromatic group's highest wave) is not linear. With
  first-order generation its first harmonic, over what second-order generation (which
  sends no free second harmonic) gives at the same place, has a trough deeper than
  `BEAT_DEPTH` (2%, four times the level set's reading error) where the free second
  harmonic and the bound one add, half their beat length from the face (within
  `BEAT_WHERE` of the beat length): the third-order exchange between the first harmonic
  and the spurious free second harmonic (Pierella, Bredmose & Dixen, DTU, on a flume's
  spurious harmonics), about half of what takes the bichromatic carriers down in the first
  metre. Measured and why: BENCHMARKS.md, "Why the carriers fall near the piston".
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs.analysis import _paddle_modes, biesel_stroke, paddle_near_field, second_harmonic_beat_length  # noqa: E402

DEPTH = 0.4
PROFILE_TOLERANCE = 0.01
THEORY_TOLERANCE = 1e-9
FAR_TOLERANCE = 1e-3
LINEAR_TOLERANCE = 0.025
BEAT_DEPTH = 0.02
BEAT_WHERE = 0.15


@pytest.mark.parametrize("kind", ["piston", "flap"])
@pytest.mark.parametrize("period", [9.0 / 7.0, 1.5, 3.0])
def test_the_modes_rebuild_the_face_and_tend_to_biesel(kind: str, period: float) -> None:
    k, kn, c0, cn, e0, en = _paddle_modes(period, DEPTH, kind, 400, 9.81)
    z = np.linspace(-DEPTH, 0.0, 2001)
    u = c0 * np.cosh(k * (DEPTH + z)) + (cn[:, None] * np.cos(kn[:, None] * (DEPTH + z))).sum(axis=0)
    face = np.ones_like(z) if kind == "piston" else (DEPTH + z) / DEPTH
    rms = np.sqrt(np.mean((u - face) ** 2))
    # H / S: the face moves (S/2) sin(w t), at the speed (S/2) w, and eta = e0 u
    w = 2 * np.pi / period
    h_over_s = e0 * w
    biesel = 0.1 / biesel_stroke(0.1, period, DEPTH, kind)
    far = paddle_near_field(period, DEPTH, [2 * DEPTH, 10 * DEPTH], kind)
    print(f"{kind}, T = {period:.3f} s: profile rms misfit {rms:.2e}; H/S {h_over_s:.10f} against Biesel's "
          f"{biesel:.10f}; near field at 0, 0.3 m: {paddle_near_field(period, DEPTH, [0.0, 0.3], kind).round(4)}, "
          f"at 2 and 10 depths {far.round(6)}")
    assert rms < PROFILE_TOLERANCE
    assert abs(h_over_s / biesel - 1) < THEORY_TOLERANCE
    assert np.all(np.abs(far - 1) < FAR_TOLERANCE)


def _benchmark():
    """benchmarks/near_field_decay.py as a module (its flume, record and fit)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "near_field_decay.py"
    spec = importlib.util.spec_from_file_location("near_field_decay", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["near_field_decay"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_a_small_regular_wave_follows_linear_theory_from_the_piston(tmp_path: Path) -> None:
    nf = _benchmark()
    nf.record(tmp_path / "linear.npz", ["H=0.02"])
    f = nf.fit_columns(tmp_path / "linear.npz")
    s = (f["x"] >= 0.3 - 1e-9) & (f["x"] <= 3.0 + 1e-9)
    ratio = f["a1"][s] / (0.5 * f["H"]) / paddle_near_field(f["T"], DEPTH, f["x"][s])
    print(f"H = 0.02 m, dx = 0.02 m: a1 / linear theory (evanescent modes in) over 0.3-3 m from the face: "
          f"{ratio.min():.4f}..{ratio.max():.4f}")
    assert np.all(np.abs(ratio - 1) < LINEAR_TOLERANCE)


def test_a_high_wave_from_first_order_generation_beats_with_its_free_second_harmonic(tmp_path: Path) -> None:
    nf = _benchmark()
    a1 = {}
    for order in (1, 2):
        nf.record(tmp_path / f"order{order}.npz", ["H=0.12", "simulation.dx=0.04", f"paddle.paddle.wave.order={order}"])
        f = nf.fit_columns(tmp_path / f"order{order}.npz")
        s = (f["x"] >= 0.3 - 1e-9) & (f["x"] <= 3.0 + 1e-9)
        a1[order] = f["a1"][s] / (0.5 * f["H"])
    x = f["x"][s]
    ratio = a1[1] / a1[2]
    beat = second_harmonic_beat_length(f["T"], DEPTH)
    trough = x[np.argmin(ratio)]
    for order in (1, 2):
        print(f"H = 0.12 m, dx = 0.04 m, order {order}: a1 / (H/2) over 0.3-3 m {a1[order].min():.4f}..{a1[order].max():.4f}")
    print(f"order 1 over order 2: {ratio.min():.4f}..{ratio.max():.4f}, lowest at {trough:.2f} m, "
          f"{trough / beat:.2f} of the free second harmonic's beat length {beat:.2f} m")
    assert 1 - ratio.min() > BEAT_DEPTH
    assert abs(trough / beat - 0.5) < BEAT_WHERE
