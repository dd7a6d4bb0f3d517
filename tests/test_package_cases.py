"""The case files ship inside the package (issue 12: `picin validate` works from an
installed wheel in any folder). One source: ``picin_rs/data/cases``; a checkout's
``cases/`` is a link to it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import picin_rs
from picin_rs import load_scene
from picin_rs.validate import cases_dir

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(picin_rs.__file__).resolve().parent


def test_cases_come_from_the_package_in_any_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PICIN_CASES_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    folder = cases_dir()
    scenes = sorted(folder.glob("*.toml"))  # stiff/ holds scenes refused on purpose
    print(folder, [p.relative_to(folder).as_posix() for p in scenes])
    assert folder == PACKAGE / "data" / "cases"
    assert {"dam_break_2d.toml", "hydrostatic.toml", "standing_wave.toml", "friction_block.toml",
            "wavemaker.toml", "caisson.toml", "missile.stl"} <= {p.name for p in folder.iterdir()}
    for p in scenes:  # each loads (its meshes found beside it)
        load_scene(p)
    monkeypatch.setenv("PICIN_CASES_DIR", str(tmp_path))
    assert cases_dir() == tmp_path


def test_the_checkouts_cases_are_the_packages() -> None:
    """In a checkout, cases/ holds the very files the package ships (a link, not a copy)."""
    if not (ROOT / "cases").exists():
        pytest.skip("not run from a checkout")
    ours = {p.relative_to(ROOT / "cases").as_posix(): p.read_bytes()
            for p in (ROOT / "cases").rglob("*") if p.is_file()}
    shipped = {p.relative_to(PACKAGE / "data" / "cases").as_posix(): p.read_bytes()
               for p in (PACKAGE / "data" / "cases").rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert ours == shipped


def test_validate_quick_in_an_empty_folder(tmp_path: Path) -> None:
    """A fresh process in an empty folder, no PICIN_CASES_DIR, nothing of a checkout
    above it: `picin validate --quick` finds its cases in the package."""
    pytest.importorskip("picin_rs._core")
    env = {k: v for k, v in os.environ.items() if k not in ("PICIN_CASES_DIR", "PICIN_VALIDATION_DIR")}
    env["PYTHONPATH"] = str(PACKAGE.parent)
    p = subprocess.run([sys.executable, "-m", "picin_rs.cli", "validate", "--quick", "--case", "friction",
                        "--out", "v"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    print(p.stderr)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "v" / "summary.md").is_file() and (tmp_path / "v" / "error_vs_runtime.png").is_file()
    assert "friction" in (tmp_path / "v" / "summary.md").read_text()
