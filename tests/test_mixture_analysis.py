"""Mixture analysis on frames built here: contacts, partial coordination and maps by type pair,
and segregation by size against height, against counts and heights worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from contactnet.analysis.contacts import detect_contacts
from contactnet.analysis.mixture import mixture_measures, segregation, type_pairs
from contactnet.analysis.pipeline import analyze_frames
from contactnet.io.frames import AtomFrame

R_SMALL, R_LARGE = 0.0008, 0.0012


def _frame(positions, radii, types) -> AtomFrame:
    positions = np.asarray(positions, float)
    return AtomFrame(timestep=0, ids=np.arange(1, len(positions) + 1), positions=positions,
                     radii=np.asarray(radii, float), columns={"type": np.asarray(types, np.int64)})


def _chain() -> AtomFrame:
    """Along x, touching in a row: small, small, large, large, large, small. Contacts:
    1-1 once (s-s), 1-2 twice (s-L, L-s), 2-2 twice (L-L, L-L)."""
    radii = [R_SMALL, R_SMALL, R_LARGE, R_LARGE, R_LARGE, R_SMALL]
    x, positions = 0.0, []
    for k, r in enumerate(radii):
        if k:
            x += radii[k - 1] + r
        positions.append((x, 0.0, 0.01))
    return _frame(positions, radii, [1, 1, 2, 2, 2, 1])


def test_partial_coordination_counts_each_pair_from_both_sides():
    atoms = _chain()
    contacts = detect_contacts(atoms)
    assert contacts.n == 5
    pairs = type_pairs(atoms.columns["type"], contacts, None)
    assert pairs.types.tolist() == [1, 2] and pairs.particles.tolist() == [3, 3]
    assert pairs.contacts.tolist() == [[1, 2], [2, 2]]
    # Z_11 = 2 x 1 / 3, Z_12 = 2 / 3, Z_21 = 2 / 3, Z_22 = 2 x 2 / 3
    assert pairs.partial_coordination == pytest.approx(np.array([[2, 2], [2, 4]]) / 3.0, rel=1e-15)
    # the partial numbers make up the mean coordination 2 C / N
    z = sum(pairs.particles[a] / 6 * pairs.partial_coordination[a].sum() for a in range(2))
    assert z == pytest.approx(2 * 5 / 6, rel=1e-15)
    # each type pair's map holds its own contacts, twice (n and -n)
    assert {k: int(m.counts.sum()) for k, m in pairs.maps.items()} == {"1-1": 2, "1-2": 4, "2-2": 4}
    assert pairs.to_json()["contacts"] == {"1-1": 1, "1-2": 2, "2-2": 2}


def test_segregation_index_of_large_over_small_by_hand():
    """Three small at z = 1, 2, 3 mm, three large at 7, 8, 9 mm: <z>_small = 2, <z>_large = 8,
    S = 2 (8 - 2) / (8 + 2) = 1.2; mixed heights give S = 0; the large below give S < 0."""
    z_small, z_large = [0.001, 0.002, 0.003], [0.007, 0.008, 0.009]
    x = [(0.003 * k, 0.0, z) for k, z in enumerate(z_small + z_large)]
    radii = [R_SMALL] * 3 + [R_LARGE] * 3
    seg = segregation(np.array(x), np.array(radii))
    assert seg.index == pytest.approx(1.2, rel=1e-12)
    assert seg.split_diameter == pytest.approx(R_SMALL + R_LARGE, rel=1e-15)
    assert seg.correlation > 0.9
    assert int(seg.particles.sum()) == 6
    # band means: the lowest band holds only small ones, the highest only large ones
    assert seg.mean_diameter[0] == pytest.approx(2 * R_SMALL) and seg.mean_diameter[-1] == pytest.approx(2 * R_LARGE)
    mixed = segregation(np.array([(0.0, 0.0, z) for z in (0.001, 0.002, 0.002, 0.001)]),
                        np.array([R_SMALL, R_SMALL, R_LARGE, R_LARGE]))
    assert mixed.index == pytest.approx(0.0, abs=1e-15)
    sunk = segregation(np.array(x), np.array(radii[::-1]))
    assert sunk.index == pytest.approx(-1.2, rel=1e-12)


def test_one_type_of_one_size_is_no_mixture():
    chain = _chain()
    one = _frame(chain.positions, np.full(6, R_SMALL), np.ones(6))
    assert mixture_measures(one, detect_contacts(one), None) is None
    assert segregation(one.positions, one.radii) is None


def test_summary_has_the_mixture_only_for_a_mixture():
    chain = _chain()
    mixed = analyze_frames(chain, None, None, bootstrap=0, figures=False, progress=lambda *_: None)
    assert mixed.summary["mixture"]["type_pairs"]["partial_coordination"]["2-2"] == pytest.approx(4 / 3)
    assert mixed.summary["mixture"]["segregation"] is not None
    # geometric contacts with forces from overlaps: one E* serves every type pair, and it says so
    assert mixed.contacts.force_source == "overlap" and any("one E* for every type pair" in n for n in mixed.notes)
    one = _frame(chain.positions, np.full(6, R_SMALL), np.ones(6))
    assert "mixture" not in analyze_frames(one, None, None, bootstrap=0, figures=False,
                                           progress=lambda *_: None).summary
