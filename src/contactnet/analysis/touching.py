"""Pairs of spheres within a distance of touching, from a cell list compiled with numba.

Cells are at least as wide as the largest cut-off (2 R_max + tol), so every pair within it lies
in the same or an adjacent cell. Each sphere looks at its 27 cells for partners of higher rank
(rank = place in the stable order of the ids) whose centres lie within Ri + Rj + tol, and writes
them sorted by the partner's rank: the pairs come out ordered by (rank_i, rank_j) with no global
sort. The test is numpy's arithmetic, operation for operation (d = sqrt((dx² + dy²) + dz²) as
np.linalg.norm sums, against (Ri + Rj) + tol), so the pairs, separations and distances are
those the vectorised definition gives, bit for bit. Two passes (count, then fill) over the
spheres, on one core: numba's parallel threads would outlive the call, and a signal sent to the
process may then land on one of them (and be handled late; engines.interrupt relies on it).
"""

from __future__ import annotations


import numpy as np

# More cells than this many per sphere (a dilute or far-flung set) and the cells are widened.
_MAX_CELLS_PER_SPHERE = 4


def _kernels():
    """The compiled loops (numba imported at first use, not when contactnet is)."""
    from contactnet.analysis import touching_kernels as kernels
    return kernels.count, kernels.fill, kernels.sort_into_cells


def touching_pairs(positions: np.ndarray, radii: np.ndarray, ids: np.ndarray,
                   tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pairs with |xb - xa| <= Ra + Rb + tol, ids[a] before ids[b], ordered by (id of a, id
    of b): indices a (P,), b (P,), separations xb - xa (P, 3) and distances (P,)."""
    n = positions.shape[0]
    if n < 2:
        return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    order = np.argsort(ids, kind="stable").astype(np.int64, copy=False)
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    lo = positions.min(axis=0)
    extent = positions.max(axis=0) - lo
    width = max(2.0 * float(radii.max()) + tol, 1e-300)
    # dilute sets: widen the cells until there are at most a few per sphere (still >= the cut-off)
    while np.prod(np.floor(extent / width) + 1) > _MAX_CELLS_PER_SPHERE * n + 1000:
        width *= 2.0
    dims = (np.floor(extent / width) + 1).astype(np.int64)
    count, fill, sort_into_cells = _kernels()
    cell_of, cell_start, members = sort_into_cells(positions, lo, width, dims)
    # ranks are below 2**53, exact as float64 beside the coordinates
    by_cell = np.column_stack([positions[members], radii[members], rank[members].astype(np.float64)])
    args = (order, positions, radii, rank, cell_of, cell_start, members, dims, float(tol), by_cell)
    starts = np.cumsum(count(*args))
    first = np.empty(starts[-1], dtype=np.int64)
    second = np.empty(starts[-1], dtype=np.int64)
    separation = np.empty((starts[-1], 3))
    distance = np.empty(starts[-1])
    fill(*args, starts, first, second, separation, distance)
    return first, second, separation, distance
