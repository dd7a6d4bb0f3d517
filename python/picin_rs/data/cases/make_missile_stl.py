"""Write ``cases/missile.stl``: a closed, outward-oriented missile for the body tests.

A 32-sided prism (the cylinder, circumradius 0.05 m, length 0.20 m, from
z = 0 to z = 0.20) with a 32-sided pyramid (the conical nose, length 0.08 m,
apex at z = -0.08) below it: the axis is z and the nose points down (-z).
The top cap is a fan about its centre. Needs numpy only.

Run from the repository root::

    python3 cases/make_missile_stl.py            # writes cases/missile.stl
    python3 cases/make_missile_stl.py out.stl    # or to another path
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

RADIUS = 0.05  # m, circumradius of the 32-gon
LENGTH = 0.20  # m, cylinder
NOSE = 0.08  # m, cone
SEGMENTS = 32


def missile() -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and outward-oriented triangles (T, 3) of the missile."""
    theta = 2.0 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    ring = np.stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta)], axis=1)
    bottom = np.column_stack([ring, np.zeros(SEGMENTS)])
    top = np.column_stack([ring, np.full(SEGMENTS, LENGTH)])
    top_centre = [[0.0, 0.0, LENGTH]]
    apex = [[0.0, 0.0, -NOSE]]
    vertices = np.vstack([bottom, top, top_centre, apex])
    b = np.arange(SEGMENTS)
    t = b + SEGMENTS
    c, a = 2 * SEGMENTS, 2 * SEGMENTS + 1
    nb, nt = (b + 1) % SEGMENTS, (b + 1) % SEGMENTS + SEGMENTS
    # Counter-clockwise seen from outside: the rings run anticlockwise about +z.
    side = np.concatenate([np.column_stack([b, nb, nt]), np.column_stack([b, nt, t])])
    cap = np.column_stack([np.full(SEGMENTS, c), t, nt])
    nose = np.column_stack([np.full(SEGMENTS, a), nb, b])
    return vertices, np.concatenate([side, cap, nose])


def write_ascii_stl(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """Write an ASCII STL with unit facet normals."""
    lines = ["solid missile"]
    for tri in triangles:
        p = vertices[tri]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        lines.append(f"  facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}")
        lines.append("    outer loop")
        for q in p:
            lines.append(f"      vertex {q[0]:.17g} {q[1]:.17g} {q[2]:.17g}")
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append("endsolid missile")
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("missile.stl")
    vertices, triangles = missile()
    write_ascii_stl(out, vertices, triangles)
    print(f"wrote {out}: {len(triangles)} triangles")


if __name__ == "__main__":
    main()
