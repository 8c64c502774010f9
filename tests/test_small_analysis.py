"""The small-input path of `contactnet analyze` (issue 16): a frame of a few thousand spheres is
read, analysed and written without numba, scipy, pandas or matplotlib (their start-up is most
of a small analysis), and gives the outputs of the compiled path.

Each kernel on the analyze path has a numpy version below a size bound (io.text_rows.SMALL_TOKENS,
io.text_lines.SMALL_LINES, touching.SMALL_SPHERES, resample.SMALL_DRAWS,
measure_noise.SMALL_CONTACTS, csv_text.SMALL_ROWS); the second test moves every bound below
the frame, so the same frame takes the compiled path, and compares the outputs.
"""

from __future__ import annotations

import gzip
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis import measure_noise, resample, touching
from contactnet.analysis.pipeline import analyze
from contactnet.io import csv_text, text_lines, text_rows, write_atom_dump
from contactnet.io.frames import AtomFrame

SRC = Path(__file__).resolve().parents[1] / "src"
# (meshio: ~0.2 s of import for all its formats; io.vtu_writer writes the VTU files without it)
HEAVY = ("numba", "scipy", "pandas", "matplotlib", "meshio")


def _lattice_dump(path: Path, side: int = 8, seed: int = 3) -> Path:
    """A jittered simple-cubic lattice of touching spheres (each has ~6 contacts), as a dump."""
    g = np.arange(side, dtype=float)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    radius = 0.001
    positions = (grid + 0.5) * (2 * radius * 0.999) + np.random.default_rng(seed).normal(scale=2e-6, size=grid.shape)
    positions[:, :2] -= side * radius
    frame = AtomFrame(0, np.arange(1, len(grid) + 1), positions, np.full(len(grid), radius))
    write_atom_dump(path, frame, columns=("id", "x", "y", "z", "radius"))
    return path


def test_a_small_analysis_without_figures_imports_no_numba_scipy_pandas_matplotlib_or_meshio(tmp_path):
    dump = _lattice_dump(tmp_path / "atoms.dump")
    script = ("import runpy, sys\n"
              f"sys.argv = ['contactnet', 'analyze', {str(dump)!r}, '-o', {str(tmp_path / 'out')!r}, '--no-figures']\n"
              "try:\n    runpy.run_module('contactnet', run_name='__main__')\n"
              "except SystemExit as exc:\n    assert not exc.code, exc.code\n"
              f"print('IMPORTED:', *sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "out" / "contacts.csv.gz").is_file() and (tmp_path / "out" / "summary.json").is_file()
    assert done.stdout.splitlines()[-1] == "IMPORTED:", done.stdout[-500:]


def _numbers(value, path=""):
    """Every number of a JSON tree by its path (strings and the like left out)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, f"{path}/{k}")
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from _numbers(v, f"{path}/{k}")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path, float(value)


def test_the_small_and_the_compiled_paths_give_the_same_outputs(tmp_path, monkeypatch):
    dump = _lattice_dump(tmp_path / "atoms.dump")
    small = tmp_path / "small"
    analyze([dump], small, figures=False, progress=lambda _m: None)
    for module, bound in ((text_rows, "SMALL_TOKENS"), (text_lines, "SMALL_LINES"), (touching, "SMALL_SPHERES"),
                          (resample, "SMALL_DRAWS"), (measure_noise, "SMALL_CONTACTS"), (csv_text, "SMALL_ROWS")):
        monkeypatch.setattr(module, bound, -1)
    compiled = tmp_path / "compiled"
    analyze([dump], compiled, figures=False, progress=lambda _m: None)
    # contacts, their normals, angles, overlaps and forces: the same text (contact-like values)
    assert gzip.decompress((small / "contacts.csv.gz").read_bytes()) == \
        gzip.decompress((compiled / "contacts.csv.gz").read_bytes())
    with np.load(small / "maps.npz") as a, np.load(compiled / "maps.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:                       # the map and its bootstrap: exact sums
            nan = a[name].dtype.kind == "f"
            assert np.array_equal(a[name], b[name], equal_nan=nan), name
    a = dict(_numbers(json.loads((small / "summary.json").read_text())))
    b = dict(_numbers(json.loads((compiled / "summary.json").read_text())))
    assert a.keys() == b.keys()
    # the network noise sums the same products in another order (BLAS blocks against loops):
    # ~1e-13 relative measured; 1e-9 leaves margin, and a wrong term moves a value by 1e-3 or
    # more. Every other number is computed the same way on both paths: equal.
    for key in a:
        if "noise" in key or key.endswith("/se") or "se_contact" in key or "band_95" in key:
            assert math.isclose(a[key], b[key], rel_tol=1e-9, abs_tol=1e-15), (key, a[key], b[key])
        else:
            assert a[key] == b[key], (key, a[key], b[key])


def test_the_command_line_runs_blas_on_one_thread_unless_the_user_says_otherwise():
    # set before numpy loads OpenBLAS (cli.py): narrow bootstrap products are slower threaded
    import os
    probe = "import contactnet.cli, numpy, os; print(os.environ['OPENBLAS_NUM_THREADS'])"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1] / "src")
    assert subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True).stdout.strip() == "1"
    env["OPENBLAS_NUM_THREADS"] = "2"
    assert subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True).stdout.strip() == "2"
