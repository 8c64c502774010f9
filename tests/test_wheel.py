"""The wheel a user installs carries what the checkout has: the shipped cases and the deck
templates. Built from a copy of the tree (pip wheel --no-deps), installed into a fresh venv
that borrows the shared venv's dependencies, and run from a folder outside the repository."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# What setuptools reads to build the wheel (pyproject maps cases/ and liggghts_templates/ into the package).
TREE = ("pyproject.toml", "README.md", "src", "cases", "liggghts_templates")


def _run(argv: list, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    done = subprocess.run([str(a) for a in argv], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={"PATH": "/usr/bin:/bin", "HOME": str(cwd)})
    assert done.returncode == 0, f"{argv}\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """bin/ of a fresh venv with the wheel installed (its dependencies seen through a .pth)."""
    work = tmp_path_factory.mktemp("wheel")
    src = work / "tree"
    src.mkdir()
    for name in TREE:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(ROOT / name, src / name)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", work / "dist", src], work)
    wheel = next((work / "dist").glob("contactnet-*.whl"))
    venv = work / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], work)
    purelib = Path(_run([venv / "bin/python", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        work).stdout.strip())
    # numpy, scipy, ... from the shared venv; a plain path line adds no .pth of its own (not its editable contactnet)
    (purelib / "shared_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", venv / "bin/python", "install", "--no-deps", "--no-index", "-q",
          wheel], work)
    return venv / "bin"


@pytest.mark.slow
def test_the_wheel_runs_outside_the_repository(installed, tmp_path):
    where = _run([installed / "python", "-c", "import contactnet; print(contactnet.__file__)"], tmp_path).stdout
    assert str(installed.parent) in where, f"not the installed wheel: {where}"
    listed = _run([installed / "contactnet", "cases", "list"], tmp_path).stdout
    for name in ("paper/cylinder_centric", "smoke/cuboid_in_volume", "examples/annotated"):
        assert f"  {name}\n" in listed
    assert "--cases" in _run([installed / "contactnet", "paper", "--help"], tmp_path).stdout
    _run([installed / "contactnet", "cases", "copy", "smoke/cuboid_in_volume", "mine"], tmp_path)
    assert "ok: the time step" in _run([installed / "contactnet", "check", "mine/cuboid_in_volume.toml"], tmp_path).stdout
    # the deck templates come from the wheel too
    _run([installed / "contactnet", "generate", "mine/cuboid_in_volume.toml", "-o", "deck"], tmp_path)
    assert (tmp_path / "deck/in.deck").is_file()
