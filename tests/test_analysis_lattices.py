"""Lattice packings with known contacts, shared by the analysis tests (and checked here).

Ids are assigned in (z, y, x) lexicographic order, so a contact's normal n (from the smaller
id to the larger) has nz > 0, or nz = 0 and ny > 0, or nz = ny = 0 and nx > 0.
"""

from __future__ import annotations

import numpy as np

from contactnet.io.frames import AtomFrame

D = 0.002   # the paper's diameter [m]


def _frame(points_in_units: np.ndarray, unit: float, offset=(0.0, 0.0, 0.0), diameter: float = D,
           timestep: int = 0) -> AtomFrame:
    """Atoms at integer lattice points × unit (+ offset), ids in (z, y, x) order from 1."""
    order = np.lexsort((points_in_units[:, 0], points_in_units[:, 1], points_in_units[:, 2]))
    pts = points_in_units[order].astype(np.float64) * unit + np.asarray(offset, dtype=np.float64)
    n = pts.shape[0]
    return AtomFrame(timestep, np.arange(1, n + 1, dtype=np.int64), pts, np.full(n, diameter / 2.0),
                     velocities=np.zeros((n, 3)))


def simple_cubic(n: int, spacing: float = D, timestep: int = 0) -> AtomFrame:
    """n³ spheres of diameter D on a cubic lattice of `spacing`, filling the box
    [-n/2, n/2]² × [0, n] spacings (floor at z = 0, axis at x = y = 0) when spacing = D."""
    g = np.arange(n)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return _frame(pts, spacing, (spacing * (0.5 - n / 2), spacing * (0.5 - n / 2), spacing * 0.5),
                  timestep=timestep)


def fcc(cells: int) -> AtomFrame:
    """Face-centred cubic lattice of cells³ conventional cells, nearest-neighbour distance D."""
    g = np.arange(2 * cells)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    # FCC = integer points with an even coordinate sum, in units of half the cubic cell a/2
    pts = pts[pts.sum(axis=1) % 2 == 0]
    return _frame(pts, D / np.sqrt(2.0))


def sc_neighbour_pairs(n: int) -> set[tuple[int, int]]:
    """The id pairs of face-adjacent sites of simple_cubic(n): 3 n² (n-1) of them."""
    pairs = set()
    idx = lambda x, y, z: 1 + x + n * y + n * n * z     # ids in (z, y, x) order
    for z in range(n):
        for y in range(n):
            for x in range(n):
                if x + 1 < n:
                    pairs.add((idx(x, y, z), idx(x + 1, y, z)))
                if y + 1 < n:
                    pairs.add((idx(x, y, z), idx(x, y + 1, z)))
                if z + 1 < n:
                    pairs.add((idx(x, y, z), idx(x, y, z + 1)))
    return pairs


def test_simple_cubic_spacing_and_ids():
    frame = simple_cubic(3)
    assert frame.n == 27
    # ids follow (z, y, x): id 2 is one spacing along +x from id 1, id 4 along +y, id 10 along +z
    np.testing.assert_allclose(frame.positions[1] - frame.positions[0], [D, 0, 0], atol=1e-15)
    np.testing.assert_allclose(frame.positions[3] - frame.positions[0], [0, D, 0], atol=1e-15)
    np.testing.assert_allclose(frame.positions[9] - frame.positions[0], [0, 0, D], atol=1e-15)
    assert len(sc_neighbour_pairs(3)) == 3 * 9 * 2


def test_fcc_nearest_neighbour_distance_is_the_diameter():
    frame = fcc(2)
    p = frame.positions
    dist = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    np.fill_diagonal(dist, np.inf)
    # float rounding of the sqrt(2) unit only (1e-15 relative)
    np.testing.assert_allclose(dist.min(axis=1), D, rtol=1e-12)
