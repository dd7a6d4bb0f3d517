"""Forces that engineers compare (issue 15): the fluid's force and moment on fixed
solids, bodies' moments and angular velocities, and 3D bodies' roll, pitch and yaw.

References, each in one place:
- hydrostatics (python/picin_rs/data/validation/README.md, "Hydrostatics"): still
  water of depth h presses p = rho g (h - z); on a vertical face from z0 up to the
  surface it pushes rho g (h - z0)^2 / 2 per metre, at a third of that height; under
  a horizontal face at depth d it lifts rho g d per metre of width;
- roll, pitch, yaw: the intrinsic z-y'-x'' sequence, R = Rz(yaw) Ry(pitch) Rx(roll).
Each test prints what it measured (``pytest -s``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("picin_rs._core")

from picin_rs import Scene, run  # noqa: E402

RHO, G = 1000.0, 9.81
DEPTH = 0.5          # still water, m
WINDOW = 0.1         # s: rows from here on are averaged (the first solve's start-up before)

#: Measured (pytest -s): a box whose faces lie on grid lines feels hydrostatics to
#: round-off (1e-9), as the discrete load is the cut-cell divergence of a pressure that
#: is linear cell to cell; one whose faces cut the cells is off at second order
#: (buoyancy -3.0% at dx = 0.05 m, -0.43% at 0.025 m; side balance 0.27%, 0.04% of one
#: side's load). Bounds per (box, dx), relative to the buoyancy, to one side's load,
#: and to the heel moment:
ON_GRID_TOLERANCE = 1e-6
BOX_TOLERANCE = {("on_grid", 0.025): ON_GRID_TOLERANCE, ("off_grid", 0.05): 0.04, ("off_grid", 0.025): 0.006}
#: The one-sided wall: its push exact (midpoint rule of a linear pressure), its moment
#: about the heel off by the midpoint rule's dx^2 / (2 h^2) = 0.125% at dx = 0.025 m.
WALL_FORCE_TOLERANCE = 1e-6
WALL_MOMENT_TOLERANCE = 0.005
#: The raft: the fluid's moment integrates to the spin it gave (I dw), measured 3.2%
#: apart (the body's inertia on its cut faces, which the solve uses, differs from the
#: exact one, and the rows sample a moment that changes within a step).
RAFT_TOLERANCE = 0.1
def _still_tank(dx: float, solid: str, water_x: tuple[float, float] = (0.0, 1.0)) -> Scene:
    return Scene.from_toml(f"""
[simulation]
dimension = 2
dx = {dx}
t_end = 0.3

[domain]
min = [0.0, 0.0]
max = [1.0, 0.8]

[[fluid.region]]
box = {{ min = [{water_x[0]}, 0.0], max = [{water_x[1]}, {DEPTH}] }}

{solid}

[output]
interval = 0.05
""")


def _late_mean(ts: dict[str, np.ndarray], column: str) -> float:
    return float(ts[column][ts["t"] >= WINDOW].mean())


BOXES = {"on_grid": (0.4, 0.6, 0.2, 0.7),       # x0, x1, z0, z1: through the surface, water under it
         "off_grid": (0.41, 0.59, 0.213, 0.7)}


@pytest.mark.parametrize("box, dx", list(BOX_TOLERANCE))
def test_a_fixed_box_in_still_water_feels_hydrostatics(box: str, dx: float) -> None:
    x0, x1, z0, z1 = BOXES[box]
    tol = BOX_TOLERANCE[box, dx]
    solid = f"""
[[solid]]
name = "box"
box = {{ min = [{x0}, {z0}], max = [{x1}, {z1}] }}

[[solid]]
name = "box_heel"      # the same box again, its moment taken about the lee heel
box = {{ min = [{x0}, {z0}], max = [{x1}, {z1}] }}
moment_about = [{x1}, {z0}]
"""
    r = run(_still_tank(dx, solid))
    assert r.ok, r.summary["status"]
    ts = r.timeseries
    side = RHO * G * (DEPTH - z0) ** 2 / 2                 # on each vertical face, N/m
    buoyancy = RHO * G * (DEPTH - z0) * (x1 - x0)          # the submerged part's, N/m
    heel = -buoyancy * (x1 - 0.5 * (x0 + x1))              # the uplift's lever about (x1, z0); the sides cancel
    fx, fz = _late_mean(ts, "box.fx"), _late_mean(ts, "box.fz")
    m_centroid, m_heel = _late_mean(ts, "box.moment"), _late_mean(ts, "box_heel.moment")
    print(f"{box} box, dx = {dx}: fx = {fx:.3e} N/m ({fx / side:+.2e} of one side's {side:.1f}), fz = {fz:.2f} N/m "
          f"vs buoyancy {buoyancy:.2f} ({fz / buoyancy - 1:+.2e}), moment about the centroid {m_centroid:.3e}, "
          f"about the heel {m_heel:.3f} vs {heel:.3f} N m/m ({m_heel / heel - 1:+.2e}); bound {tol}")
    assert abs(fx) <= tol * side
    assert abs(fz / buoyancy - 1) <= tol
    # About the centroid (the default point) the uplift has no lever and the sides cancel.
    assert abs(m_centroid) <= tol * side * (DEPTH - z0)
    assert abs(m_heel / heel - 1) <= tol
    np.testing.assert_array_equal(ts["box.fz"], ts["box_heel.fz"])   # the point moves the moment only


def test_a_wall_loaded_on_one_side_overturns_about_its_heel() -> None:
    """Water on the wall's seaward side only: rho g h^2 / 2 at h / 3 above the floor."""
    dx, x0, x1 = 0.025, 0.6, 0.7
    solid = f"""
[[solid]]
name = "wall"
box = {{ min = [{x0}, 0.0], max = [{x1}, 0.8] }}
moment_about = [{x1}, 0.0]    # the heel: the lowest corner on the lee side
"""
    r = run(_still_tank(dx, solid, water_x=(0.0, x0)))
    assert r.ok, r.summary["status"]
    ts = r.timeseries
    force = RHO * G * DEPTH**2 / 2
    moment = -force * DEPTH / 3        # pushes toward +x above the heel: clockwise, negative
    fx, fz, m = (_late_mean(ts, c) for c in ("wall.fx", "wall.fz", "wall.moment"))
    print(f"wall: fx = {fx:.2f} N/m vs {force:.2f} ({fx / force - 1:+.3%}), fz = {fz:.3e}, "
          f"moment about the heel {m:.2f} vs {moment:.2f} N m/m ({m / moment - 1:+.3%}); "
          f"the lee side dry: x_max = {ts['fluid.x_max'].max():.3f} m")
    assert abs(fx / force - 1) <= WALL_FORCE_TOLERANCE
    assert abs(m / moment - 1) <= WALL_MOMENT_TOLERANCE
    assert abs(fz) <= 1e-9 * force   # it stands on the floor: no water under it, none on top


def test_a_fixed_box_in_3d_feels_its_buoyancy_and_no_side_force() -> None:
    """Faces on grid lines, as the on-grid 2D box: hydrostatics to round-off."""
    dx = 0.05
    r = run(Scene.from_toml(f"""
[simulation]
dimension = 3
dx = {dx}
t_end = 0.15

[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.6, 0.6]

[[fluid.region]]
box = {{ min = [0.0, 0.0, 0.0], max = [0.6, 0.6, 0.4] }}

[[solid]]
name = "box"
box = {{ min = [0.2, 0.2, 0.1], max = [0.4, 0.4, 0.5] }}
moment_about = [0.4, 0.3, 0.1]

[output]
interval = 0.05
"""))
    assert r.ok, r.summary["status"]
    ts = r.timeseries
    buoyancy = RHO * G * (0.4 - 0.1) * 0.2 * 0.2
    side = RHO * G * 0.3**2 / 2 * 0.2
    f = {c: _late_mean(ts, f"box.{c}") for c in ("fx", "fy", "fz", "mx", "my", "mz")}
    # The uplift at the bottom's centre (0.3, 0.3) about (0.4, 0.3, 0.1): r = (-0.1, 0, 0), F = (0, 0, Fz),
    # r x F = (0, 0.1 Fz, 0).
    my = 0.1 * buoyancy
    print(f"3D box, dx = {dx}: {', '.join(f'{k} = {v:.3f}' for k, v in f.items())}; buoyancy {buoyancy:.2f} N "
          f"({f['fz'] / buoyancy - 1:+.2%}), my {my:.3f} N m ({f['my'] / my - 1:+.2%})")
    assert abs(f["fx"]) <= ON_GRID_TOLERANCE * side and abs(f["fy"]) <= ON_GRID_TOLERANCE * side
    assert abs(f["fz"] / buoyancy - 1) <= ON_GRID_TOLERANCE
    assert abs(f["my"] / my - 1) <= ON_GRID_TOLERANCE
    assert abs(f["mx"]) <= ON_GRID_TOLERANCE * side * 0.3 and abs(f["mz"]) <= ON_GRID_TOLERANCE * side * 0.3


def _quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """[w, x, y, z] of Rz(yaw) Ry(pitch) Rx(roll), composed from the three turns."""
    def about(axis: int, angle: float) -> np.ndarray:
        q = np.zeros(4)
        q[0], q[1 + axis] = math.cos(angle / 2), math.sin(angle / 2)
        return q

    def times(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
        return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])

    return times(times(about(2, yaw), about(1, pitch)), about(0, roll)).tolist()


def test_roll_pitch_yaw_of_a_known_rotation_and_a_steady_spin() -> None:
    roll, pitch, yaw, spin = 0.4, -0.3, 2.5, 0.7
    q = ", ".join(repr(v) for v in _quaternion(roll, pitch, yaw))
    r = run(Scene.from_toml(f"""
[simulation]
dimension = 3
dx = 0.1
t_end = 1.0

[domain]
min = [0.0, 0.0, 0.0]
max = [2.0, 2.0, 2.0]
gravity = [0.0, 0.0, 0.0]

[[body]]
name = "held"
box = {{ size = [0.4, 0.2, 0.1] }}
center = [0.5, 0.5, 1.0]
density = 800.0
orientation = [{q}]
dofs = []

[[body]]
name = "spinning"        # about the world z from rest at yaw 0: yaw = spin t
box = {{ size = [0.4, 0.2, 0.1] }}
center = [1.4, 1.4, 1.0]
density = 800.0
angular_velocity = [0.0, 0.0, {spin}]

[output]
interval = 0.25
"""))
    assert r.ok, r.summary["status"]
    ts = r.timeseries
    got = (ts["held.roll"], ts["held.pitch"], ts["held.yaw"])
    yaw_t = np.angle(np.exp(1j * spin * ts["t"]))
    print(f"held: roll, pitch, yaw = {[float(g[-1]) for g in got]} (set {roll}, {pitch}, {yaw}); spinning: "
          f"yaw {ts['spinning.yaw'].round(6).tolist()} vs {yaw_t.round(6).tolist()}, wz {ts['spinning.wz'][-1]}")
    for g, want in zip(got, (roll, pitch, yaw)):
        np.testing.assert_allclose(g, want, atol=1e-12)
    np.testing.assert_allclose(ts["spinning.yaw"], yaw_t, atol=1e-9)
    np.testing.assert_allclose(ts["spinning.roll"], 0.0, atol=1e-12)
    np.testing.assert_allclose(ts["spinning.wz"], spin, atol=1e-12)
    for c in ("held.wx", "held.mz", "spinning.mx"):
        np.testing.assert_array_equal(ts[c], 0.0)   # no water: no moment; held: no spin


def test_a_2d_body_reports_its_spin_and_the_moment_that_turns_it() -> None:
    """A raft released tilted in still water, free to turn only, rights itself: its
    spin integrates to its angle, and the water's moment about its centroid (the
    only moment on it) to the spin it gave, I dw = integral of M dt."""
    r = run(Scene.from_toml("""
[simulation]
dimension = 2
dx = 0.025
t_end = 0.3

[domain]
min = [0.0, 0.0]
max = [1.0, 0.8]

[[fluid.region]]
box = { min = [0.0, 0.0], max = [1.0, 0.5] }

[[body]]
name = "raft"
box = { size = [0.4, 0.1] }
center = [0.5, 0.5]
density = 500.0
angle = 0.2
dofs = ["rot"]

[output]
interval = 0.002
"""))
    assert r.ok, r.summary["status"]
    ts = r.timeseries
    inertia = 500.0 * 0.4 * 0.1 * (0.4**2 + 0.1**2) / 12
    t, w, m, angle = ts["t"], ts["raft.omega"], ts["raft.moment"], ts["raft.angle"]
    integral = getattr(np, "trapezoid", None) or np.trapz   # numpy < 2 has only trapz
    spin_gain, impulse = inertia * (w[-1] - w[0]), float(integral(m, t))
    turned, swept = angle[-1] - angle[0], float(integral(w, t))
    print(f"raft: omega {w[0]:.4f} -> {w[-1]:.4f} rad/s, angle {angle[0]:.4f} -> {angle[-1]:.4f} "
          f"(integral of omega {swept:.4f}); I dw = {spin_gain:.4f}, integral of the moment {impulse:.4f} N m s/m "
          f"({impulse / spin_gain - 1:+.1%})")
    assert m[0] < 0 and w[-1] < 0   # tilted counter-clockwise, it turns back clockwise
    assert abs(swept / turned - 1) <= 0.01
    assert abs(impulse / spin_gain - 1) <= RAFT_TOLERANCE
