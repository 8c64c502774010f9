"""Rattlers and coordination (issue 13, item 6): the rattler threshold as an option, the
mechanical coordination Z_m, the rattler fraction, partial coordination by particle type, and
per-particle extra contacts (particle-wall contacts) counted toward Z and the rattler test.

Known answers, on the 8³ simple cubic lattice (corners 3 contacts, edge sites 4, face sites 5,
interior 6; M = 3·8²·7 = 1344 contacts):
- threshold 3: no rattler (every site has at least 3).
- threshold 4: every site is a rattler. Of any set of lattice sites, the lexicographically
  smallest (x, y, z) has no neighbour at x-1, y-1 or z-1 in the set, so at most 3 contacts:
  the iterative removal never stops before the set is empty. Only the iteration gets there
  (a single pass removes the 8 corners alone).
- a chain of 3 spheres standing out of the +x face: the end has 1 contact, and removing it leaves
  the next with 1: at the default threshold 2 the whole chain goes and Z_m is the lattice's.
- types by the parity of x + y + z: every contact joins the two types, so the partial
  coordination is off-diagonal and a type's total is M over its 256 particles.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from contactnet.analysis.contacts import ContactSet, detect_contacts
from contactnet.analysis.stats import coordination
from contactnet.cli import main
from contactnet.io import write_atom_dump
from contactnet.io.frames import AtomFrame

from test_analysis_lattices import simple_cubic


def _lattice():
    atoms = simple_cubic(8)
    return atoms, detect_contacts(atoms)


def test_the_rattler_threshold_is_applied_iteratively():
    atoms, contacts = _lattice()
    assert contacts.n == 1344
    three = coordination(contacts, atoms.n, rattler_threshold=3)
    assert three.n_rattlers == 0 and three.mean_without_rattlers == pytest.approx(2 * 1344 / 512, rel=1e-15)
    four = coordination(contacts, atoms.n, rattler_threshold=4)
    assert four.n_rattlers == 512 and four.rattler_fraction == 1.0 and four.mean_without_rattlers == 0.0
    assert four.mean == pytest.approx(2 * 1344 / 512, rel=1e-15)      # Z counts every particle
    assert coordination(contacts, atoms.n, rattler_threshold=0).n_rattlers == 0


def test_a_chain_out_of_the_lattice_unravels_at_the_default_threshold():
    atoms = _with_chain()
    contacts = detect_contacts(atoms)
    assert contacts.n == 1344 + 3
    coord = coordination(contacts, atoms.n)
    assert coord.rattler_threshold == 2 and coord.n_rattlers == 3
    assert coord.rattler[-3:].all() and not coord.rattler[:-3].any()
    assert coord.rattler_fraction == pytest.approx(3 / 515, rel=1e-15)
    assert coord.mean == pytest.approx(2 * 1347 / 515, rel=1e-15)
    assert coord.mean_without_rattlers == pytest.approx(2 * 1344 / 512, rel=1e-15)


def _with_chain():
    """The lattice and three spheres in a row out of its +x face (from a site on its edge)."""
    atoms, _ = _lattice()
    d = 2 * atoms.radii[0]
    face = atoms.positions[np.argmax(atoms.positions[:, 0] + 1e-9 * atoms.positions[:, 1])]
    chain = face + np.outer(np.arange(1, 4), [d, 0, 0])
    return AtomFrame(0, np.arange(1, atoms.n + 4), np.vstack([atoms.positions, chain]), np.full(atoms.n + 3, d / 2))


def test_partial_coordination_by_type_of_a_bipartite_lattice():
    atoms, contacts = _lattice()
    units = np.round((atoms.positions - atoms.positions.min(axis=0)) / (2 * atoms.radii[0])).astype(int)
    types = 1 + units.sum(axis=1) % 2
    by_type = coordination(contacts, atoms.n, types=types).by_type
    assert by_type.types.tolist() == [1, 2] and by_type.n_particles.tolist() == [256, 256]
    assert np.array_equal(by_type.partial, [[0.0, 1344 / 256], [1344 / 256, 0.0]])
    # a type's partial coordinations sum to its own mean coordination
    per_particle = coordination(contacts, atoms.n).per_particle
    assert by_type.partial[0].sum() == pytest.approx(per_particle[types == 1].mean(), rel=1e-15)


def _pair(extra=None, threshold=2):
    """Two particles touching each other only; particle 0 also rests on two walls."""
    contacts = ContactSet(0, np.array([1]), np.array([2]), np.array([0]), np.array([1]), np.array([[0, 0, 1.0]]),
                          np.zeros(1), np.ones(1), "pairs", "dump")
    return coordination(contacts, 2, rattler_threshold=threshold, extra_contacts=extra)


def test_wall_contacts_count_toward_z_and_hold_a_particle():
    without = _pair()
    assert without.n_rattlers == 2 and without.mean == 1.0 and not without.wall_contacts_counted
    walls = _pair(np.array([2, 0]))
    # Z = (2M + W)/N = (2 + 2)/2; particle 1 (one contact) is a rattler, particle 0 keeps its walls
    assert walls.mean == 2.0 and walls.per_particle.tolist() == [3, 1]
    assert walls.n_rattlers == 1 and walls.rattler.tolist() == [False, True]
    assert walls.mean_without_rattlers == 2.0 and walls.wall_contacts_counted
    with pytest.raises(ValueError, match="one count per particle"):
        _pair(np.array([1, 2, 3]))


def test_cli_rattler_threshold_is_applied_and_recorded(tmp_path, capsys):
    atoms, _ = _lattice()
    units = np.round((atoms.positions - atoms.positions.min(axis=0)) / (2 * atoms.radii[0])).astype(int)
    atoms.columns["type"] = 1 + units.sum(axis=1) % 2
    dump = tmp_path / "atoms.dump"
    write_atom_dump(dump, atoms, columns=("id", "type", "x", "y", "z", "radius"))
    out = tmp_path / "out"
    assert main(["analyze", str(dump), "-o", str(out), "--bootstrap", "2", "--no-figures",
                 "--rattler-threshold", "4"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rattler_threshold"] == 4 and summary["n_rattlers"] == 512
    assert summary["rattler_fraction"] == 1.0 and summary["mechanical_coordination_number"] == 0.0
    assert summary["coordination_by_type"]["partial"] == [[0.0, 5.25], [5.25, 0.0]]
    assert "fewer than 4 contacts" in capsys.readouterr().out


@pytest.mark.reliability
def test_cli_refuses_a_negative_rattler_threshold(tmp_path, capsys):
    atoms, _ = _lattice()
    dump = tmp_path / "atoms.dump"
    write_atom_dump(dump, atoms, columns=("id", "x", "y", "z", "radius"))
    with pytest.raises(SystemExit) as info:
        main(["analyze", str(dump), "-o", str(tmp_path / "out"), "--rattler-threshold", "-1"])
    assert info.value.code == 2
    assert "--rattler-threshold" in capsys.readouterr().err
