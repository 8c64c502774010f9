"""Neighbour search: a cell list with a skin, rebuilt only when a particle has moved more than
half the skin since the last build (LIGGGHTS `neigh_modify check yes`), and the contact
history carried over a rebuild by pair key.

A pair is stored once, with the lower particle id first, so that the sign of its shear
history means the same thing before and after a rebuild. The list is in key (id) order, or,
when the particles have just been put in cell order (spatial_order, LIGGGHTS `atom_modify
sort`), in the order of the particles' places in memory, so that the pair loop walks the
particle arrays forwards instead of jumping about them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactnet.engines.minidem import kernels

# the 27 cells around and including a cell, as (dx, dy, dz) offsets
_OFFSETS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)])


def cell_list_pairs(x: np.ndarray, radius: np.ndarray, skin: float) -> tuple[np.ndarray, np.ndarray]:
    """All index pairs (i, j), i < j, whose surfaces are closer than `skin`: |xi - xj| < ri + rj + skin.

    Particles are binned into cubic cells at least as large as the largest cut-off, and each
    particle is compared with the occupants of its 27 surrounding cells only: the compiled
    loop of kernels.py where numba is installed (O(N) memory), numpy_cell_list_pairs otherwise.
    """
    if x.shape[0] < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if kernels.AVAILABLE:
        return kernels.cell_list_pairs(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(radius, dtype=float),
                                       float(skin))
    return numpy_cell_list_pairs(x, radius, skin)


def spatial_order(x: np.ndarray, cell: float) -> np.ndarray:
    """A permutation that puts the particles in cell order (cubic cells of side `cell`, the axis
    with the most cells slowest): neighbours in space become neighbours in memory."""
    if x.shape[0] == 0:
        return np.zeros(0, np.int64)
    if kernels.AVAILABLE:
        return kernels.cell_order(np.ascontiguousarray(x, dtype=float), float(cell))
    lo = x.min(axis=0)
    coord = np.floor((x - lo) / cell).astype(np.int64)
    slow = np.argsort(-(coord.max(axis=0) + 1), kind="stable")
    # lexsort sorts by its last key first: the slowest axis goes last
    return np.lexsort((coord[:, slow[2]], coord[:, slow[1]], coord[:, slow[0]]))


def numpy_cell_list_pairs(x: np.ndarray, radius: np.ndarray, skin: float) -> tuple[np.ndarray, np.ndarray]:
    """cell_list_pairs in numpy, for where numba is missing: a (N, 27, max occupancy) table of
    candidates, so its memory grows with the densest cell (~100 MB at 30k packed spheres)."""
    n = x.shape[0]
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    cell = 2.0 * float(radius.max()) + skin
    lo = x.min(axis=0)
    # one empty layer of cells on each side so that the 27 offsets never leave the grid
    idx3 = np.floor((x - lo) / cell).astype(np.int64) + 1
    dims = idx3.max(axis=0) + 2
    flat = (idx3[:, 0] * dims[1] + idx3[:, 1]) * dims[2] + idx3[:, 2]
    order = np.argsort(flat, kind="stable")
    sorted_flat = flat[order]
    n_cells = int(np.prod(dims))
    counts = np.bincount(flat, minlength=n_cells)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(n) - starts[sorted_flat]
    table = np.full((n_cells, int(counts.max())), -1, np.int64)
    table[sorted_flat, rank] = order
    offsets = (_OFFSETS[:, 0] * dims[1] + _OFFSETS[:, 1]) * dims[2] + _OFFSETS[:, 2]
    cand = table[flat[:, None] + offsets[None, :]]           # (n, 27, max occupancy)
    i = np.broadcast_to(np.arange(n)[:, None, None], cand.shape)
    keep = cand > i                                         # each pair once; -1 (empty) drops out
    i, j = i[keep], cand[keep]
    d = x[i] - x[j]
    reach = radius[i] + radius[j] + skin
    close = np.einsum("ij,ij->i", d, d) < reach * reach
    return i[close], j[close]


def brute_force_pairs(x: np.ndarray, radius: np.ndarray, skin: float) -> tuple[np.ndarray, np.ndarray]:
    """The same pairs by comparing every particle with every other (for tests, O(N^2))."""
    n = x.shape[0]
    i, j = np.triu_indices(n, k=1)
    d = np.linalg.norm(x[i] - x[j], axis=1)
    close = d < radius[i] + radius[j] + skin
    return i[close], j[close]


@dataclass
class PairList:
    """Candidate pairs (i, j) with id_i < id_j, key = id_i * (max_id + 1) + id_j, and their
    tangential history `shear` (P, 3); sorted by key, or by (i, j) after a spatial sort."""

    i: np.ndarray
    j: np.ndarray
    keys: np.ndarray
    shear: np.ndarray

    @property
    def n(self) -> int:
        return int(self.i.shape[0])


class NeighborList:
    """Pairs within ri + rj + skin, rebuilt when any particle has moved more than skin/2."""

    def __init__(self, skin: float):
        self.skin = float(skin)
        self.pairs = PairList(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)))
        self._x_at_build: np.ndarray | None = None
        self.builds = 0

    def needs_rebuild(self, x: np.ndarray) -> bool:
        if self._x_at_build is None or self._x_at_build.shape != x.shape:
            return True
        if kernels.AVAILABLE:
            most = kernels.max_displacement_sq(x, self._x_at_build) if x.shape[0] else 0.0
        else:
            moved = x - self._x_at_build
            most = float(np.max(np.einsum("ij,ij->i", moved, moved), initial=0.0))
        return bool(most > self.rebuild_distance_sq)

    @property
    def rebuild_distance_sq(self) -> float:
        """The squared displacement beyond which the list is rebuilt: (skin/2)^2."""
        return (0.5 * self.skin) ** 2

    @property
    def positions_at_build(self) -> np.ndarray | None:
        """The positions of the last build (None before the first)."""
        return self._x_at_build

    def permute(self, order: np.ndarray) -> None:
        """Follow the particles to their new places (new place p holds old particle order[p]):
        the listed pairs and the positions of the last build are renamed, so that the history
        of each pair is still found by its ids at the next update."""
        where = np.empty_like(order)
        where[order] = np.arange(order.shape[0])
        p = self.pairs
        self.pairs = PairList(where[p.i], where[p.j], p.keys, p.shear)
        if self._x_at_build is not None and self._x_at_build.shape[0] == order.shape[0]:
            self._x_at_build = self._x_at_build[order]

    def update(self, x: np.ndarray, radius: np.ndarray, ids: np.ndarray, force: bool = False,
               memory_order: bool = False) -> bool:
        """Rebuild if needed (or if forced); returns whether it rebuilt. History survives. The
        pairs are in key order, or with `memory_order` in the order of (i, j)."""
        if not force and not self.needs_rebuild(x):
            return False
        i, j = cell_list_pairs(x, radius, self.skin)
        swap = ids[i] > ids[j]
        i, j = np.where(swap, j, i), np.where(swap, i, j)
        keys = ids[i] * (int(ids.max(initial=0)) + 1) + ids[j]
        order = np.argsort(i * x.shape[0] + j) if memory_order else np.argsort(keys)
        i, j, keys = i[order], j[order], keys[order]
        self.pairs = PairList(i, j, keys, carry_history(self.pairs, keys, ids))
        self._x_at_build = x.copy()
        self.builds += 1
        return True


def carry_history(old: PairList, new_keys: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Shear history of the new pair list: copied from the old list where the pair was already
    there (matched by key with searchsorted), zero for new pairs. The key base may change when
    particles are added, so old keys are recomputed from the old pairs' ids first."""
    shear = np.zeros((new_keys.shape[0], 3))
    if old.n == 0 or new_keys.shape[0] == 0:
        return shear
    base = int(ids.max()) + 1
    old_keys = ids[old.i] * base + ids[old.j]
    order = np.argsort(old_keys)
    old_keys, old_shear = old_keys[order], old.shear[order]
    pos = np.searchsorted(old_keys, new_keys)
    pos = np.minimum(pos, old_keys.shape[0] - 1)
    found = old_keys[pos] == new_keys
    shear[found] = old_shear[pos[found]]
    # a pair that left the list had moved apart by more than the skin: its contact had ended
    return shear
