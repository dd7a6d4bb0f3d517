"""Physics validation of the fluid core against python/picin_rs/data/validation/.

Each test names its reference and its tolerance in one place (the constants
at its top) and prints what it measured, so `pytest -s` reads as a report.
Resolutions are kept small so the suite runs in a minute or two on 2 cores.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import load_scene, run  # noqa: E402
from picin_rs.analysis import (  # noqa: E402
    load_reference,
    oscillation_amplitudes,
    viscous_standing_wave,
    zero_crossing_period,
)

CASES = Path(__file__).resolve().parents[1] / "cases"
G = 9.81
RHO = 1000.0


def run_case(name: str, *overrides: str):
    return run(load_scene(CASES / f"{name}.toml", list(overrides)))


# --- still water -----------------------------------------------------------

def test_still_water_stays_still_with_hydrostatic_pressure() -> None:
    """Hydrostatics: p = rho g (h - z); the water must stay at rest."""
    depth = 0.5
    max_rms_speed = 0.005 * math.sqrt(G * depth)  # spurious rms speed, m/s
    max_pressure_error = 0.005                    # relative, at each probe
    max_surface_error = 0.1                       # in cells, at the gauge (particle noise)
    ts = run_case("hydrostatic").timeseries
    volume = depth * 1.0
    rms = np.sqrt(2 * ts["fluid.kinetic_energy"] / (RHO * volume))
    dx = 0.025
    errors = {}
    for probe, z in (("deep", 0.1), ("shallow", 0.3)):
        exact = RHO * G * (depth - z)
        errors[probe] = np.abs(ts[f"{probe}.p"][1:] - exact).max() / exact
    surface = np.abs(ts["mid.surface"] - depth).max() / dx
    print(f"\nstill water: max rms spurious speed {rms.max():.2e} m/s (bound {max_rms_speed:.2e}), "
          f"probe errors {', '.join(f'{k} {v:.2e}' for k, v in errors.items())}, "
          f"surface error {surface:.3f} cells")
    assert rms.max() < max_rms_speed
    assert max(errors.values()) < max_pressure_error
    assert surface < max_surface_error
    assert abs(ts["fluid.volume"][-1] / volume - 1) < 1e-3


# --- dam break ---------------------------------------------------------------

def dam_break_front(n_per_a: int, transfer: str = "flip") -> tuple[float, np.ndarray, np.ndarray]:
    """Mean signed front lead over Martin & Moyce for T >= 1, and the series."""
    a = 0.25
    ref = load_reference("martin_moyce_1952_n2_2")
    ts = run_case("dam_break_2d", f"simulation.dx={a / n_per_a}", "simulation.t_end=0.45",
                  f"simulation.transfer={transfer}").timeseries
    T = ts["t"] * math.sqrt(2 * G / a)
    Z = ts["fluid.x_max"] / a
    late = ref["T"] >= 1.0
    lead = np.interp(ref["T"][late], T, Z) / ref["Z"][late] - 1
    return float(lead.mean()), ts["fluid.volume"], ts["t"]


def test_dam_break_front_runs_ahead_of_martin_moyce_and_converges() -> None:
    """Martin & Moyce (1952): inviscid solvers converge to a front 5-15% ahead."""
    lead_range = (0.03, 0.18)   # mean signed lead over the experiment, T >= 1
    max_change = 0.04           # change of the mean lead from a/10 to a/20
    leads = {n: dam_break_front(n)[0] for n in (10, 20)}
    print("\ndam break front lead over Martin & Moyce (T >= 1): "
          + ", ".join(f"a/{n}: {100 * v:+.1f}%" for n, v in leads.items()))
    for lead in leads.values():
        assert lead_range[0] < lead < lead_range[1]
    assert abs(leads[20] - leads[10]) < max_change


@pytest.mark.parametrize("transfer", ["pic", "apic"])
def test_dam_break_front_with_other_transfers(transfer: str) -> None:
    """The same front with PIC and APIC (PIC may sit a point or two lower)."""
    lead, _, _ = dam_break_front(10, transfer)
    print(f"\ndam break a/10 {transfer}: lead {100 * lead:+.1f}%")
    assert 0.0 < lead < 0.18


def test_dam_break_conserves_liquid_volume() -> None:
    """The liquid volume (from the level set) stays within 3% while the front runs."""
    max_drift = 0.03
    _, volume, _ = dam_break_front(20)
    drift = np.abs(volume / (0.25 * 0.5) - 1).max()
    print(f"\ndam break a/20: largest volume drift {100 * drift:.2f}%")
    assert drift < max_drift


# --- sloshing ----------------------------------------------------------------

def sloshing(dx: float) -> dict[str, float]:
    L, h, a = 1.0, 0.5, 0.03
    k = math.pi / L
    w0 = math.sqrt(G * k * math.tanh(k * h))
    s = math.tanh(k * h)
    w = w0 * (1 + (k * a) ** 2 / 64 * (9 / s**4 - 12 / s**2 - 3 - 2 * s**2))
    period = 2 * math.pi / w
    ts = run_case("standing_wave", f"simulation.dx={dx}", f"gauge.left.x={dx / 2}",
                  f"simulation.t_end={5.1 * period:.4f}").timeseries
    eta = ts["left.surface"] - h
    measured = zero_crossing_period(ts["t"], eta)
    amplitudes = oscillation_amplitudes(ts["t"], eta) / (a * math.cos(k * dx / 2))
    volume = ts["fluid.volume"]
    return {"period_error": measured / period - 1, "last_amplitude": float(amplitudes[-1]),
            "min_amplitude": float(amplitudes.min()), "volume_drift": float(np.abs(volume / volume[0] - 1).max())}


def test_sloshing_period_and_amplitude() -> None:
    """Linear standing wave (+ third-order correction); FLIP keeps the amplitude."""
    # Relative, by dx. Measured: +0.15% and +0.37% (before the fringe's cell was made
    # divergence free, seeds 0 to 3: +0.07 to +0.63% at dx = 0.025, +0.38 to +0.43% at
    # 0.0125; halving dt moved neither). It was +2.2%
    # and +1.0%, converging at first order, while the surface's fringe fell freely
    # onto the liquid (rust/src/sim/simulation.rs `known_faces`). What is left sits below the
    # coarse run's seed scatter at both resolutions, so refining cannot be seen to
    # close it here and is not asserted; the bounds were 3% and 1.5%.
    period_tolerance = {0.025: 0.01, 0.0125: 0.01}
    min_amplitude = 0.85                                # of the initial, over 5 periods
    max_volume_drift = 0.02
    results = {dx: sloshing(dx) for dx in period_tolerance}
    for dx, r in results.items():
        print(f"\nsloshing dx={dx}: period error {100 * r['period_error']:+.2f}%, amplitude kept "
              f"{r['min_amplitude']:.3f}..{r['last_amplitude']:.3f}, volume drift {100 * r['volume_drift']:.2f}%")
        assert abs(r["period_error"]) < period_tolerance[dx]
        assert r["min_amplitude"] > min_amplitude
        assert r["volume_drift"] < max_volume_drift


def test_viscous_sloshing_decays_at_lambs_rate() -> None:
    """Free-slip tank: a standing wave decays at the rate of Lamb's viscous linear theory.

    The reference is the exact root of the linear viscous relation for this depth
    (`viscous_standing_wave`), not its small-viscosity limit 2 nu k^2, which lies 9%
    above it at this viscosity (nu k^2 / omega = 0.02). Item 4 of issue 11 asks for 3%
    at L/64: `tests/test_quiet.py`.
    """
    nu = 0.01                 # m^2/s, so the viscous decay dominates FLIP's own
    rate_tolerance = 0.10     # relative error of the fitted amplitude decay rate
    L, h = 1.0, 0.5
    k = math.pi / L
    ts = run_case("standing_wave", f"fluid.viscosity={nu}", "simulation.t_end=6.0").timeseries
    amplitudes = oscillation_amplitudes(ts["t"], ts["left.surface"] - h)
    period = zero_crossing_period(ts["t"], ts["left.surface"] - h)
    # Fit over the whole periods after the first (which starts at the crest).
    n = np.arange(1, len(amplitudes))
    fitted = -np.polyfit(n * period, np.log(amplitudes[1:]), 1)[0]
    exact, omega = viscous_standing_wave(nu, k, h, G)
    print(f"\nviscous sloshing nu={nu}: amplitude decay rate {fitted:.4f} 1/s vs linear theory {exact:.4f} 1/s "
          f"({100 * (fitted / exact - 1):+.1f}%; 2 nu k^2 = {2 * nu * k**2:.4f} 1/s, {100 * (fitted / (2 * nu * k**2) - 1):+.1f}%); "
          f"period {period:.4f} s vs {2 * math.pi / omega:.4f} s")
    assert abs(fitted / exact - 1) < rate_tolerance
