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
    (seeded by seeds[b]); weights[b] = the number of views they bring.

    The draws are counted first and the particles then visited in order, each adding its views
    times its count: the map is read and written in the order it is stored, instead of at a
    random particle per draw. Counts are whole numbers, so every sum is exact in float64 (below
    2**53) and equals the draw-by-draw sum to the bit."""
    scale = n_particles / 9007199254740992.0      # 2**53: 53 random bits -> [0, n)
    drawn = np.zeros(n_particles, dtype=np.int64)
    for b in range(seeds.shape[0]):
        state = np.uint64(seeds[b])
        drawn[:] = 0
        for _ in range(n_particles):
            state, bits = _splitmix(state)
            drawn[np.int64(np.float64(bits >> np.uint64(11)) * scale)] += 1
        total = 0.0
        row = out[b]
        for p in range(n_particles):
            times = drawn[p]
            if times == 0:
                continue
            for k in range(starts[p], starts[p + 1]):
                added = counts[k] * times
                row[cells[k]] += added
                total += added
        weights[b] = total
    return out, weights
