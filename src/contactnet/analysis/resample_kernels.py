"""The compiled particle-resampling loop of analysis.resample (a module of its own, imported at first
use: numba's on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def _splitmix(state):
    state = (state + np.uint64(0x9E3779B97F4A7C15))
    z = state
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return state, z ^ (z >> np.uint64(31))


@numba.njit(cache=True, nogil=True)
def resample_particles(seeds, n_particles, starts, cells, counts, size, out, weights):
    """out[b] = summed map cells of n_particles particles drawn uniformly with replacement
    (seeded by seeds[b]); weights[b] = the number of views they bring."""
    scale = n_particles / 9007199254740992.0      # 2**53: 53 random bits -> [0, n)
    for b in range(seeds.shape[0]):
        state = np.uint64(seeds[b])
        total = 0.0
        row = out[b]
        for _ in range(n_particles):
            state, bits = _splitmix(state)
            p = np.int64(np.float64(bits >> np.uint64(11)) * scale)
            for k in range(starts[p], starts[p + 1]):
                row[cells[k]] += counts[k]
                total += counts[k]
        weights[b] = total
    return out, weights
