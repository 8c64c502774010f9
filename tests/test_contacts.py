"""Contacts from positions (eq 7 with a print-precision tolerance) and from pair dumps."""

from __future__ import annotations

import numpy as np
import pytest

from contactnet.analysis.contacts import (build_contacts, contacts_from_pairs, detect_contacts,
                                 print_precision_tolerance)
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.case.materials import RAPESEED
from contactnet.physics import contact_law

from test_analysis_lattices import D, fcc, sc_neighbour_pairs, simple_cubic

LAW = contact_law("pair", RAPESEED, RAPESEED, D / 2, 0.3, "paper")


def test_geometric_detection_finds_exactly_the_simple_cubic_neighbours():
    contacts = detect_contacts(simple_cubic(5))
    assert contacts.source == "positions"
    assert contacts.pair_set() == sc_neighbour_pairs(5)
    assert contacts.n == 3 * 25 * 4
    assert np.all(contacts.id_i < contacts.id_j)
    # touching spheres: zero overlap up to the rounding of lattice coordinates (1e-18 m)
    np.testing.assert_allclose(contacts.overlap, 0.0, atol=1e-17)


def test_fcc_interior_sites_have_twelve_geometric_contacts():
    frame = fcc(3)
    contacts = detect_contacts(frame)
    per_site = np.bincount(contacts.index_i, minlength=frame.n) + np.bincount(contacts.index_j, minlength=frame.n)
    lo, hi = frame.positions.min(axis=0), frame.positions.max(axis=0)
    interior = np.all((frame.positions > lo + 0.5 * D) & (frame.positions < hi - 0.5 * D), axis=1)
    assert interior.sum() > 0
    assert np.all(per_site[interior] == 12)
    np.testing.assert_allclose(np.linalg.norm(contacts.normal, axis=1), 1.0, rtol=1e-15)


def test_tolerance_decides_a_gap_smaller_or_larger_than_it():
    # spheres a gap of 5e-7 d apart: within a 1e-6 d tolerance, outside a 1e-7 d one
    frame = simple_cubic(3, spacing=D * (1 + 5e-7))
    assert detect_contacts(frame, relative_tolerance=1e-6).n == 3 * 9 * 2
    assert detect_contacts(frame, relative_tolerance=1e-7).n == 0


def test_print_precision_tolerance_recovers_contacts_of_g_printed_positions():
    exact = simple_cubic(6)
    offset = np.array([0.0123456789, -0.0098765432, 0.0031415926])
    printed = np.vectorize(lambda v: float(f"{v:g}"))(exact.positions + offset)
    frame = AtomFrame(0, exact.ids, printed, exact.radii)
    tol = print_precision_tolerance(printed, D)
    # |x| < 0.1 m printed with 6 digits: half unit 5e-8 m, distance error <= 2 sqrt(3) 5e-8 m
    assert tol == pytest.approx(2 * np.sqrt(3) * 5e-8 / D)
    assert detect_contacts(frame, relative_tolerance=0.0).n < 3 * 36 * 5     # rounding loses some
    assert detect_contacts(frame, relative_tolerance=tol).pair_set() == sc_neighbour_pairs(6)


def test_forces_from_overlaps_are_the_elastic_kuwabara_kono_term():
    frame = simple_cubic(3, spacing=D * (1 - 1e-3))
    contacts = detect_contacts(frame, law=LAW)
    assert contacts.force_source == "overlap"
    np.testing.assert_allclose(contacts.overlap, 1e-3 * D, rtol=1e-9)
    # k = 4/3 E* sqrt(R*) with the paper's E* = E/(2(1-ν)) and R* = R/2 (PHYSICS.md), F = k δ^1.5
    e_star = RAPESEED.youngs_modulus / (2 * (1 - RAPESEED.poisson_ratio))
    k = 4 / 3 * e_star * np.sqrt(D / 4)
    np.testing.assert_allclose(contacts.normal_force, k * (1e-3 * D) ** 1.5, rtol=1e-6)


def _pair_frame(atoms: AtomFrame, pairs, with_pos=True, force_normal=None, delta=None, step=0) -> ContactFrame:
    i = np.array([p[0] for p in pairs]) - 1
    j = np.array([p[1] for p in pairs]) - 1
    return ContactFrame(step, atoms.ids[i], atoms.ids[j],
                        pos_i=atoms.positions[i] if with_pos else None,
                        pos_j=atoms.positions[j] if with_pos else None,
                        force_normal=force_normal, delta=delta)


def test_pair_dump_normals_from_dump_positions_or_atom_positions_agree():
    atoms = simple_cubic(3)
    pairs = sorted(sc_neighbour_pairs(3))
    a = contacts_from_pairs(_pair_frame(atoms, pairs, with_pos=True), atoms)
    b = contacts_from_pairs(_pair_frame(atoms, pairs, with_pos=False), atoms)
    assert a.source == b.source == "pairs"
    np.testing.assert_array_equal(a.normal, b.normal)
    assert a.pair_set() == detect_contacts(atoms).pair_set()
    # index arrays point at the atoms of the ids
    np.testing.assert_array_equal(atoms.ids[a.index_i], a.id_i)


def test_pair_dump_forces_from_force_normal_or_from_delta():
    atoms = simple_cubic(2)
    pairs = sorted(sc_neighbour_pairs(2))
    m = len(pairs)
    fn = np.tile([[3.0, 4.0, 0.0]], (m, 1))
    delta = np.full(m, 2e-6)
    dumped = contacts_from_pairs(_pair_frame(atoms, pairs, force_normal=fn, delta=delta), atoms, law=LAW)
    assert dumped.force_source == "dump"
    np.testing.assert_allclose(dumped.normal_force, 5.0)       # |(3, 4, 0)|
    from_overlap = contacts_from_pairs(_pair_frame(atoms, pairs, force_normal=fn, delta=delta), atoms,
                                       force_from="overlap", law=LAW)
    np.testing.assert_allclose(from_overlap.normal_force, LAW.k * 2e-6 ** 1.5, rtol=1e-12)
    np.testing.assert_allclose(from_overlap.overlap, 2e-6)
    with pytest.raises(ContactnetError, match="force_normal"):
        contacts_from_pairs(_pair_frame(atoms, pairs), atoms, force_from="dump", law=LAW)


def test_contact_ids_missing_from_the_atom_frame_are_a_user_error():
    atoms = simple_cubic(2)
    frame = ContactFrame(0, np.array([1, 2]), np.array([2, 99]),
                         pos_i=np.zeros((2, 3)), pos_j=np.ones((2, 3)))
    with pytest.raises(ContactnetError, match="not in the atom frame") as err:
        contacts_from_pairs(frame, atoms)
    assert "99" in err.value.what


def test_auto_source_prefers_the_pair_dump():
    atoms = simple_cubic(2)
    pairs = _pair_frame(atoms, [(1, 2)])
    assert build_contacts(atoms, pairs).n == 1 and build_contacts(atoms, pairs).source == "pairs"
    assert build_contacts(atoms, None).n == 12 and build_contacts(atoms, None).source == "positions"
    with pytest.raises(ContactnetError):
        build_contacts(atoms, None, contacts_from="pairs")


def _with_a_twin(atoms: AtomFrame) -> AtomFrame:
    """The lattice with its first particle written a second time under a new id (same centre)."""
    twin_id = int(atoms.ids.max()) + 1
    return AtomFrame(0, np.append(atoms.ids, twin_id), np.vstack([atoms.positions, atoms.positions[:1]]),
                     np.append(atoms.radii, atoms.radii[0]))


def test_particles_at_the_same_centre_are_refused_by_name_from_positions():
    # a zero branch vector has no normal: it used to be counted at (phi, theta) = (0, pi/2),
    # the equator, where the maps' strongest claims are judged
    atoms = _with_a_twin(simple_cubic(3))
    with pytest.raises(ContactnetError, match=rf"1 contact\(s\) join two particles at the same centre.*"
                                              rf"ids {int(atoms.ids[0])}-{int(atoms.ids[-1])}"):
        detect_contacts(atoms)


def test_particles_at_the_same_centre_are_refused_by_name_from_pairs():
    atoms = _with_a_twin(simple_cubic(3))
    twin = len(atoms.ids) - 1
    with pytest.raises(ContactnetError, match=rf"ids {int(atoms.ids[0])}-{int(atoms.ids[twin])}"):
        contacts_from_pairs(_pair_frame(atoms, [(1, twin + 1), (1, 2)], with_pos=False), atoms)   # 1-based
