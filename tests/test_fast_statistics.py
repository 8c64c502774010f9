"""The O(N) packing profile and the aggregated bootstrap (issue 16): the same quantities as the
direct definitions they replace, checked against those definitions computed independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.projection import binning, cells, counts_map
from contactnet.analysis.resample import contact_resamples, numpy_resample_particles, particle_resamples, particle_views
from contactnet.analysis.stats import ContactOwners, bootstrap_noise, slab_volumes


def _slab_volume_by_integration(zc, r, lo, hi, steps=4000):
    """Volume of spheres between two heights: the cross-sections π(r² - (z - zc)²) integrated by
    the midpoint rule (an independent route to the spherical-cap formula)."""
    z = lo + (np.arange(steps) + 0.5) * (hi - lo) / steps
    area = np.pi * np.clip(r[:, None] ** 2 - (z[None, :] - zc[:, None]) ** 2, 0.0, None)
    return float(area.sum() * (hi - lo) / steps)


def test_slab_volumes_are_the_exact_sphere_slab_volumes_polydisperse():
    rng = np.random.default_rng(3)
    n = 60
    zc = rng.uniform(-0.5, 5.5, n)                      # some spheres reach past both ends
    r = rng.uniform(0.05, 1.6, n)                       # up to ~3 slabs spanned
    edges = np.linspace(0.0, 5.0, 6)
    got = slab_volumes(zc, r, edges)
    for k in range(5):
        expected = _slab_volume_by_integration(zc, r, edges[k], edges[k + 1])
        # midpoint rule error: the integrand has kinks where a sphere starts and ends, each
        # costing O(h^1.5 r^0.5) with h = 1/4000 of a slab: 1e-4 of the slab volume is ample
        assert got[k] == pytest.approx(expected, rel=1e-4), k


def test_slab_volumes_sum_to_the_whole_spheres_inside_the_edges():
    rng = np.random.default_rng(4)
    zc = rng.uniform(2.0, 8.0, 500)
    r = rng.uniform(0.1, 0.9, 500)
    edges = np.linspace(0.0, 10.0, 41)                  # slabs of 0.25: spheres span up to 8
    # every sphere lies inside [0, 10]: the slabs hold all of it (float rounding only)
    assert slab_volumes(zc, r, edges).sum() == pytest.approx(np.sum(4 / 3 * math.pi * r ** 3), rel=1e-12)


def _random_contacts(n_particles, m, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(m, 3))
    normals = v / np.linalg.norm(v, axis=1)[:, None]
    normals[:5] = [0.0, 0.0, 1.0]                       # a few on each pole
    normals[5:9] = [0.0, 0.0, -1.0]
    i = rng.integers(0, n_particles, m)
    j = (i + 1 + rng.integers(0, n_particles - 1, m)) % n_particles
    return normals, i, j


def test_particle_views_add_up_to_the_counts_map():
    normals, i, j = _random_contacts(300, 2000, seed=1)
    grid = binning(10.0)
    index = cells(normals, grid).index
    starts, cell, count = particle_views(index, i, j, 300, grid)
    # every particle drawn once is the map itself: the views of all particles = the counts map
    summed = np.bincount(cell, weights=count, minlength=grid.n_theta * grid.n_phi).reshape(grid.shape)
    np.testing.assert_array_equal(summed, counts_map(index, grid))
    # each particle's rows are its own views: n where it is i, -n where it is j
    assert np.array_equal(np.diff(starts) > 0, np.isin(np.arange(300), np.concatenate([i, j])))
    per_particle = np.add.reduceat(count, starts[:-1][np.diff(starts) > 0])
    np.testing.assert_array_equal(per_particle, (np.bincount(i, minlength=300) + np.bincount(j, minlength=300))
                                  [np.diff(starts) > 0])


@pytest.mark.parametrize("by", ["contacts", "particles"])
def test_every_resample_is_a_probability_map(by):
    normals, i, j = _random_contacts(300, 2000, seed=2)
    grid = binning(10.0)
    index = cells(normals, grid).index
    rng = np.random.default_rng(0)
    maps = (contact_resamples(index, grid, 20, rng) if by == "contacts"
            else particle_resamples(index, i, j, 300, grid, 20, rng))
    # each resample's P sums to 1 (pole contacts included: one view, one unit)
    np.testing.assert_allclose(maps.sum(axis=(1, 2)), 1.0, rtol=1e-12)
    if by == "particles":
        return                                          # n and -n have their owners' weights
    mirrored = np.roll(maps[:, ::-1, :], grid.n_phi // 2, axis=2)
    off_pole = np.ones(grid.shape, bool)
    off_pole[[0, -1], :] = False                        # poles are at φ = 0 in both polar rows
    np.testing.assert_allclose(maps[:, off_pole], mirrored[:, off_pole], rtol=0, atol=1e-15)


def _reference_particle_bootstrap(index, i, j, n, grid, resamples, seed):
    """The definition, particle by particle: draw N particles with replacement, count the views
    of every drawn particle (numpy draws, a different random stream from the compiled one)."""
    rng = np.random.default_rng(seed)
    size = grid.n_theta * grid.n_phi
    own = np.where(index < size, index, np.where(index == size, 0, size - grid.n_phi))
    row, col = np.divmod(np.minimum(index, size - 1), grid.n_phi)
    other = (grid.n_theta - 1 - row) * grid.n_phi + (col + grid.n_phi // 2) % grid.n_phi
    other = np.where(index < size, other, np.where(index == size, size - grid.n_phi, 0))
    maps = np.empty((resamples, size))
    for b in range(resamples):
        w = np.bincount(rng.integers(0, n, n), minlength=n).astype(float)
        s = np.bincount(own, weights=w[i], minlength=size) + np.bincount(other, weights=w[j], minlength=size)
        maps[b] = s / s.sum()
    return maps.reshape(resamples, *grid.shape)


def test_compiled_particle_bootstrap_has_the_reference_distribution():
    normals, i, j = _random_contacts(400, 3000, seed=3)
    grid = binning(30.0)                                # 72 cells: many contacts per cell
    index = cells(normals, grid).index
    b = 3000
    ours = particle_resamples(index, i, j, 400, grid, b, np.random.default_rng(8))
    ref = _reference_particle_bootstrap(index, i, j, 400, grid, b, seed=9)
    # means: per-cell std of a mean of 3000 resamples is std/55; 5 of those over 72 cells
    se = ref.std(axis=0) / math.sqrt(b)
    assert np.all(np.abs(ours.mean(axis=0) - ref.mean(axis=0)) < 5 * math.sqrt(2) * se + 1e-15)
    # variances: each estimated within sqrt(2/(B-1)) = 2.6 %; averaged over the 72 cells the
    # mean variance is far tighter: 5 % allows for the cells' correlation
    assert np.mean(ours.var(axis=0)) == pytest.approx(np.mean(ref.var(axis=0)), rel=0.05)


def test_both_bootstraps_are_seeded():
    grid = binning(2.0)
    rng = np.random.default_rng(5)
    v = rng.normal(size=(200_000, 3))
    c = cells(v / np.linalg.norm(v, axis=1)[:, None], grid)
    a = bootstrap_noise(c, resamples=20, seed=4)
    again = bootstrap_noise(c, resamples=20, seed=4)
    assert a.probability_std == again.probability_std
    owners = ContactOwners(np.arange(200_000), 200_000 + np.arange(200_000), 400_000)
    p = bootstrap_noise(c, resamples=20, seed=4, owners=owners)
    assert p.probability_std == bootstrap_noise(c, resamples=20, seed=4, owners=owners).probability_std


def _draw_by_draw(seeds, n, starts, cell_of, counts, size):
    """The particle resampling as first written: each draw adds its particle's views at once
    (the same splitmix64 stream, in Python integers)."""
    mask = (1 << 64) - 1
    out, weights = np.zeros((len(seeds), size)), np.zeros(len(seeds))
    for b, seed in enumerate(seeds):
        state = int(seed) & mask
        for _ in range(n):
            state = (state + 0x9E3779B97F4A7C15) & mask
            z = state
            z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
            z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
            p = int(float((z ^ (z >> 31)) >> 11) * (n / 9007199254740992.0))
            for k in range(starts[p], starts[p + 1]):
                out[b, cell_of[k]] += counts[k]
                weights[b] += counts[k]
    return out, weights


def test_counting_the_draws_first_gives_the_draw_by_draw_maps_to_the_bit():
    """resample_kernels counts each particle's draws, then adds its views times the count:
    whole numbers, so the sums are exact and equal the draw-by-draw ones bit for bit."""
    from contactnet.analysis.resample_kernels import resample_particles

    normals, i, j = _random_contacts(150, 600, seed=6)
    grid = binning(10.0)
    starts, cell_of, counts = particle_views(cells(normals, grid).index, i, j, 150, grid)
    size = grid.n_theta * grid.n_phi
    seeds = np.random.default_rng(3).integers(0, np.iinfo(np.int64).max, 4, dtype=np.int64)
    out, weights = np.zeros((4, size)), np.zeros(4)
    resample_particles(seeds, 150, starts, cell_of, counts, size, out, weights)
    want_out, want_weights = _draw_by_draw(seeds, 150, starts, cell_of, counts, size)
    np.testing.assert_array_equal(out, want_out)
    np.testing.assert_array_equal(weights, want_weights)
    # the small sets' numpy draws: the same streams, the same whole-number sums, bit for bit
    small_out, small_weights = numpy_resample_particles(seeds, 150, starts, cell_of, counts, size)
    np.testing.assert_array_equal(small_out, want_out)
    np.testing.assert_array_equal(small_weights, want_weights)


@pytest.mark.parametrize("batch_numbers", [2_000_000, 1, 40_000])
def test_numpy_splitmix_streams_are_the_kernels_on_a_large_set(batch_numbers, monkeypatch):
    """On 3000 particles and 20 resamples (seeds at both ends of int64), the numpy draws give
    the compiled loop's maps to the bit, drawn all at once, one resample at a time, or in
    uneven batches."""
    from contactnet.analysis import resample
    monkeypatch.setattr(resample, "_BATCH_NUMBERS", batch_numbers)
    from contactnet.analysis.resample_kernels import resample_particles

    normals, i, j = _random_contacts(3000, 9000, seed=8)
    grid = binning(2.0)
    starts, cell_of, counts = particle_views(cells(normals, grid).index, i, j, 3000, grid)
    size = grid.n_theta * grid.n_phi
    seeds = np.concatenate([[0, 1, np.iinfo(np.int64).max - 1],
                            np.random.default_rng(5).integers(0, np.iinfo(np.int64).max, 17, dtype=np.int64)])
    out, weights = np.zeros((20, size)), np.zeros(20)
    resample_particles(seeds, 3000, starts, cell_of, counts, size, out, weights)
    small_out, small_weights = numpy_resample_particles(seeds, 3000, starts, cell_of, counts, size)
    np.testing.assert_array_equal(small_out, out)
    np.testing.assert_array_equal(small_weights, weights)


@pytest.mark.parametrize("chunk_draws", [9000, 1, 10 ** 9])
def test_the_compiled_resamples_in_chunks_on_threads_are_the_numpy_maps_to_the_bit(chunk_draws, monkeypatch):
    """particle_resamples takes the compiled resamples in chunks on both cores (each resample
    has its own seed, each chunk its own rows): in chunks of 3 resamples (the last one short),
    one at a time, or all in one, the maps are those of the numpy draws, bit for bit."""
    from contactnet.analysis import resample
    normals, i, j = _random_contacts(3000, 9000, seed=9)
    grid = binning(2.0)
    index = cells(normals, grid).index
    monkeypatch.setattr(resample, "SMALL_DRAWS", 10 ** 12)
    want = particle_resamples(index, i, j, 3000, grid, 20, np.random.default_rng(11))
    monkeypatch.setattr(resample, "SMALL_DRAWS", -1)
    monkeypatch.setattr(resample, "CHUNK_DRAWS", chunk_draws)
    got = particle_resamples(index, i, j, 3000, grid, 20, np.random.default_rng(11))
    np.testing.assert_array_equal(got, want)
