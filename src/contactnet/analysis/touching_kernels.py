"""The compiled loops of analysis.touching (a module of their own, imported at first use: numba's
on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def _partners(p, positions, radii, rank, cell_of, cell_start, members, dims, tol, out, write, by_cell):
    """Partners of sphere p of higher rank, written into out (sorted by rank) when write.
    by_cell: positions (columns 0-2), radius (3) and rank (4) in the order of members, so the
    scan of a cell reads contiguous memory."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    cx, cy, cz = cell_of[p, 0], cell_of[p, 1], cell_of[p, 2]
    xp, yp, zp, rp, kp = positions[p, 0], positions[p, 1], positions[p, 2], radii[p], rank[p]
    found = 0
    for ix in range(max(cx - 1, 0), min(cx + 2, nx)):
        for iy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for iz in range(max(cz - 1, 0), min(cz + 2, nz)):
                c = (ix * ny + iy) * nz + iz
                for m in range(cell_start[c], cell_start[c + 1]):
                    kq = by_cell[m, 4]
                    if kq <= kp:
                        continue
                    dx = by_cell[m, 0] - xp
                    dy = by_cell[m, 1] - yp
                    dz = by_cell[m, 2] - zp
                    if np.sqrt(dx * dx + dy * dy + dz * dz) <= rp + by_cell[m, 3] + tol:
                        if write:
                            # insertion by rank: a sphere has a handful of partners
                            q = members[m]
                            k = found
                            while k > 0 and rank[out[k - 1]] > kq:
                                out[k] = out[k - 1]
                                k -= 1
                            out[k] = q
                        found += 1
    return found


@numba.njit(cache=True, nogil=True)
def count(order, positions, radii, rank, cell_of, cell_start, members, dims, pad, by_cell):
    counts = np.zeros(order.shape[0] + 1, dtype=np.int64)
    scratch = np.empty(0, dtype=np.int64)
    for k in range(order.shape[0]):
        counts[k + 1] = _partners(order[k], positions, radii, rank, cell_of, cell_start, members, dims,
                                  pad, scratch, False, by_cell)
    return counts


@numba.njit(cache=True, nogil=True)
def fill(order, positions, radii, rank, cell_of, cell_start, members, dims, pad, by_cell, starts, first,
         second, separation, distance):
    for k in range(order.shape[0]):
        p = order[k]
        lo, hi = starts[k], starts[k + 1]
        if hi > lo:
            _partners(p, positions, radii, rank, cell_of, cell_start, members, dims, pad,
                      second[lo:hi], True, by_cell)
            for m in range(lo, hi):
                q = second[m]
                first[m] = p
                dx = positions[q, 0] - positions[p, 0]
                dy = positions[q, 1] - positions[p, 1]
                dz = positions[q, 2] - positions[p, 2]
                separation[m, 0], separation[m, 1], separation[m, 2] = dx, dy, dz
                distance[m] = np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True)
def sort_into_cells(positions, lo, width, dims):
    """Each sphere's cell (ix, iy, iz), the spheres sorted by cell (a counting sort: stable,
    O(N)) and where each cell's spheres start."""
    n = positions.shape[0]
    cell_of = np.empty((n, 3), dtype=np.int64)
    flat = np.empty(n, dtype=np.int64)
    n_cells = dims[0] * dims[1] * dims[2]
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    for p in range(n):
        for axis in range(3):
            cell_of[p, axis] = min(np.int64((positions[p, axis] - lo[axis]) // width), dims[axis] - 1)
        flat[p] = (cell_of[p, 0] * dims[1] + cell_of[p, 1]) * dims[2] + cell_of[p, 2]
        cell_start[flat[p] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    fill_at = cell_start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for p in range(n):
        members[fill_at[flat[p]]] = p
        fill_at[flat[p]] += 1
    return cell_of, cell_start, members
