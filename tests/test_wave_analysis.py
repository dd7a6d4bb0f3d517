"""The irregular-wave analysis helpers (python/picin_rs/analysis.py) on synthetic
signals whose answers are known: Welch's spectrum, Hm0, Tp, Tm01, Tm02, H1/3 by
zero down-crossings, the JONSWAP reference and the solitary run-up formula.
No solver run; each test prints what it measured (`pytest -s`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from picin_rs.analysis import (
    jonswap_spectrum,
    significant_wave_height_zero_crossing,
    solitary_runup,
    spectral_parameters,
    wave_spectrum,
)


def random_phase_sea(hs: float, tp: float, n: int, f_min: float, f_max: float, seed: int,
                     dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One repeat period of a JONSWAP sea, deterministic amplitudes on the bins 1/T_R."""
    df = (f_max - f_min) / n
    f = df * (math.ceil(f_min / df - 1e-9) + np.arange(n))
    S = jonswap_spectrum(f, hs, tp, f_min=f_min, f_max=f_max, df=df)
    a = np.sqrt(2 * S * df)
    phase = 2 * np.pi * np.random.default_rng(seed).random(n)
    t = np.arange(0, 1 / df, dt)
    eta = (a[:, None] * np.cos(2 * np.pi * f[:, None] * t[None, :] + phase[:, None])).sum(axis=0)
    return t, eta, S


def test_welch_of_sines_on_bins_and_parseval() -> None:
    t = np.arange(0, 40.0, 0.02)
    eta = 0.03 * np.cos(2 * np.pi * 0.5 * t) + 0.01 * np.sin(2 * np.pi * 1.25 * t + 0.3)
    f, S = wave_spectrum(t, eta, window="boxcar")
    df = f[1] - f[0]
    var = float(np.sum(S) * df)
    print(f"sines: variance {var:.4e} (signal {eta.var():.4e}); peaks at {f[np.argmax(S)]} Hz")
    assert var == pytest.approx(eta.var(), rel=1e-10)
    assert S[np.argmin(abs(f - 0.5))] * df == pytest.approx(0.03**2 / 2, rel=1e-9)
    assert S[np.argmin(abs(f - 1.25))] * df == pytest.approx(0.01**2 / 2, rel=1e-9)
    # Hann segments: the same variance within the window's leakage, the same peak
    f2, S2 = wave_spectrum(t, eta, segment=20.0)
    assert float(np.sum(S2) * (f2[1] - f2[0])) == pytest.approx(eta.var(), rel=0.02)
    assert f2[np.argmax(S2)] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="segment"):
        wave_spectrum(t, eta, segment=100.0)
    with pytest.raises(ValueError, match="window"):
        wave_spectrum(t, eta, window="kaiser")


def test_spectral_parameters_of_a_random_phase_jonswap_sea() -> None:
    hs, tp = 0.05, 1.2
    t, eta, _ = random_phase_sea(hs, tp, 60, 0.4, 2.0, seed=1, dt=0.02)
    f, S = wave_spectrum(t, eta, window="boxcar")
    p = spectral_parameters(f, S)
    # the moments of the reference spectrum, by quadrature, give Tm01 and Tm02
    fq = np.linspace(0.4, 2.0, 40001)
    Sq = jonswap_spectrum(fq, hs, tp, f_min=0.4, f_max=2.0)
    m0, m1, m2 = (np.trapezoid(fq**k * Sq, fq) if hasattr(np, "trapezoid") else np.trapz(fq**k * Sq, fq) for k in (0, 1, 2))
    print(f"JONSWAP sea, one repeat period: Hm0 {p.hm0:.5f} (hs {hs}), Tp {p.tp:.4f} (tp {tp}), "
          f"Tm01 {p.tm01:.4f} (reference {m0 / m1:.4f}), Tm02 {p.tm02:.4f} (reference {math.sqrt(m0 / m2):.4f})")
    assert p.hm0 == pytest.approx(hs, rel=1e-6)   # deterministic amplitudes, whole period
    assert p.tp == pytest.approx(tp, rel=0.02)
    assert p.tm01 == pytest.approx(m0 / m1, rel=0.01)
    assert p.tm02 == pytest.approx(math.sqrt(m0 / m2), rel=0.01)
    assert p.tm02 < p.tm01 < p.tp
    # a band leaves out what is outside it
    assert spectral_parameters(f, S, f_min=1.0).hm0 < p.hm0


def test_h13_by_zero_down_crossings() -> None:
    # waves of known heights, each one period from down-crossing to down-crossing
    heights = np.array([0.02, 0.10, 0.04, 0.08, 0.06, 0.12, 0.03, 0.05, 0.09])
    dt = 0.001
    t = np.arange(0, len(heights), dt)
    j = np.minimum((t // 1).astype(int), len(heights) - 1)
    eta = -0.5 * heights[j] * np.sin(2 * np.pi * (t - j)) + 1.0   # any mean level
    eta -= np.mean(eta) - 1.0   # keep the mean exactly 1 so that crossings are where built
    # the record starts and ends at a down-crossing: the first and last are complete waves
    h13, n = significant_wave_height_zero_crossing(t, eta)
    complete = heights[1:-1] if n == len(heights) - 2 else heights[:n]
    expect = np.sort(complete)[::-1][: max(1, len(complete) // 3)].mean()
    print(f"H1/3 of {n} waves: {h13:.4f} m (expected {expect:.4f})")
    assert h13 == pytest.approx(expect, rel=0.02)
    # a regular wave's H1/3 is its height; a narrow-band sea's is close to Hm0
    t = np.arange(0, 50, 0.01)
    assert significant_wave_height_zero_crossing(t, 0.04 * np.cos(2 * np.pi * t))[0] == pytest.approx(0.08, rel=1e-3)
    ts, eta, _ = random_phase_sea(0.05, 1.0, 200, 0.5, 3.0, seed=2, dt=0.01)
    h13, n = significant_wave_height_zero_crossing(ts, eta)
    print(f"JONSWAP sea: H1/3 {h13:.4f} m from {n} waves, Hm0 0.05 m (H1/3 ~ 0.9-1.0 Hm0 in deep-water records)")
    assert 0.85 * 0.05 < h13 < 1.05 * 0.05
    with pytest.raises(ValueError, match="no complete wave"):
        significant_wave_height_zero_crossing(t[:10], np.arange(10.0))


def test_jonswap_reference_and_runup_formula() -> None:
    f = np.linspace(0.01, 5, 5000)
    S = jonswap_spectrum(f, 0.1, 1.0)
    pm = jonswap_spectrum(f, 0.1, 1.0, gamma=1.0)
    df = f[1] - f[0]
    print(f"JONSWAP: Hm0 {4 * math.sqrt(np.sum(S) * df):.4f}, peak {f[np.argmax(S)]:.3f} Hz; "
          f"peak density over PM's {S.max() / pm.max():.2f}")
    assert 4 * math.sqrt(np.sum(S) * df) == pytest.approx(0.1, rel=1e-3)
    assert f[np.argmax(S)] == pytest.approx(1.0, abs=df)
    assert 1.8 < S.max() / pm.max() < 2.2   # gamma = 3.3 roughly doubles the peak at one Hm0
    r2, r3 = solitary_runup(0.03, 0.3)
    assert r2 == pytest.approx(0.3 * (0.2 + 0.005))
    assert r3 == pytest.approx(r2 + 0.3 * 0.75e-3)
