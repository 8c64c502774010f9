"""The bootstrap's resamples of the (φ, θ) map, drawn without touching the contacts again.

Both bootstraps of stats.bootstrap_noise are linear in what is drawn, so the contacts are
aggregated once and each resample works on the aggregate:

- over contacts: drawing M contacts with replacement puts X_k of them in n-cell k, and
  X ~ Multinomial(M, C/M) with C the n-cell counts: the same distribution as M draws, at
  O(cells) per resample, independent of M and N.
- over particles: each particle's views (n of the contacts where it is i, -n where it is j)
  are aggregated once into (particle, map cell, count) rows sorted by particle; a resample
  draws N particles with replacement and adds each drawn particle's rows. O(N + views drawn)
  per resample (the draws themselves are O(N): the model has a weight per particle), in a
  compiled loop. Each resample has its own seed drawn from the caller's generator, so the
  resamples are independent of one another: they are taken in chunks on both cores
  (parallel.run_chunks, plain threads rather than numba's: see analysis.touching), each chunk
  writing its own rows of the maps, and the maps are the same on any number of threads.

Small sets (up to SMALL_DRAWS draws of particles over all resamples) take numpy_resample_particles:
the same splitmix64 streams (counter-based: the k-th state is seed + k·golden, wrapping, so a
whole stream is one uint64 array), the same draws and whole-number sums, so the same maps bit
for bit, without loading numba.

Map cells are flat indices of the full (n_theta, n_phi) map; a view on the pole goes to
column 0 of its polar row (n up: row 0, its -n: the last row).
"""

from __future__ import annotations


import numpy as np

from contactnet.analysis.projection import Binning, mirror_map
from contactnet.parallel import run_chunks


# Up to this many draws (resamples x particles) the particle resamples are drawn in numpy.
# Measured (3000 particles, 6000 contacts, 2° map, loaded machine, best of 5; compiled after
# numba is loaded): 200 resamples (600 000 draws) 60 ms numpy / 37 ms compiled, ~40 ns a draw
# more. The first compiled call loads numba (~1.2 s); this step's share, a sixth (~0.2 s), is
# numpy's extra at ~5 M draws; 4 M (200 resamples of 20 000 particles, the readers' bound,
# io.text_rows.SMALL_TOKENS) keeps a frame on one path.
SMALL_DRAWS = 4_000_000
_BATCH_NUMBERS = 2_000_000     # resamples drawn at once: their (batch, views) arrays ~16 MB each
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
# particle draws per chunk of compiled resamples on a thread: ~10-20 ms of work (a draw and its
# views ~5-10 ns; 300 763 particles: 0.68 s for 200 resamples on one core), so that a Ctrl-C
# waits for one chunk, and enough chunks for two threads to finish together
CHUNK_DRAWS = 2_000_000


def _kernels():
    """The compiled particle-resampling loop (numba imported at first use, not when contactnet is)."""
    from contactnet.analysis.resample_kernels import resample_particles
    return resample_particles


def flat_map_cells(index: np.ndarray, grid: Binning) -> tuple[np.ndarray, np.ndarray]:
    """Full-map flat cells of each contact's n and of its -n, from the n-cells (Cells.index)."""
    size = grid.n_theta * grid.n_phi
    last_row = (grid.n_theta - 1) * grid.n_phi
    row, col = np.divmod(np.minimum(index, size - 1), grid.n_phi)
    own = index.copy()
    other = (grid.n_theta - 1 - row) * grid.n_phi + (col + grid.n_phi // 2) % grid.n_phi
    up, down = index == size, index == size + 1
    own[up], other[up] = 0, last_row
    own[down], other[down] = last_row, 0
    return own, other


def contact_resamples(index: np.ndarray, grid: Binning, resamples: int,
                      rng: np.random.Generator) -> np.ndarray:
    """(resamples, n_theta, n_phi) P maps of contact bootstrap resamples (multinomial n-cell counts)."""
    size = grid.n_theta * grid.n_phi
    m = index.shape[0]
    counts = np.bincount(index, minlength=size + 2)
    drawn = rng.multinomial(m, counts / m, size=resamples).astype(np.float64)
    half = drawn[:, :size].reshape(resamples, *grid.shape)
    full = half + mirror_map(half)
    on_pole = drawn[:, size] + drawn[:, size + 1]
    full[:, 0, 0] += on_pole
    full[:, -1, 0] += on_pole
    return full / (2.0 * m)


def particle_views(index: np.ndarray, index_i: np.ndarray, index_j: np.ndarray, n_particles: int,
                   grid: Binning) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each particle's views aggregated: (starts (N+1,), cells, counts), rows sorted by particle."""
    size = grid.n_theta * grid.n_phi
    own, other = flat_map_cells(index, grid)
    key = np.concatenate([np.asarray(index_i, np.int64) * size + own,
                          np.asarray(index_j, np.int64) * size + other])
    unique, counts = np.unique(key, return_counts=True)
    owner, cell = np.divmod(unique, size)
    starts = np.zeros(n_particles + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=n_particles), out=starts[1:])
    return starts, cell.astype(np.int64), counts.astype(np.float64)


def particle_resamples(index: np.ndarray, index_i: np.ndarray, index_j: np.ndarray, n_particles: int,
                       grid: Binning, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """(resamples, n_theta, n_phi) P maps of particle bootstrap resamples (see module doc)."""
    size = grid.n_theta * grid.n_phi
    starts, cells, counts = particle_views(index, index_i, index_j, n_particles, grid)
    seeds = rng.integers(0, np.iinfo(np.int64).max, resamples, dtype=np.int64)
    if resamples * n_particles <= SMALL_DRAWS:
        out, weights = numpy_resample_particles(seeds, n_particles, starts, cells, counts, size)
    else:
        out = np.zeros((resamples, size))
        weights = np.zeros(resamples)
        kernel = _kernels()
        per_chunk = max(1, CHUNK_DRAWS // max(n_particles, 1))

        def chunk(k: int) -> None:
            rows = slice(k * per_chunk, min((k + 1) * per_chunk, resamples))
            kernel(seeds[rows], n_particles, starts, cells, counts, size, out[rows], weights[rows])
        run_chunks(chunk, -(-resamples // per_chunk))
    maps = out.reshape(resamples, *grid.shape)
    positive = weights > 0
    maps[positive] /= weights[positive, None, None]
    maps[~positive] = 0.0
    return maps


def splitmix64(seed: np.ndarray, n: int) -> np.ndarray:
    """The first n outputs of splitmix64 from each seed (B,) as a (B, n) uint64 array: the k-th
    state is seed + k·0x9E3779B97F4A7C15 (k = 1 .. n, wrapping), each then mixed; as
    resample_kernels._splitmix steps it."""
    with np.errstate(over="ignore"):
        z = seed.astype(np.uint64)[:, None] + np.arange(1, n + 1, dtype=np.uint64) * _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def numpy_resample_particles(seeds: np.ndarray, n_particles: int, starts: np.ndarray, cells: np.ndarray,
                             counts: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """resample_kernels.resample_particles in numpy: (out (B, size), weights (B,)). The draws
    are the kernel's (53 random bits scaled to [0, n), truncated), each particle's views times
    its number of draws added into the map; whole numbers, so every sum is exact in float64
    and the maps equal the kernel's bit for bit."""
    resamples = seeds.shape[0]
    scale = n_particles / 9007199254740992.0      # 2**53: 53 random bits -> [0, n)
    owner = np.repeat(np.arange(n_particles), np.diff(starts))
    out, weights = np.empty((resamples, size)), np.empty(resamples)
    step = max(1, _BATCH_NUMBERS // max(len(owner), n_particles, 1))   # (batch, views) temporaries
    for first in range(0, resamples, step):
        batch = seeds[first:first + step]
        b = len(batch)
        drawn_particle = ((splitmix64(batch, n_particles) >> np.uint64(11)).astype(np.float64) * scale
                          ).astype(np.int64)
        offsets = (np.arange(b, dtype=np.int64) * n_particles)[:, None]
        drawn = np.bincount((drawn_particle + offsets).ravel(), minlength=b * n_particles)
        added = counts * drawn.reshape(b, n_particles)[:, owner]        # (batch, views)
        where = cells + (np.arange(b, dtype=np.int64) * size)[:, None]
        out[first:first + b] = np.bincount(where.ravel(), weights=added.ravel(), minlength=b * size).reshape(b, size)
        weights[first:first + b] = added.sum(axis=1)
    return out, weights
