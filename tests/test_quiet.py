"""The solver's noise floor (issue 11): still water stays still, waves keep their energy.

The surface the pressure solve sees is a level set carried from step to step that
the particles correct beyond a band of volume fraction (``simulation.surface_band``,
``rust/src/fluid/levelset.rs``). Without the band the surface is read from the jittered
particles each step, and its bumps (up to 0.5 dx) stir the water by themselves: each
test of a quiet state also runs with ``surface_band = 0`` and checks that the noise
it bounds is then there, so the bound measures the fix and not a case too gentle to
show it. ``pytest -s`` prints every figure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, load_scene, run  # noqa: E402
from picin_rs.analysis import oscillation_amplitudes, viscous_standing_wave, zero_crossing_period  # noqa: E402

CASES = Path(__file__).resolve().parents[1] / "cases"
G = 9.81
RHO = 1000.0


def still_tank(dimension: int, dx: float, depth: float, t_end: float, *overrides: str) -> Scene:
    """A closed tank, 1 m long (0.3 m wide in 3D), still water ``depth`` deep, a deep probe."""
    lo, hi = [0.0] * dimension, [1.0, 0.8] if dimension == 2 else [1.0, 0.3, 0.8]
    top = [1.0, depth] if dimension == 2 else [1.0, 0.3, depth]
    probe = [0.37, 0.1] if dimension == 2 else [0.37, 0.15, 0.1]
    data = {
        "simulation": {"dimension": dimension, "dx": dx, "t_end": t_end},
        "domain": {"min": lo, "max": hi},
        "fluid": {"region": [{"box": {"min": lo, "max": top}}]},
        "probe": [{"name": "deep", "position": probe}],
        "output": {"interval": 0.05},
    }
    return Scene.from_dict(data, list(overrides))


def quiet_figures(scene: Scene, depth: float) -> dict[str, float]:
    """Largest kinetic over potential energy, largest rms speed over sqrt(g h), and
    the largest relative probe error against rho g (h - z), over the whole run."""
    ts = run(scene).timeseries
    width = 1.0 if scene.data["simulation"]["dimension"] == 2 else 0.3
    volume = depth * width
    potential = RHO * G * volume * depth / 2
    kinetic = ts["fluid.kinetic_energy"]
    rms = np.sqrt(2 * kinetic / (RHO * volume))
    exact = RHO * G * (depth - 0.1)
    return {"energy": float(kinetic.max() / potential), "rms": float(rms.max() / math.sqrt(G * depth)),
            "probe": float(np.abs(ts["deep.p"][1:] / exact - 1).max())}


@pytest.mark.parametrize("seed", [0, 2])
def test_still_water_is_still_for_10_seconds(seed: int) -> None:
    """Issue 11, item 1: 20 cells deep, 10 s, FLIP default: kinetic over potential
    energy at most 1e-10, rms speed at most 1e-5 sqrt(g h), probe within 0.1%.
    Measured: 4e-30, 2e-15, 2e-13 (seeds 0 and 2). Without the band: 8e-6 and 2e-7."""
    max_energy, max_rms, max_probe = 1e-10, 1e-5, 1e-3
    depth, dx = 0.5, 0.025
    quiet = quiet_figures(still_tank(2, dx, depth, 10.0, f"simulation.seed={seed}"), depth)
    noisy = quiet_figures(still_tank(2, dx, depth, 10.0, f"simulation.seed={seed}", "simulation.surface_band=0"), depth)
    print(f"\nstill water 2D, seed {seed}, 10 s: KE/PE {quiet['energy']:.1e} (band 0: {noisy['energy']:.1e}), "
          f"rms {quiet['rms']:.1e} sqrt(gh) (band 0: {noisy['rms']:.1e}), probe {quiet['probe']:.1e} (band 0: {noisy['probe']:.1e})")
    assert quiet["energy"] <= max_energy
    assert quiet["rms"] <= max_rms
    assert quiet["probe"] <= max_probe
    assert noisy["energy"] > 100 * max_energy, "the particles' own surface must show the noise the band removes"


def test_still_water_is_still_in_3d() -> None:
    """The same in 3D, 10 cells deep, 3 s (measured 2e-30; without the band 1.5e-5)."""
    max_energy = 1e-10
    depth, dx = 0.5, 0.05
    quiet = quiet_figures(still_tank(3, dx, depth, 3.0), depth)
    noisy = quiet_figures(still_tank(3, dx, depth, 3.0, "simulation.surface_band=0"), depth)
    print(f"\nstill water 3D, 3 s: KE/PE {quiet['energy']:.1e} (band 0: {noisy['energy']:.1e}), "
          f"probe {quiet['probe']:.1e} (band 0: {noisy['probe']:.1e})")
    assert quiet["energy"] <= max_energy
    assert quiet["probe"] <= 1e-3
    assert noisy["energy"] > 100 * max_energy


def third_order_period(L: float, h: float, a: float) -> float:
    """First sloshing mode's period, Tadjbakhsh & Keller (1960) to third order in k a."""
    k = math.pi / L
    s = math.tanh(k * h)
    w0 = math.sqrt(G * k * s)
    w = w0 * (1 + (k * a) ** 2 / 64 * (9 / s**4 - 12 / s**2 - 3 - 2 * s**2))
    return 2 * math.pi / w


# Issue 11, item 4's wave: the first mode at L/64, amplitude 2% of L.
L64, H64, A64, DX64 = 1.0, 0.5, 0.02, 1.0 / 64


def first_mode_l64(t_end: float, *overrides: str) -> dict[str, np.ndarray]:
    """Timeseries of the first sloshing mode released from rest at L/64, a = 0.02 L."""
    k = math.pi / L64
    scene = load_scene(CASES / "standing_wave.toml", [f"simulation.dx={DX64}", f"gauge.left.x={DX64 / 2}",
                                                      f"simulation.t_end={t_end:.4f}", *overrides])
    xs = np.linspace(L64, 0.0, 161)
    scene.data["fluid"]["region"][0]["polygon"] = [[0.0, 0.0], [L64, 0.0]] + [
        [float(x), float(H64 + A64 * math.cos(k * x))] for x in xs]
    return run(scene).timeseries


def test_sloshing_keeps_its_period_and_amplitude_at_l_over_64() -> None:
    """Issue 11, item 4: first mode, L/64, amplitude 2% of L, no viscosity: period
    within 0.5% of third-order theory, at least 97% of the amplitude after 5 periods,
    volume within 1%. Measured at the defaults: +0.31%, 0.998 (1.024, 0.985, 1.136,
    0.998 by period: the wall gauge also sees the second harmonic), 0.09%; with the
    earlier defaults +0.09%, 0.976, 0.17%. Without the band the period is +0.86% off."""
    max_period_error, min_amplitude, max_volume_drift = 0.005, 0.97, 0.01
    k = math.pi / L64
    period = third_order_period(L64, H64, A64)

    def slosh(*overrides: str) -> tuple[float, np.ndarray, float]:
        ts = first_mode_l64(5.1 * period, *overrides)
        eta = ts["left.surface"] - H64
        amplitudes = oscillation_amplitudes(ts["t"], eta) / (A64 * math.cos(k * DX64 / 2))
        volume = ts["fluid.volume"]
        return (zero_crossing_period(ts["t"], eta) / period - 1, amplitudes,
                float(np.abs(volume / volume[0] - 1).max()))

    error, amplitudes, drift = slosh()
    bare_error, _, _ = slosh("simulation.surface_band=0")
    print(f"\nsloshing L/64, a = 0.02 L: period {100 * error:+.2f}% (band 0: {100 * bare_error:+.2f}%), "
          f"amplitude by period {np.round(amplitudes, 3)}, volume drift {100 * drift:.2f}%")
    assert abs(error) < max_period_error
    assert amplitudes[-1] >= min_amplitude
    assert drift < max_volume_drift


def test_sloshing_keeps_its_energy_for_40_seconds_at_l_over_64() -> None:
    """Issue 11, item 4: at least 90% of the energy after 40 s (33 periods), volume within
    1%. A standing wave's energy is twice its kinetic energy averaged over a period, which
    needs no rest state; the last whole period's against the first's. Measured at the
    defaults (the cubic backtrace, PIC's share per CFL step, leapfrog): 0.935, 0.952,
    0.952 (seeds 0, 1, 2), volume 0.10%; by symplectic Euler 0.965, 0.908, 0.909; with
    the earlier defaults (`surface_backtrace = "linear"`, `pic_share = "per_step"`)
    0.778, 0.786, 0.758 (BENCHMARKS.md "The wave-keeping keys as the defaults")."""
    min_energy_kept, max_volume_drift = 0.90, 0.01
    period = third_order_period(L64, H64, A64)
    ts = first_mode_l64(40.0)
    t, ke = ts["t"], ts["fluid.kinetic_energy"]
    n = int(40.0 / period)
    energy = np.array([2 * ke[(t >= i * period) & (t < (i + 1) * period)].mean() for i in range(n)])
    kept = energy[-1] / energy[0]
    volume = ts["fluid.volume"]
    drift = float(np.abs(volume / volume[0] - 1).max())
    linear = RHO * G * A64**2 * L64 / 4
    print(f"\nsloshing L/64, 40 s: first period's energy {energy[0] / linear:.3f} of linear theory's, "
          f"{kept:.3f} of it kept after {n} periods (every 5th: {np.round(energy[::5] / energy[0], 3)}), "
          f"volume drift {100 * drift:.2f}%")
    assert drift < max_volume_drift
    assert kept >= min_energy_kept


def test_viscous_sloshing_decays_at_the_linear_rate_at_l_over_64() -> None:
    """Issue 11, item 4: with viscosity, the decay rate within 3% of Lamb's linear theory
    (the exact root for this depth and viscosity, 9% below its small-viscosity limit
    2 nu k^2 here), at 9 particles per cell. Fitted over the whole periods after the
    first; the same wave without viscosity, and at the default 4 particles per cell, are
    run too and printed. Measured: +0.3% at 9 per cell (-1.4% with the earlier defaults
    `surface_backtrace = "linear"`, `pic_share = "per_step"`); at 4 per cell +5.7% (+4.7%
    with the earlier defaults) with the step the 0.01 s output interval caps, and on an
    earlier build with today's keys +1.0% at the CFL step (0.016 s), +4.5% at cfl 0.25: each step the
    viscous solve damps the particle-to-grid sampling error of the velocity, and FLIP
    hands that change to the particles, so the excess grows with the
    number of steps and falls with the particles per cell (BENCHMARKS.md)."""
    max_rate_error, nu = 0.03, 0.01
    k = math.pi / L64

    def rate(*overrides: str) -> float:
        ts = first_mode_l64(6.0, *overrides)
        eta = ts["left.surface"] - H64
        amplitudes = oscillation_amplitudes(ts["t"], eta)
        n = np.arange(1, len(amplitudes))
        return float(-np.polyfit(n * zero_crossing_period(ts["t"], eta), np.log(amplitudes[1:]), 1)[0])

    nine = "simulation.particles_per_cell=9"
    fitted, inviscid = rate(f"fluid.viscosity={nu}", nine), rate(nine)
    at_four = rate(f"fluid.viscosity={nu}")
    exact, _ = viscous_standing_wave(nu, k, H64, G)
    print(f"\nviscous sloshing L/64, nu = {nu}, 9 particles per cell: decay rate {fitted:.4f} 1/s against {exact:.4f} "
          f"({100 * (fitted / exact - 1):+.1f}%; 2 nu k^2 = {2 * nu * k * k:.4f}); without viscosity {inviscid:+.4f} 1/s; "
          f"at 4 per cell {at_four:.4f} ({100 * (at_four / exact - 1):+.1f}%)")
    assert abs(fitted / exact - 1) < max_rate_error


@pytest.mark.parametrize("transfer", ["pic", "flip"])
def test_grid_velocity_at_the_particles_is_what_pic_takes(transfer: str) -> None:
    """`Simulation.grid_velocity_at_particles()` is the last grid-to-particle
    transfer's grid velocity at each particle, in the particles' order: under
    PIC it is their velocity, under FLIP the velocity less FLIP's unresolved
    part (the diagnostic behind BENCHMARKS.md "The caisson with both
    wave-keeping keys").
    """
    from picin_rs import _core

    scene = load_scene(CASES / "dam_break_2d.toml", [f"simulation.transfer={transfer}", "simulation.dx=0.04"])
    sim = _core.Simulation(scene.to_json(), 1)
    sim.advance_to(0.1)
    v, u = sim.particle_velocities(), sim.grid_velocity_at_particles()
    assert u.shape == v.shape == (sim.num_particles, 2)
    unresolved = float(np.sqrt(np.mean(np.sum((v - u) ** 2, axis=1))))
    speed = float(np.sqrt(np.mean(np.sum(v**2, axis=1))))
    print(f"{transfer}: rms speed {speed:.3f} m/s, rms of the particle velocity less the grid's {unresolved:.2e} m/s")
    if transfer == "pic":
        assert unresolved == 0.0
    else:
        assert 0.0 < unresolved < 0.1 * speed
