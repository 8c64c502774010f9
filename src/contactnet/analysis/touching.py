"""Pairs of spheres within a distance of touching, from a cell list compiled with numba.

Cells are at least as wide as the largest cut-off (2 R_max + tol), so every pair within it lies
in the same or an adjacent cell. The spheres are sorted by cell; each looks at its 27 cells for
partners of higher rank (rank = place in the stable order of the ids) whose centres lie within
Ri + Rj + tol, sorted by the partner's rank. The test is numpy's arithmetic, operation for
operation (d = sqrt((dx² + dy²) + dz²) as np.linalg.norm sums, against (Ri + Rj) + tol), so the
pairs, normals and overlaps are those the vectorised definition gives, bit for bit.

Two steps, each on chunks of consecutive cells run on both cores (contactnet.parallel): `search`
walks the spheres in cell order (neighbouring cells are neighbours in memory, whatever the
ids) and lists each one's partners; `place` writes them at their rows in (rank_i, rank_j)
order (a sphere's first row comes from a prefix sum of the counts by rank), so no global sort
is needed. A pair is found by its lower-ranked sphere only, in whichever chunk that one lies.

Small sets (up to SMALL_SPHERES) take the same cells in numpy (numpy_touching_pairs): the same
candidates, the same arithmetic, so the same pairs and values bit for bit, without loading numba.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from contactnet.parallel import run_chunks

# More cells than this many per sphere (a dilute or far-flung set) and the cells are widened.
_MAX_CELLS_PER_SPHERE = 4
# Spheres per chunk: ~5-10 ms of work, so the main thread answers a signal within that, and a
# chunk's hand-over (~10 µs) costs nothing beside it.
_SPHERES_PER_CHUNK = 20_000
# Up to this many spheres the pairs are found in numpy. Measured (jittered lattices of touching
# spheres, loaded machine, best of 5; compiled after numba is loaded): 2744 spheres 20 ms numpy
# / 10 ms compiled, 29 791 spheres 89 / 10 ms (~2.6 µs a sphere more). The first compiled call
# of a process loads numba (~1.2 s); this step's share, a sixth (six kernels on the analyze
# path, ~0.2 s), equals numpy's extra near 75 000 spheres. 20 000, the readers' bound
# (io.text_rows.SMALL_TOKENS in rows of 5), keeps a frame on one path.
SMALL_SPHERES = 20_000
# The numpy search holds its candidates at once (~50 bytes each): beyond this many a sphere
# (a packing has ~27, its neighbour cells' spheres) it gives way to the compiled search.
MAX_CANDIDATES_PER_SPHERE = 200


def _kernels():
    """The compiled loops (numba imported at first use, not when contactnet is)."""
    from contactnet.analysis import touching_kernels as kernels
    return kernels.sort_into_cells, kernels.search, kernels.place


def _chunk_cells(cell_start: np.ndarray, chunks: int) -> np.ndarray:
    """chunks + 1 cell boundaries that split the spheres (in cell order) into near-equal runs."""
    n = int(cell_start[-1])
    targets = np.linspace(0, n, chunks + 1).round().astype(np.int64)
    bounds = np.searchsorted(cell_start, targets, side="left")
    bounds[0], bounds[-1] = 0, cell_start.shape[0] - 1
    return bounds


class CellGrid(NamedTuple):
    """The spheres sorted into cells: dims (3,), cell_start (cells + 1,), members (the sphere
    of each place) and by_cell (x, y, z, radius, rank of each place)."""

    dims: np.ndarray
    cell_start: np.ndarray
    members: np.ndarray
    by_cell: np.ndarray


def _cell_geometry(positions: np.ndarray, radii: np.ndarray, n: int, tol: float):
    """Lowest corner, cell width (>= 2 R_max + tol) and cells per axis of the spheres' grid."""
    lo = positions.min(axis=0)
    extent = positions.max(axis=0) - lo
    width = max(2.0 * float(radii.max()) + tol, 1e-300)
    # dilute sets: widen the cells until there are at most a few per sphere (still >= the cut-off)
    while np.prod(np.floor(extent / width) + 1) > _MAX_CELLS_PER_SPHERE * n + 1000:
        width *= 2.0
    return lo, width, (np.floor(extent / width) + 1).astype(np.int64)


def cell_grid(positions: np.ndarray, radii: np.ndarray, ids: np.ndarray, tol: float) -> CellGrid:
    """The cell list of the spheres (n >= 1), cells at least 2 R_max + tol wide."""
    n = positions.shape[0]
    order = np.argsort(ids, kind="stable")
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    lo, width, dims = _cell_geometry(positions, radii, n, tol)
    sort_into_cells, _, _ = _kernels()
    # on a helper thread, as every kernel here: the main thread stays free for signals
    [cells] = run_chunks(lambda _: sort_into_cells(positions, radii, rank, lo, width, dims), 1, 1)
    return CellGrid(dims, *cells)


def touching_pairs(positions: np.ndarray, radii: np.ndarray, ids: np.ndarray, tol: float, *,
                   threads: int | None = None, chunks: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pairs with |xb - xa| <= Ra + Rb + tol, ids[a] before ids[b], ordered by (id of a, id
    of b): indices a (P,), b (P,), unit normals (xb - xa) / |xb - xa| (P, 3) and overlaps
    Ra + Rb - |xb - xa| (P,). threads: default thread_count(); chunks: default one per
    _SPHERES_PER_CHUNK spheres; both change the speed only, never the result."""
    n = positions.shape[0]
    if n < 2:
        return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if n <= SMALL_SPHERES and (pairs := numpy_touching_pairs(positions, radii, ids, tol)) is not None:
        return pairs
    dims, cell_start, members, by_cell = cell_grid(positions, radii, ids, tol)
    _, search, place = _kernels()
    chunks = max(1, n // _SPHERES_PER_CHUNK) if chunks is None else max(1, int(chunks))
    bounds = _chunk_cells(cell_start, chunks)
    found = run_chunks(lambda k: search(bounds[k], bounds[k + 1], cell_start, dims, by_cell, float(tol)),
                       chunks, threads)
    counts = np.concatenate([c for c, _ in found])          # by place (cell order)
    by_rank = np.empty(n, dtype=np.int64)
    by_rank[by_cell[:, 4].astype(np.int64)] = counts
    starts = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(by_rank, out=starts[1:])
    total = int(starts[-1])
    first = np.empty(total, dtype=np.int64)
    second = np.empty(total, dtype=np.int64)
    normal = np.empty((total, 3))
    overlap = np.empty(total)
    run_chunks(lambda k: place(cell_start[bounds[k]], found[k][0], found[k][1], members, by_cell, starts,
                               first, second, normal, overlap), chunks, threads)
    return first, second, normal, overlap


def numpy_touching_pairs(positions: np.ndarray, radii: np.ndarray, ids: np.ndarray, tol: float
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """touching_pairs in numpy (n >= 2, float64 arrays): the cells of the compiled search (the
    same cell of each sphere), each sphere paired with every sphere of higher rank in its 27
    cells, kept by the same test sqrt((dx² + dy²) + dz²) <= (Ri + Rj) + tol; then sorted by
    (rank a, rank b) and given the normals and overlaps of `place`'s arithmetic.

    None when the cells hold more than MAX_CANDIDATES_PER_SPHERE candidate pairs a sphere (a
    cluster in widened cells, beside a far outlier, or a few large spheres among many small):
    numpy would hold every candidate at once, the compiled search holds only the pairs found."""
    n = positions.shape[0]
    rank = np.empty(n, dtype=np.int64)
    rank[np.argsort(ids, kind="stable")] = np.arange(n)
    lo, width, dims = _cell_geometry(positions, radii, n, tol)
    cell = np.minimum(((positions - lo) // width).astype(np.int64), dims - 1)
    flat = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    members = np.argsort(flat, kind="stable")
    cell_start = np.searchsorted(flat[members], np.arange(int(np.prod(dims)) + 1))
    firsts, seconds = [], []
    budget = MAX_CANDIDATES_PER_SPHERE * n + 100_000
    for offset in np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), axis=-1).reshape(-1, 3):
        near = cell + offset
        inside = np.flatnonzero(((near >= 0) & (near < dims)).all(axis=1))
        other = (near[inside, 0] * dims[1] + near[inside, 1]) * dims[2] + near[inside, 2]
        start, count = cell_start[other], cell_start[other + 1] - cell_start[other]
        budget -= int(count.sum())
        if budget < 0:
            return None
        a = np.repeat(inside, count)
        # place k of a's run in that cell: start + (k - the run's first place in the flat list)
        b = members[np.repeat(start - np.cumsum(count) + count, count) + np.arange(int(count.sum()))]
        keep = rank[b] > rank[a]
        firsts.append(a[keep])
        seconds.append(b[keep])
    a, b = np.concatenate(firsts), np.concatenate(seconds)
    dx, dy, dz = (positions[b] - positions[a]).T
    d = np.sqrt(dx * dx + dy * dy + dz * dz)
    touching = np.flatnonzero(d <= radii[a] + radii[b] + tol)
    a, b = a[touching], b[touching]
    order = np.lexsort((rank[b], rank[a]))
    a, b, d = a[order], b[order], d[touching][order]
    normal = (positions[b] - positions[a]) / np.where(d > 0.0, d, 1.0)[:, None]
    return a, b, normal, radii[a] + radii[b] - d
