"""The compiled loops of analysis.touching (a module of their own, imported at first use: numba's
on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s).

`search` and `place` run on chunks of cells from Python threads (contactnet.parallel): they
release the GIL."""

from __future__ import annotations

import numba
import numpy as np

_BEYOND = 1.0 + 1e-12


@numba.njit(cache=True, nogil=True)
def sort_into_cells(positions, radii, rank, lo, width, dims):
    """The spheres sorted by cell (a counting sort: stable, O(N)): where each cell's spheres
    start, the sphere of each place (`members`) and, in that order, by_cell: x, y, z (columns
    0-2), radius (3) and rank (4), so the scan of a cell reads contiguous memory. Ranks are
    below 2**53, exact as float64."""
    n = positions.shape[0]
    flat = np.empty(n, dtype=np.int64)
    n_cells = dims[0] * dims[1] * dims[2]
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    for p in range(n):
        c = 0
        for axis in range(3):
            c = c * dims[axis] + min(np.int64((positions[p, axis] - lo[axis]) // width), dims[axis] - 1)
        flat[p] = c
        cell_start[c + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    fill_at = cell_start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    by_cell = np.empty((n, 5))
    for p in range(n):
        m = fill_at[flat[p]]
        fill_at[flat[p]] += 1
        members[m] = p
        by_cell[m, 0], by_cell[m, 1], by_cell[m, 2] = positions[p, 0], positions[p, 1], positions[p, 2]
        by_cell[m, 3] = radii[p]
        by_cell[m, 4] = rank[p]
    return cell_start, members, by_cell


@numba.njit(cache=True, nogil=True)
def search(c0, c1, cell_start, dims, by_cell, tol):
    """For each place m of the cells c0 <= c < c1 (in order): its partners, the places m2 of the
    spheres of higher rank within Ri + Rj + tol, sorted by rank. Returns counts (one per place
    of the chunk) and the partners one after the other.

    The test is numpy's arithmetic, operation for operation: sqrt((dx² + dy²) + dz²) against
    (Ri + Rj) + tol. The cells of one (ix, iy) column are consecutive, so the 27 neighbour
    cells are 9 runs of places."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    m0, m1 = cell_start[c0], cell_start[c1]
    counts = np.zeros(m1 - m0, dtype=np.int64)
    partners = np.empty(max(16, 8 * (m1 - m0)), dtype=np.int64)
    found = 0
    for c in range(c0, c1):
        if cell_start[c + 1] == cell_start[c]:
            continue
        cz = c % nz
        cy = (c // nz) % ny
        cx = c // (nz * ny)
        z_lo, z_hi = max(cz - 1, 0), min(cz + 1, nz - 1)
        for m in range(cell_start[c], cell_start[c + 1]):
            xp, yp, zp, rp, kp = by_cell[m, 0], by_cell[m, 1], by_cell[m, 2], by_cell[m, 3], by_cell[m, 4]
            begin = found
            for ix in range(max(cx - 1, 0), min(cx + 2, nx)):
                for iy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    column = (ix * ny + iy) * nz
                    for m2 in range(cell_start[column + z_lo], cell_start[column + z_hi + 1]):
                        kq = by_cell[m2, 4]
                        if kq <= kp:
                            continue
                        dx = by_cell[m2, 0] - xp
                        dy = by_cell[m2, 1] - yp
                        dz = by_cell[m2, 2] - zp
                        d2 = dx * dx + dy * dy + dz * dz
                        reach = rp + by_cell[m2, 3] + tol
                        # clearly beyond reach (by 1e-12 relative, far above the rounding of
                        # sqrt and of reach², which is normal above 1e-140): no sqrt; else
                        # numpy's test, exactly
                        if d2 > reach * reach * _BEYOND and reach > 1e-140:
                            continue
                        if np.sqrt(d2) <= reach:
                            if found == partners.shape[0]:
                                grown = np.empty(2 * found, dtype=np.int64)
                                grown[:found] = partners
                                partners = grown
                            # insertion by rank: a sphere has a handful of partners
                            k = found
                            while k > begin and by_cell[partners[k - 1], 4] > kq:
                                partners[k] = partners[k - 1]
                                k -= 1
                            partners[k] = m2
                            found += 1
            counts[m - m0] = found - begin
    return counts, partners[:found]


@numba.njit(cache=True, nogil=True)
def place(m0, counts, partners, members, by_cell, starts, first, second, normal, overlap):
    """Write the pairs of the places m0, m0 + 1, ... (counts and partners from `search`) at their
    rows in id order: starts[rank] is the first row of the sphere of that rank. The pair's
    separation xq - xp and its normal and overlap are numpy's arithmetic: (xq - xp) / d (or / 1
    for coincident centres) and (Rp + Rq) - d with d = sqrt((dx² + dy²) + dz²)."""
    src = 0
    for i in range(counts.shape[0]):
        m = m0 + i
        row = starts[np.int64(by_cell[m, 4])]
        p = members[m]
        for k in range(counts[i]):
            m2 = partners[src + k]
            dx = by_cell[m2, 0] - by_cell[m, 0]
            dy = by_cell[m2, 1] - by_cell[m, 1]
            dz = by_cell[m2, 2] - by_cell[m, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            scale = d if d > 0.0 else 1.0
            first[row + k] = p
            second[row + k] = members[m2]
            normal[row + k, 0] = dx / scale
            normal[row + k, 1] = dy / scale
            normal[row + k, 2] = dz / scale
            overlap[row + k] = by_cell[m, 3] + by_cell[m2, 3] - d
        src += counts[i]
