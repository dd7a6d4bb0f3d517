"""Scene files: load, override, validate and resolve (``shared/SCENE_FORMAT.md``).

Every check runs here, before the core sees the scene, so that a bad scene fails
with one line naming the dotted key path and the bad value, e.g.
``simulation.dx: must be > 0, got -0.01``. The resolved scene (defaults and
overrides filled in) is what the core receives as JSON and what a run writes as
``scene.toml``.

Examples
--------
>>> scene = load_scene("cases/dam_break.toml", ["simulation.dx=0.02"])  # doctest: +SKIP
>>> scene.data["simulation"]["dx"]  # doctest: +SKIP
0.02
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, Union

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python < 3.11
    import tomli as tomllib

from .errors import SceneError

__all__ = ["Scene", "load_scene", "MAX_CELLS"]

#: Largest grid the solver accepts (cells).
MAX_CELLS = 5.0e7
#: Largest number of cells along one axis (the core's limit).
MAX_CELLS_PER_AXIS = 4096

_SIM_DEFAULTS: dict[str, Any] = {
    "dimension": None,
    "dx": None,
    "t_end": None,
    "cfl": 0.5,
    "transfer": "flip",
    "flip_ratio": 0.97,
    "particles_per_cell": None,  # 4 in 2D, 8 in 3D
    "seed": 0,
    "pressure_solver": "auto",
    "pressure_tolerance": 1e-8,
}
_SECTIONS = ("simulation", "domain", "fluid", "gauge", "probe", "output")
# Sections of SCENE_FORMAT.md that a later version brings.
_LATER = {"solid": "solids", "paddle": "paddles", "absorber": "absorbers", "body": "rigid bodies"}

# Key tree for --set: a dict is a table, a one-element list an array of tables, None a value.
_REGION_KEYS: dict[str, Any] = {"box": {"min": None, "max": None}, "polygon": None}
_SCHEMA: dict[str, Any] = {
    "simulation": dict.fromkeys(_SIM_DEFAULTS),
    "domain": {"min": None, "max": None, "gravity": None},
    "fluid": {"density": None, "viscosity": None, "region": [_REGION_KEYS]},
    "gauge": [{"name": None, "x": None, "position": None}],
    "probe": [{"name": None, "position": None}],
    "output": {"interval": None, "frames": None},
}
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

Overrides = Union[Sequence[str], Mapping[str, Any], None]


# ----------------------------------------------------------------------------- helpers

def _fail(key: str, problem: str) -> NoReturn:
    raise SceneError(f"{key}: {problem}")


def _fmt(v: Any) -> str:
    """A value as the user wrote it in TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + "}"
    return repr(v)


def _kind(v: Any) -> str:
    for t, name in ((bool, "boolean"), (int, "integer"), (float, "float"), (str, "string"),
                    (list, "array"), (dict, "table")):
        if isinstance(v, t):
            return name
    return type(v).__name__


def _got(v: Any) -> str:
    return f"got {_fmt(v)} ({_kind(v)})"


def _table(key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        _fail(key, f"expected a table, {_got(v)}")
    return v


def _known(key: str, table: Mapping[str, Any], allowed: Sequence[str]) -> None:
    for k in table:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f"did you mean {near[0]!r}?" if near else "expected one of " + ", ".join(allowed)
            _fail(f"{key}.{k}" if key else k, f"unknown key ({hint})")


def _required(key: str, table: Mapping[str, Any], name: str) -> Any:
    if name not in table:
        _fail(f"{key}.{name}", "missing required key")
    return table[name]


def _number(key: str, v: Any, *, gt: float | None = None, ge: float | None = None,
            le: float | None = None) -> float:
    """A finite float (TOML integers accepted), optionally in a range."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(key, f"expected a number, {_got(v)}")
    x = float(v)
    if not math.isfinite(x):
        _fail(key, f"must be finite, got {_fmt(v)}")
    lo_ok = (gt is None or x > gt) and (ge is None or x >= ge)
    if not lo_ok or (le is not None and x > le):
        lo = f"({gt:g}" if gt is not None else f"[{ge:g}" if ge is not None else None
        if lo is not None and le is not None:
            _fail(key, f"must lie in {lo}, {le:g}], got {_fmt(v)}")
        cond = f"> {gt:g}" if gt is not None else f">= {ge:g}" if ge is not None else f"<= {le:g}"
        _fail(key, f"must be {cond}, got {_fmt(v)}")
    return x


def _integer(key: str, v: Any, *, ge: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        _fail(key, f"expected an integer, {_got(v)}")
    if ge is not None and v < ge:
        _fail(key, f"must be >= {ge}, got {v}")
    return v


def _choice(key: str, v: Any, choices: Sequence[str]) -> str:
    if not isinstance(v, str) or v not in choices:
        _fail(key, f"must be one of {', '.join(map(json.dumps, choices))}, {_got(v)}")
    return v


def _vector(key: str, v: Any, n: int, what: str) -> list[float]:
    if not isinstance(v, list):
        _fail(key, f"expected {n} numbers {what}, {_got(v)}")
    if len(v) != n:
        _fail(key, f"expected {n} numbers {what}, got {len(v)}")
    return [_number(f"{key}[{i}]", x) for i, x in enumerate(v)]


def _name(key: str, v: Any, used: dict[str, str]) -> str:
    """A gauge/probe name: it becomes a CSV column prefix and a --set address."""
    if not isinstance(v, str) or not _NAME.match(v):
        _fail(key, f"must be an identifier (letters, digits, _; not starting with a digit), {_got(v)}")
    if v in used:
        _fail(key, f"{_fmt(v)} is already the name of {used[v]}")
    return v


class _Domain:
    """The tank's box, for the "inside the domain" checks."""

    def __init__(self, lo: list[float], hi: list[float]) -> None:
        self.lo, self.hi = lo, hi
        self.eps = 1e-9 * max(h - l for l, h in zip(lo, hi))

    def check(self, key: str, p: Sequence[float], axes: Sequence[int] | None = None) -> None:
        axes = range(len(p)) if axes is None else axes
        if any(not (self.lo[a] - self.eps <= x <= self.hi[a] + self.eps) for x, a in zip(p, axes)):
            _fail(key, f"{_fmt(list(p)) if len(p) > 1 else _fmt(p[0])} lies outside the domain "
                       f"(min {_fmt(self.lo)}, max {_fmt(self.hi)})")


# ----------------------------------------------------------------------------- sections

def _simulation(raw: Any) -> dict[str, Any]:
    t = _table("simulation", raw)
    _known("simulation", t, list(_SIM_DEFAULTS))
    k = "simulation."
    d = _integer(k + "dimension", _required("simulation", t, "dimension"))
    if d not in (2, 3):
        _fail(k + "dimension", f"must be 2 or 3, got {d}")
    s: dict[str, Any] = {"dimension": d}
    s["dx"] = _number(k + "dx", _required("simulation", t, "dx"), gt=0)
    s["t_end"] = _number(k + "t_end", _required("simulation", t, "t_end"), gt=0)
    s["cfl"] = _number(k + "cfl", t.get("cfl", 0.5), gt=0, le=10)
    s["transfer"] = _choice(k + "transfer", t.get("transfer", "flip"), ("flip", "pic", "apic"))
    s["flip_ratio"] = _number(k + "flip_ratio", t.get("flip_ratio", 0.97), ge=0, le=1)
    ppc = _integer(k + "particles_per_cell", t.get("particles_per_cell", 2**d))
    if ppc not in [j**d for j in range(1, 7)]:
        _fail(k + "particles_per_cell",
              f"must be k^{d} with k in 1..6 ({', '.join(str(j**d) for j in range(1, 7))}), got {ppc}")
    s["particles_per_cell"] = ppc
    s["seed"] = _integer(k + "seed", t.get("seed", 0), ge=0)
    if s["seed"] >= 2**64:
        _fail(k + "seed", f"must be below 2^64, got {s['seed']}")
    s["pressure_solver"] = _choice(k + "pressure_solver", t.get("pressure_solver", "auto"),
                                   ("auto", "cholesky", "pcg", "multigrid"))
    tol = _number(k + "pressure_tolerance", t.get("pressure_tolerance", 1e-8), gt=0)
    if tol >= 1:
        _fail(k + "pressure_tolerance", f"must be < 1 (a relative residual), got {_fmt(tol)}")
    s["pressure_tolerance"] = tol
    return s


def _domain(raw: Any, sim: dict[str, Any]) -> dict[str, Any]:
    d, dx = sim["dimension"], sim["dx"]
    t = _table("domain", raw)
    _known("domain", t, ["min", "max", "gravity"])
    what = f"(dimension {d})"
    lo = _vector("domain.min", _required("domain", t, "min"), d, what)
    hi = _vector("domain.max", _required("domain", t, "max"), d, what)
    if any(h <= l for l, h in zip(lo, hi)):
        _fail("domain.max", f"must be > domain.min on every axis, got {_fmt(hi)} (min {_fmt(lo)})")
    g = _vector("domain.gravity", t.get("gravity", [0.0] * (d - 1) + [-9.81]), d, what)
    # The grid is round(length / dx) cells per axis, as the core makes it.
    n = [round((h - l) / dx) for l, h in zip(lo, hi)]
    if min(n) < 2:
        _fail("simulation.dx", f"{_fmt(dx)} leaves fewer than 2 cells along axis {n.index(min(n))}")
    if max(n) > MAX_CELLS_PER_AXIS:
        _fail("simulation.dx", f"{_fmt(dx)} gives {max(n)} cells along axis {n.index(max(n))}, "
                               f"more than {MAX_CELLS_PER_AXIS}")
    if math.prod(n) > MAX_CELLS:
        _fail("simulation.dx", f"{_fmt(dx)} gives {math.prod(n):.3g} cells, more than {MAX_CELLS:.0e}")
    return {"min": lo, "max": hi, "gravity": g}


def _region(key: str, raw: Any, d: int, dom: _Domain) -> dict[str, Any]:
    r = _table(key, raw)
    _known(key, r, ["box", "polygon"])
    if ("box" in r) == ("polygon" in r):
        _fail(key, f"needs exactly one of box or polygon, got {'both' if 'box' in r else 'neither'}")
    if "box" in r:
        b = _table(key + ".box", r["box"])
        _known(key + ".box", b, ["min", "max"])
        what = f"(dimension {d})"
        lo = _vector(key + ".box.min", _required(key + ".box", b, "min"), d, what)
        hi = _vector(key + ".box.max", _required(key + ".box", b, "max"), d, what)
        if any(h <= l for l, h in zip(lo, hi)):
            _fail(key + ".box.max", f"must be > box.min on every axis, got {_fmt(hi)} (min {_fmt(lo)})")
        dom.check(key + ".box.min", lo)
        dom.check(key + ".box.max", hi)
        return {"box": {"min": lo, "max": hi}}
    k = key + ".polygon"
    poly = r["polygon"]
    if d != 2:
        _fail(k, "polygons are 2D only (dimension 3)")
    if not isinstance(poly, list):
        _fail(k, f"expected an array of [x, z] vertices, {_got(poly)}")
    if len(poly) < 3:
        _fail(k, f"needs at least 3 vertices, got {len(poly)}")
    pts = [_vector(f"{k}[{i}]", p, 2, "[x, z]") for i, p in enumerate(poly)]
    for i, p in enumerate(pts):
        dom.check(f"{k}[{i}]", p)
    area = 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(pts, pts[1:] + pts[:1]))
    if area <= 0:
        _fail(k, f"vertices must go counter-clockwise around a non-zero area, got signed area {area:g}")
    return {"polygon": pts}


def _fluid(raw: Any, d: int, dom: _Domain) -> dict[str, Any]:
    t = _table("fluid", raw)
    _known("fluid", t, ["density", "viscosity", "region"])
    regions = t.get("region", [])
    if isinstance(regions, dict):
        _fail("fluid.region", "expected an array of tables, [[fluid.region]], got a single table")
    if not isinstance(regions, list):
        _fail("fluid.region", f"expected an array of tables, {_got(regions)}")
    if not regions:
        _fail("fluid.region", "at least one [[fluid.region]] is required (the initial water)")
    return {
        "density": _number("fluid.density", t.get("density", 1000.0), gt=0),
        "viscosity": _number("fluid.viscosity", t.get("viscosity", 0.0), ge=0),
        "region": [_region(f"fluid.region[{i}]", r, d, dom) for i, r in enumerate(regions)],
    }


def _entries(section: str, raw: Any) -> list[Any]:
    if isinstance(raw, dict):
        _fail(section, f"expected an array of tables, [[{section}]], got a single table")
    if not isinstance(raw, list):
        _fail(section, f"expected an array of tables, {_got(raw)}")
    return raw


def _gauges(raw: Any, d: int, dom: _Domain, used: dict[str, str]) -> list[dict[str, Any]]:
    out = []
    for i, e in enumerate(_entries("gauge", raw)):
        g = _table(f"gauge[{i}]", e)
        _known(f"gauge[{i}]", g, ["name", "x", "position"])
        name = _name(f"gauge[{i}].name", _required(f"gauge[{i}]", g, "name"), used)
        used[name] = f"gauge[{i}]"
        k = f"gauge.{name}"
        if d == 2:
            if "position" in g:
                _fail(k + ".position", "not used in 2D: a 2D gauge takes x")
            x = _number(k + ".x", _required(k, g, "x"))
            dom.check(k + ".x", [x])
            out.append({"name": name, "x": x})
        else:
            if "x" in g:
                _fail(k + ".x", "not used in 3D: a 3D gauge takes position = [x, y]")
            p = _vector(k + ".position", _required(k, g, "position"), 2, "[x, y] (dimension 3)")
            dom.check(k + ".position", p, axes=(0, 1))
            out.append({"name": name, "position": p})
    return out


def _probes(raw: Any, d: int, dom: _Domain, used: dict[str, str]) -> list[dict[str, Any]]:
    out = []
    for i, e in enumerate(_entries("probe", raw)):
        p = _table(f"probe[{i}]", e)
        _known(f"probe[{i}]", p, ["name", "position"])
        name = _name(f"probe[{i}].name", _required(f"probe[{i}]", p, "name"), used)
        used[name] = f"probe[{i}]"
        k = f"probe.{name}.position"
        pos = _vector(k, _required(f"probe.{name}", p, "position"), d, f"(dimension {d})")
        dom.check(k, pos)
        out.append({"name": name, "position": pos})
    return out


def _output(raw: Any) -> dict[str, Any]:
    t = _table("output", raw)
    _known("output", t, ["interval", "frames"])
    frames = t.get("frames", False)
    if not isinstance(frames, bool):
        _fail("output.frames", f"expected true or false, {_got(frames)}")
    return {"interval": _number("output.interval", t.get("interval", 0.02), gt=0), "frames": frames}


def _resolve(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Check every key of a raw scene and return it with the defaults filled in."""
    for k in raw:
        if k in _LATER:
            _fail(k, f"{_LATER[k]} are not available in this version of picin "
                     f"(it supports {', '.join(_SECTIONS)})")
    _known("", raw, list(_SECTIONS))
    if "simulation" not in raw:
        _fail("simulation.dimension", "missing required key")
    sim = _simulation(raw["simulation"])
    if "domain" not in raw:
        _fail("domain.min", "missing required key")
    domain = _domain(raw["domain"], sim)
    d, dom = sim["dimension"], _Domain(domain["min"], domain["max"])
    used: dict[str, str] = {}
    return {
        "simulation": sim,
        "domain": domain,
        "fluid": _fluid(raw.get("fluid", {}), d, dom),
        "gauge": _gauges(raw.get("gauge", []), d, dom, used),
        "probe": _probes(raw.get("probe", []), d, dom, used),
        "output": _output(raw.get("output", {})),
    }


# ----------------------------------------------------------------------------- overrides

_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?)*\Z")
_BARE = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")


def _parse_value(path: str, text: str) -> Any:
    """A --set value as TOML (``0.02``, ``"apic"``, ``[1, 2]``, ``true``); a bare word is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if _BARE.match(text.strip()):
            return text.strip()
        _fail(f"--set {path}", f"cannot read {text!r} as a TOML value")


def _set(raw: dict[str, Any], path: str, value: Any) -> None:
    """Set one dotted key of a raw scene; array entries are addressed by name or [index]."""
    where = f"--set {path}"
    if not _PATH.match(path):
        _fail(where, "not a dotted key path (e.g. simulation.dx or gauge.g1.x)")
    tokens: list[str | int] = []
    for part in path.split("."):
        name, _, idx = part.partition("[")
        tokens.append(name)
        if idx:
            tokens.append(int(idx[:-1]))
    node: Any = raw
    schema: Any = _SCHEMA
    done: list[str] = []
    i = 0
    while True:
        tok = tokens[i]
        if isinstance(tok, int) or tok not in schema:
            if isinstance(tok, str) and not done and tok in _LATER:
                _fail(where, f"{_LATER[tok]} are not available in this version of picin")
            _fail(where, f"no key {tok!r} in {'.'.join(done) or 'the scene'}")
        done.append(tok)
        sub = schema[tok]
        last = i == len(tokens) - 1
        if sub is None:
            if not last:
                _fail(where, f"{'.'.join(done)} is a value, not a table")
            node[tok] = value
            return
        if last:
            _fail(where, f"{'.'.join(done)} is {'a table' if isinstance(sub, dict) else 'an array'}; "
                         "set its keys one by one")
        if isinstance(sub, dict):
            node = node.setdefault(tok, {})
            if not isinstance(node, dict):
                _fail(where, f"{'.'.join(done)} is not a table in the scene")
            schema, i = sub, i + 1
            continue
        # An array of tables: the next token picks an entry by name or by index.
        entries = node.get(tok, [])
        sel = tokens[i + 1]
        if not isinstance(entries, list):
            _fail(where, f"{'.'.join(done)} is not an array of tables in the scene")
        if isinstance(sel, int):
            if sel >= len(entries):
                _fail(where, f"{'.'.join(done)} has {len(entries)} entries, no [{sel}]")
            node = entries[sel]
        else:
            hits = [e for e in entries if isinstance(e, dict) and e.get("name") == sel]
            if not hits:
                names = [e.get("name") for e in entries if isinstance(e, dict)]
                have = ", ".join(map(str, names)) if names else "none"
                _fail(where, f"no {tok} named {sel!r} (have: {have})")
            node = hits[0]
        if not isinstance(node, dict):
            _fail(where, f"{'.'.join(done)} entry {sel!r} is not a table")
        done.append(str(sel))
        schema, i = sub[0], i + 2
        if i >= len(tokens):
            _fail(where, f"{'.'.join(done)} is a table; set its keys one by one")


def _apply_overrides(raw: dict[str, Any], overrides: Overrides) -> None:
    if not overrides:
        return
    if isinstance(overrides, Mapping):
        for path, value in overrides.items():
            _set(raw, path, value)
        return
    if isinstance(overrides, str):
        overrides = [overrides]
    for item in overrides:
        path, eq, text = item.partition("=")
        if not eq:
            _fail(f"--set {item}", "expected KEY=VALUE")
        path = path.strip()
        _set(raw, path, _parse_value(path, text.strip()))


# ----------------------------------------------------------------------------- TOML writer

def _toml_value(v: Any) -> str:
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form; finite by validation
    return _fmt(v)


def _toml_table(lines: list[str], header: str | None, table: Mapping[str, Any], path: str) -> None:
    arrays = {k: v for k, v in table.items() if isinstance(v, list) and v and isinstance(v[0], dict)}
    values = {k: v for k, v in table.items() if k not in arrays and v != []}
    if header is not None:
        lines += ["", header]
    lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    for k, entries in arrays.items():
        sub = f"{path}.{k}" if path else k
        for e in entries:
            _toml_table(lines, f"[[{sub}]]", e, sub)


# ----------------------------------------------------------------------------- Scene

@dataclass(frozen=True)
class Scene:
    """A validated scene with every default filled in.

    Parameters
    ----------
    data : dict
        The resolved scene: sections ``simulation``, ``domain``, ``fluid``, ``gauge``,
        ``probe``, ``output``, in SI units (m, s, kg). Treat it as read-only.
    source : Path or None
        The file it was loaded from, if any.

    Examples
    --------
    >>> s = Scene.from_dict({"simulation": {"dimension": 2, "dx": 0.1, "t_end": 1.0},
    ...                      "domain": {"min": [0, 0], "max": [1, 1]},
    ...                      "fluid": {"region": [{"box": {"min": [0, 0], "max": [0.5, 0.5]}}]}})
    >>> s.data["simulation"]["particles_per_cell"], s.data["domain"]["gravity"]
    (4, [0.0, -9.81])
    """

    data: dict[str, Any]
    source: Path | None = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], overrides: Overrides = None, *,
                  source: str | Path | None = None) -> Scene:
        """Validate a scene given as nested dicts (the TOML structure); ``d`` is not modified.

        Raises
        ------
        SceneError
            One line, starting with the dotted key path of the first bad value.
        """
        raw = copy.deepcopy(dict(d))
        _apply_overrides(raw, overrides)
        return cls(_resolve(raw), None if source is None else Path(source))

    @classmethod
    def from_toml(cls, text: str, overrides: Overrides = None, *,
                  source: str | Path | None = None) -> Scene:
        """Parse and validate TOML text; a syntax error names the file (``source``) and line."""
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"{source or '<scene>'}: invalid TOML: {e}") from None
        return cls.from_dict(raw, overrides, source=source)

    @property
    def dimension(self) -> int:
        """2 or 3."""
        return int(self.data["simulation"]["dimension"])

    def with_overrides(self, overrides: Overrides) -> Scene:
        """A copy with ``--set``-style overrides applied and validated again."""
        return Scene.from_dict(self.data, overrides, source=self.source)

    def to_json(self) -> str:
        """The resolved scene as the JSON ``picin_rs._core.Simulation`` takes."""
        return json.dumps(self.data)

    def to_toml(self) -> str:
        """The resolved scene as a TOML file that loads back to the same ``data``."""
        lines = ["# Scene as resolved by picin: defaults and overrides included."]
        for section in _SECTIONS:
            v = self.data[section]
            if isinstance(v, list):
                _toml_table(lines, None, {section: v}, "")
            else:
                _toml_table(lines, f"[{section}]", v, section)
        return "\n".join(lines) + "\n"


def load_scene(path: str | Path, overrides: Overrides = None) -> Scene:
    """Load and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The scene, a TOML file (``shared/SCENE_FORMAT.md``).
    overrides : list of str, dict or None
        ``["simulation.dx=0.02", "gauge.g1.x=2.5"]`` (values parsed as TOML; a bare
        word is a string), or ``{"simulation.dx": 0.02}`` (values taken as they are).
        Array entries are addressed by name (``gauge.g1.x``) or index (``fluid.region[0].box.max``).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        The file is missing or not TOML (file and line named), or a key is bad (its
        dotted path named).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise SceneError(f"{p}: cannot read the scene: {reason}") from None
    return Scene.from_toml(text, overrides, source=p)
