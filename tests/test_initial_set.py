"""One overlap check for an initial particle set, the same for both engines (issue 12): LIGGGHTS
accepted a 50 % overlap and crashed on coincident spheres; the mini DEM refused beyond 5 %.
Now engines.initial_set refuses it for both, naming the particles, before anything is written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import load_case
from contactnet.engines.initial_set import OVERLAP_LIMIT_FRACTION, overlapping_pairs, read_initial_state
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.minidem.initial_state import initial_state
from contactnet.errors import ContactnetError
from contactnet.io import write_atom_dump
from contactnet.io.frames import AtomFrame
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases/smoke/cylinder_in_volume.toml"
COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")


def _frame(positions, r) -> AtomFrame:
    x = np.asarray(positions, float)
    n = len(x)
    return AtomFrame(0, np.arange(1, n + 1) * 10, x, np.full(n, r), velocities=np.zeros((n, 3)),
                     columns={"type": np.ones(n, dtype=np.int64)})


def _pair(r: float, overlap_fraction: float) -> list[list[float]]:
    """Two spheres on the floor overlapping by overlap_fraction of r, plus a free third one."""
    gap = 2 * r - overlap_fraction * r
    return [[0.0, 0.0, r], [gap, 0.0, r], [0.0, 3 * r, r]]


def _both_engines(tmp_path, frame, case, params):
    """What each engine's entry does with the set: the deck renderer and the mini DEM's state."""
    return {"liggghts": lambda: render_deck(case, params, tmp_path / "deck", initial=frame),
            "minidem": lambda: initial_state(frame, case, params.geometry)}


@pytest.mark.parametrize("engine", ["liggghts", "minidem"])
@pytest.mark.parametrize("fraction", [0.06, 0.5, 2.0])     # 2.0: coincident centres
def test_deep_overlaps_are_refused_alike(engine, fraction, tmp_path):
    case = load_case(CASE)
    params = derive(case)
    r = case.particles.radius
    entry = _both_engines(tmp_path, _frame(_pair(r, fraction), r), case, params)[engine]
    with pytest.raises(ContactnetError) as info:
        entry()
    assert f"more than {OVERLAP_LIMIT_FRACTION:.0%}" in info.value.what and "id(s) 10, 20" in info.value.what
    assert info.value.fix
    assert not (tmp_path / "deck" / "in.deck").exists()


@pytest.mark.parametrize("engine", ["liggghts", "minidem"])
def test_shallow_overlap_is_accepted_alike(engine, tmp_path):
    case = load_case(CASE)
    params = derive(case)
    r = case.particles.radius
    # 4 %: below the 5 % limit (a settled bed overlaps by ~0.1 %)
    entry = _both_engines(tmp_path, _frame(_pair(r, 0.04), r), case, params)[engine]
    assert entry() is not None


def test_overlapping_pairs_match_brute_force():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 0.02, (400, 3))
    r = rng.uniform(0.0008, 0.0012, 400)
    i, j, depth = overlapping_pairs(x, r)
    a, b = np.triu_indices(400, 1)
    d = r[a] + r[b] - np.linalg.norm(x[a] - x[b], axis=1)
    brute = {(p, q) for p, q, v in zip(a, b, d) if v > 0}
    assert set(zip(i.tolist(), j.tolist())) == brute and brute
    assert np.all(depth > 0)


def test_read_initial_state_checks_overlaps_for_any_caller():
    case = load_case(CASE)
    r = case.particles.radius
    with pytest.raises(ContactnetError, match="overlap"):
        read_initial_state(_frame(_pair(r, 0.5), r), case, derive(case).geometry)


def test_generate_refuses_a_coincident_initial_set_through_the_cli(tmp_path):
    case = load_case(CASE)
    r = case.particles.radius
    dump = tmp_path / "initial.dump"
    write_atom_dump(dump, _frame([[0, 0, r], [0, 0, r]], r), columns=COLUMNS)
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "generate", str(CASE), "-o", str(tmp_path / "run"),
                           "--initial", str(dump)], capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "overlap by more than 5%" in done.stderr and "id(s) 10, 20" in done.stderr
    assert str(dump) in done.stderr and not (tmp_path / "run" / "in.deck").exists()
