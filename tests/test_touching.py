"""The compiled cell list behind geometric contact detection (issue 16), and its numpy version for
small sets: the same pairs, in the same order, as the definition |xj - xi| <= Ri + Rj + tol
evaluated on every pair; and the two give the same pairs, normals and overlaps, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from contactnet.analysis import touching
from contactnet.analysis.contacts import detect_contacts
from contactnet.io.frames import AtomFrame


@pytest.fixture(autouse=True, params=["numpy", "compiled"])
def search_path(request, monkeypatch):
    """Every test on both searches: the numpy one (small sets) and the compiled one."""
    monkeypatch.setattr(touching, "SMALL_SPHERES", 2**62 if request.param == "numpy" else -1)
    return request.param


def _brute_force(positions, radii, ids, tol):
    """Every pair tested (O(N²)): (id_i, id_j) with id_i < id_j, sorted."""
    d = np.linalg.norm(positions[None, :, :] - positions[:, None, :], axis=2)
    a, b = np.nonzero(np.triu(d <= radii[:, None] + radii[None, :] + tol, k=1))
    lo, hi = np.minimum(ids[a], ids[b]), np.maximum(ids[a], ids[b])
    order = np.lexsort((hi, lo))
    return lo[order], hi[order]


def _polydisperse(n, seed, spread=10.0, box=1.0):
    rng = np.random.default_rng(seed)
    base = 0.1 / (1.0 + spread)                                    # mean radius 0.05: many overlaps
    radii = rng.uniform(base, base * spread, n)
    positions = rng.uniform(0.0, box, (n, 3))
    ids = rng.permutation(np.arange(10, 10 + 3 * n, 3))          # shuffled, not 1..N
    return AtomFrame(0, ids, positions, radii)


@pytest.mark.parametrize("seed, spread", [(1, 1.0), (2, 10.0), (3, 40.0)])
def test_pairs_and_their_order_are_the_definitions(seed, spread):
    frame = _polydisperse(600, seed, spread)
    contacts = detect_contacts(frame, relative_tolerance=1e-3)
    lo, hi = _brute_force(frame.positions, frame.radii, frame.ids, contacts.tolerance)
    assert contacts.n > 300                                       # the sets do touch
    np.testing.assert_array_equal(contacts.id_i, lo)
    np.testing.assert_array_equal(contacts.id_j, hi)
    np.testing.assert_array_equal(frame.ids[contacts.index_i], contacts.id_i)
    # normals from i to j, exactly as computed from the two centres
    sep = frame.positions[contacts.index_j] - frame.positions[contacts.index_i]
    np.testing.assert_array_equal(contacts.normal, sep / np.linalg.norm(sep, axis=1)[:, None])


def test_a_far_outlier_widens_the_cells_and_loses_no_pair():
    frame = _polydisperse(400, 4, 5.0)
    positions = frame.positions.copy()
    positions[0] = [1e6, -1e6, 1e6]                               # a billion-cell grid otherwise
    far = AtomFrame(0, frame.ids, positions, frame.radii)
    contacts = detect_contacts(far)
    lo, hi = _brute_force(positions, frame.radii, frame.ids, contacts.tolerance)
    np.testing.assert_array_equal(contacts.id_i, lo)
    np.testing.assert_array_equal(contacts.id_j, hi)


def test_a_dense_packing_matches_the_kd_tree():
    rng = np.random.default_rng(5)
    side = 22
    g = np.arange(side, dtype=float)
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    positions = lattice * 0.999 + rng.normal(scale=0.003, size=lattice.shape)
    radii = rng.uniform(0.49, 0.51, len(positions))
    frame = AtomFrame(0, np.arange(1, len(positions) + 1), positions, radii)
    contacts = detect_contacts(frame)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2 * radii.max() + contacts.tolerance, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    keep = np.linalg.norm(positions[b] - positions[a], axis=1) <= radii[a] + radii[b] + contacts.tolerance
    expected = {(int(min(x, y)) + 1, int(max(x, y)) + 1) for x, y in zip(a[keep], b[keep])}
    assert contacts.pair_set() == expected and contacts.n == len(expected) > 10_000


@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e-120, 1e-160, 1e120])
def test_pairs_at_exactly_touching_distance_and_one_ulp_beyond(scale):
    # centres 2R apart (computed exactly: x = 0, 2R, 4R, ... on one axis) touch with tol = 0;
    # one ulp further they do not: the compiled test must agree with sqrt(d²) <= Ri + Rj
    # to the last bit, at any length scale
    r = 0.5 * scale
    x = np.array([0.0, 2 * r, 4 * r, np.nextafter(6 * r, np.inf), 50 * r])
    positions = np.column_stack([x, np.zeros(5), np.zeros(5)])
    frame = AtomFrame(0, np.arange(1, 6), positions, np.full(5, r))
    contacts = detect_contacts(frame, relative_tolerance=0.0)
    lo, hi = _brute_force(positions, frame.radii, frame.ids, 0.0)
    assert contacts.pair_set() == set(zip(lo.tolist(), hi.tolist()))
    if scale > 1e-150:                  # d² normal: the definition itself is exact here
        assert contacts.pair_set() == {(1, 2), (2, 3)}


@pytest.mark.parametrize("n, spread", [(2, 1.0), (300, 1.0), (2000, 10.0)])
def test_numpy_and_compiled_searches_agree_bit_for_bit(n, spread, monkeypatch):
    frame = _polydisperse(n, 11, spread, box=0.2 * n ** (1 / 3))
    positions, radii = frame.positions, frame.radii
    positions[-1] = positions[0]                                  # coincident centres: normal 0/1
    small = touching.numpy_touching_pairs(positions, radii, frame.ids, 1e-4)
    monkeypatch.setattr(touching, "SMALL_SPHERES", -1)
    compiled = touching.touching_pairs(positions, radii, frame.ids, 1e-4, chunks=3)
    assert len(small[0]) >= 1
    for got, want in zip(small, compiled):
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_a_cluster_in_widened_cells_leaves_numpy_for_the_compiled_search(monkeypatch):
    """3000 spheres in one small cluster and one far outlier: the widened cells put the cluster
    in a cell or two, millions of candidates for numpy, which gives way (None); the compiled
    search then finds the same pairs as the definition."""
    rng = np.random.default_rng(9)
    positions = rng.uniform(0.0, 0.5, (3000, 3))
    positions[0] = [1e7, 1e7, 1e7]
    radii = np.full(3000, 0.01)
    ids = np.arange(1, 3001)
    assert touching.numpy_touching_pairs(positions, radii, ids, 0.0) is None
    a, b, _, _ = touching.touching_pairs(positions, radii, ids, 0.0)
    lo, hi = _brute_force(positions, radii, ids, 0.0)
    assert len(a) > 100
    np.testing.assert_array_equal(ids[a], lo)
    np.testing.assert_array_equal(ids[b], hi)
