"""The project stands alone (issue 12): reference data inside the package, nothing
read from a folder beside the checkout, examples that name real files, a licence,
and the core dependencies that `picin validate` needs from the first install.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import picin_rs
from picin_rs import cli
from picin_rs.analysis import load_reference, validation_dir

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(picin_rs.__file__).resolve().parent

#: Every file the package's data/validation/README.md lists, with its first data row.
REFERENCES = {
    "martin_moyce_1952_n2_2.csv": "0.41,1.11",
    "martin_moyce_1952_residual_height.csv": "0.56,0.94",
    "kleefsman_2005_spheric2.dat": "0.00002193 -45.9333333333",
}

# --- reference data ----------------------------------------------------------------

def test_reference_files_ship_inside_the_package() -> None:
    """In the package that is imported (an installed wheel in CI, else the source
    tree): every file, with its source named in the folder's README."""
    folder = PACKAGE / "data" / "validation"
    readme = (folder / "README.md").read_text(encoding="utf-8")
    for name, first_row in REFERENCES.items():
        text = (folder / name).read_text(encoding="utf-8")
        assert first_row in text, name
        assert f"`{name}`" in readme, f"{name} has no entry in data/validation/README.md"
    assert "Martin" in readme and "Kleefsman" in readme and "SPHERIC" in readme
    rows = (folder / "kleefsman_2005_spheric2.dat").read_text(encoding="utf-8").splitlines()[1:]
    assert len([r for r in rows if r.strip()]) == 7395  # as the README says


def test_spheric2_record_is_read_with_its_heights_in_gauge_order() -> None:
    """The file's header labels the water heights out of order (data/validation/README.md):
    the front reaches H3, H2, H1 in turn, and H4 is the reservoir, 0.55 m at rest."""
    from picin_rs.analysis import load_spheric2
    rec = load_spheric2()
    arrival = {g: float(rec["t"][np.flatnonzero(rec[g] > 0.02)[0]]) for g in ("H1", "H2", "H3")}
    print({g: round(v, 3) for g, v in arrival.items()}, "H4 from", rec["H4"][0], "to", rec["H4"][-1])
    assert list(rec) == ["t", *(f"P{k}" for k in range(1, 9)), "H1", "H2", "H3", "H4"]
    assert len(rec["t"]) == 7395
    assert arrival["H3"] < arrival["H2"] < arrival["H1"]
    assert abs(arrival["H3"] - 0.218) < 1e-3 and abs(arrival["H2"] - 0.368) < 1e-3 and abs(arrival["H1"] - 0.920) < 1e-3
    assert abs(rec["H4"][0] - 0.55) < 0.01 and rec["H4"][2000] < 0.2


def test_reference_loader_needs_no_checkout_and_no_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PICIN_VALIDATION_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    assert validation_dir() == PACKAGE / "data" / "validation"
    ref = load_reference("martin_moyce_1952_n2_2")
    assert list(ref) == ["T", "Z"] and len(ref["T"]) == 15 and ref["Z"][-1] == 4.11
    h = load_reference("martin_moyce_1952_residual_height.csv")
    assert list(h) == ["tau", "H"] and h["H"][0] == 0.94


def test_reference_loader_in_a_fresh_process_in_a_temp_dir(tmp_path: Path) -> None:
    """Another process, started in an empty folder with a clean environment: only
    the package itself is on its path (no checkout above the working directory)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PICIN_VALIDATION_DIR", "PYTHONPATH")}
    env["PYTHONPATH"] = str(PACKAGE.parent)
    code = ("import picin_rs.analysis as a; r = a.load_reference('martin_moyce_1952_n2_2'); "
            "print(a.validation_dir()); print(len(r['T']))")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    folder, n = p.stdout.split()
    assert Path(folder) == PACKAGE / "data" / "validation" and n == "15"


def test_the_environment_variable_still_overrides(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "mine.csv").write_text("# a comment\nx,y\n1,2\n3,4\n", encoding="utf-8")
    monkeypatch.setenv("PICIN_VALIDATION_DIR", str(tmp_path))
    assert load_reference("mine")["y"].tolist() == [2.0, 4.0]


# --- nothing reads a folder beside the checkout ------------------------------------------

# Built from pieces so that this file does not match itself: the parent's folder of
# that name, its validation/ or design notes as a path, or such a path built in code
# (`root / NAME / ...`, `os.path.join(root, NAME, ...)`); the planted test shows each.
_S = "sha" + "red"
_OUTSIDE = re.compile(r"\.\./" + _S + r"|\b" + _S + r"/(validation|SCENE_FORMAT|DESIGN)|[\"']" + _S + r"[\"']\s*[/,)]")
_SCANNED = ["python", "tests", "cases", "rust/src", "benchmarks", ".ci", "README.md", "BENCHMARKS.md",
            "pyproject.toml", "Cargo.toml"]


def _outside_references(root: Path, parts: list[str]) -> tuple[int, list[str]]:
    """(files read, `path:line: text` of each reference to the shared folder)."""
    files: list[Path] = []
    for part in parts:
        p = root / part
        files += [p] if p.is_file() else sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else []
    hits, read = [], 0
    for f in files:
        if "__pycache__" in f.parts or f.suffix in (".so", ".pyd", ".pyc", ".png", ".stl", ".dat"):
            continue
        read += 1
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if _OUTSIDE.search(line):
                hits.append(f"{f.relative_to(root)}:{i}: {line.strip()}")
    return read, hits


def test_the_scan_finds_a_planted_reference(tmp_path: Path) -> None:
    """The scanner is not blind: it reports each form a reference can take."""
    (tmp_path / "python").mkdir()
    (tmp_path / "python").mkdir(exist_ok=True)
    (tmp_path / "python" / "a.py").write_text(f"p = Path('..') / 'x'  # harmless\nq = '../{_S}/m.csv'\n")
    (tmp_path / "python" / "b.py").write_text(f'cand = d / "{_S}" / "validation"\n')
    (tmp_path / "python" / "c.py").write_text(f"os.path.join(top, '{_S}', 'validation')\n")
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "c.toml").write_text(f"# see {_S}/validation/README.md\n# a shared machine\n")
    (tmp_path / "README.md").write_text(f"the format is in `{_S}/SCENE_FORMAT.md`; Arc<T> is shared\n")
    read, hits = _outside_references(tmp_path, ["python", "cases", "README.md"])
    assert read == 5
    assert [h.split(":")[:2] for h in hits] == [["python/a.py", "2"], ["python/b.py", "1"], ["python/c.py", "1"],
                                                ["cases/c.toml", "1"], ["README.md", "1"]], hits


def test_nothing_in_the_project_reads_the_shared_folder() -> None:
    read, hits = _outside_references(ROOT, _SCANNED)
    # It did read the tree: the package, the tests, the cases, the core.
    assert read > 60, read
    assert not hits, "references to a folder beside the checkout:\n" + "\n".join(hits)


# --- examples name real files; licence; dependencies -------------------------------------

_CASE_PATH = re.compile(r"\bcases/[A-Za-z0-9_./-]*?\.(?:toml|stl)\b")


def _help(*args: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as e:
        cli.main([*args, "--help"])
    assert e.value.code == 0
    return out.getvalue()


def test_help_texts_and_docstrings_name_only_files_that_exist() -> None:
    texts = {f"picin {' '.join(a)} --help": _help(*a) for a in [(), ("run",), ("plot",), ("validate",), ("sweep",)]}
    assert "cases/" in texts["picin run --help"]  # the run examples name a case
    for f in sorted((ROOT / "python" / "picin_rs").glob("*.py")):
        texts[str(f.relative_to(ROOT))] = f.read_text(encoding="utf-8")  # docstrings, descriptions, comments
    texts["README.md"] = (ROOT / "README.md").read_text(encoding="utf-8")
    named = {(where, m) for where, text in texts.items() for m in _CASE_PATH.findall(text)}
    assert len({m for _, m in named}) >= 8, named  # the scan does see the examples
    missing = sorted(f"{where}: {m}" for where, m in named if not (ROOT / m).is_file())
    assert not missing, "examples naming files that do not exist:\n" + "\n".join(missing)


def test_a_help_example_runs_as_written(tmp_path: Path) -> None:
    """The first `picin run --help` example, its case resolved from the checkout."""
    pytest.importorskip("picin_rs._core")
    example = next(ln.strip() for ln in _help("run").splitlines() if ln.strip().startswith("picin run cases/"))
    args = example.split()[1:]
    args[args.index("--out") + 1] = str(tmp_path / "run")
    args[1] = str(ROOT / args[1])
    code = cli.main([*args, "--set", "simulation.t_end=0.02", "--set", "simulation.dx=0.05", "--quiet"])
    assert code in (0, None) and (tmp_path / "run" / "timeseries.csv").is_file()


def test_licence_is_mit() -> None:
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License") and "Copyright (c) 2026 the picin developers" in text
    assert 'license = { text = "MIT" }' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def test_validate_and_plot_need_nothing_beyond_the_core_install() -> None:
    """matplotlib and pillow are core dependencies, so `picin validate` draws its
    report after `pip install .`; the plot extra stays for old commands."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python < 3.11
        import tomli as tomllib
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    core = {re.split(r"[<>=;\s\[]", d, maxsplit=1)[0].lower() for d in project["dependencies"]}
    assert {"numpy", "meshio", "matplotlib", "pillow"} <= core, core
    assert "plot" in project["optional-dependencies"]
    import matplotlib  # noqa: F401  (installed with the package)
    import PIL  # noqa: F401
