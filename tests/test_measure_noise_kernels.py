"""The compiled sums of the network-measure bootstrap (analysis.measure_noise_kernels), and the
matrix products that replace them for small sets (measure_noise._numpy_sums), give the
measures of the numpy formulas they replace (anisotropy.anisotropy_tensors, networks.strong_shares,
Janssen's K from layer sums), for resample weights of every kind; and the recurrence for Y_lm
(order.harmonics) gives scipy's spherical harmonics.

Tolerances: both sides sum the same products of doubles in different orders, so they agree to
rounding, ~1e-16 relative per term times the few hundred terms a BLAS block adds at once:
1e-10 relative leaves six orders of margin and catches any wrong term (a swapped column or
factor 2 moves a measure by 1e-3 or more).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import sph_harm_y

from contactnet.analysis.anisotropy import anisotropy_tensors, magnitudes
from contactnet.analysis import measure_noise
from contactnet.analysis.contact_sums import CONTACT_MEASURES, safe_ratio as _ratio
from contactnet.analysis.measure_noise import _contact_statistic
from contactnet.analysis.networks import strong_shares
from contactnet.analysis.order import _angles, harmonics


def _network(m: int, seed: int):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(m, 3)) * [1.0, 0.6, 1.8]        # an anisotropic fabric
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    fn = rng.exponential(1.0, m) * (1.0 + normals[:, 2] ** 2)  # and force anisotropy
    raw = rng.normal(scale=0.3, size=(m, 3))
    tangential = raw - np.einsum("ci,ci->c", raw, normals)[:, None] * normals
    force = fn[:, None] * normals + tangential
    branch = normals * rng.uniform(0.9, 1.1, m)[:, None]
    terms = np.einsum("ci,cj->cij", force, branch)
    regions = {"whole": np.ones(m, bool), "bulk": rng.uniform(size=m) < 0.6, "none": np.zeros(m, bool)}
    layer = rng.integers(-1, 4, m)
    return normals, fn, tangential, terms, regions, layer


def _reference(u, normals, fn, tangential, terms, regions, layer, n_layers):
    """The statistic as numpy computes it: anisotropy_tensors and strong_shares per region, and
    Janssen's K of each layer from the diagonal of Σ u f⊗l."""
    out = []
    for inside in regions.values():
        sub = np.flatnonzero(inside)
        if len(sub) == 0:
            out.append(np.full((len(u), len(CONTACT_MEASURES)), np.nan))
            continue
        uu = u[:, sub]
        a_c, a_n, a_t, _ = anisotropy_tensors(normals[sub], fn[sub], tangential[sub], uu)
        _, _, pressure, deviator = strong_shares(fn[sub], terms[sub], uu)
        columns = np.column_stack([magnitudes(a_c), magnitudes(a_n), magnitudes(a_t), pressure, deviator])
        columns[uu.sum(axis=1) <= 0] = np.nan
        out.append(columns)
    in_layer = np.zeros((len(layer), n_layers))
    placed = layer >= 0
    in_layer[np.flatnonzero(placed), layer[placed]] = 1.0
    diagonal = np.einsum("cii->ci", terms)
    sums = [(u * diagonal[:, k]) @ in_layer for k in range(3)]
    out.append(_ratio(sums[0] + sums[1], 2.0 * sums[2]))
    return np.concatenate(out, axis=1)


@pytest.fixture(params=["compiled", "numpy"])
def sums(request, monkeypatch):
    """The statistic on both sum backends: the compiled loops and the small sets' matrix products."""
    monkeypatch.setattr(measure_noise, "SMALL_CONTACTS", -1 if request.param == "compiled" else 2**62)
    return request.param


@pytest.mark.parametrize("kind", ["ones", "particle draws", "contact draws"])
def test_compiled_statistic_equals_the_numpy_formulas(kind, sums):
    m, n_layers = 3000, 4
    normals, fn, tangential, terms, regions, layer = _network(m, seed=5)
    rng = np.random.default_rng(6)
    if kind == "ones":
        u = np.ones((1, m))
    elif kind == "particle draws":     # u = w_i + w_j - 1 can be negative
        n = 1000
        w = np.stack([np.bincount(rng.integers(0, n, n), minlength=n) for _ in range(7)]).astype(float)
        i, j = rng.integers(0, n, m), rng.integers(0, n, m)
        u = w[:, i] + w[:, j] - 1.0
    else:
        u = np.stack([np.bincount(rng.integers(0, m, m), minlength=m) for _ in range(7)]).astype(float)
    got = _contact_statistic(regions, normals, fn, tangential, terms, layer, n_layers)(u)
    want = _reference(u, normals, fn, tangential, terms, regions, layer, n_layers)
    assert got.shape == want.shape
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(got[:, 10:15]).all()              # the empty region
    finite = np.isfinite(want)
    np.testing.assert_allclose(got[finite], want[finite], rtol=1e-10, atol=0)


def test_a_region_whose_weights_vanish_gives_nan(sums):
    m = 200
    normals, fn, tangential, terms, regions, layer = _network(m, seed=7)
    u = np.ones((2, m))
    u[1, regions["bulk"]] = 0.0                        # resample 1 draws no bulk contact
    got = _contact_statistic(regions, normals, fn, tangential, terms, layer, 4)(u)
    assert np.isfinite(got[1, :5]).all() and np.isnan(got[1, 5:10]).all() and np.isfinite(got[0, 5:10]).all()


def test_a_contact_at_the_mean_force_is_weak_on_both_backends(sums):
    """networks.strong_shares cuts at f_n > <f_n>: forces 1, 2, 3 (mean exactly 2.0 in doubles)
    put the middle third at the cut, so a >= would move the strong shares by a third of the
    middle contacts' stress; random forces never tie and cannot see it."""
    m = 300
    normals, _fn, tangential, terms, regions, layer = _network(m, seed=13)
    fn = np.tile([1.0, 2.0, 3.0], m // 3)
    force = fn[:, None] * normals + tangential
    terms = np.einsum("ci,cj->cij", force, normals)
    u = np.ones((2, m))
    u[1, 3:] = np.where(fn[3:] == 2.0, 0.0, 2.0)      # one tie left, the others doubled: the mean stays 2
    got = _contact_statistic(regions, normals, fn, tangential, terms, layer, 4)(u)
    want = _reference(u, normals, fn, tangential, terms, regions, layer, 4)
    finite = np.isfinite(want)
    np.testing.assert_allclose(got[finite], want[finite], rtol=1e-10, atol=0)


@pytest.mark.parametrize("block, threads", [(1, 1), (5, 1), (5, 2), (64, 2)])
def test_blocks_of_resamples_give_the_bootstrap_of_one_resample_at_a_time(block, threads, monkeypatch):
    """The compiled statistic takes resamples in blocks of columns (counts as bytes), on one
    or two threads; the dyadic bootstrap must come out as the same doubles as feeding it the
    (B, M) weights one batch at a time: the draws are the same stream, and every sum adds the
    same products in the same contact order, so equality is exact (13 resamples: 13 blocks of
    one, 3 of five (5, 5, 3) taken by two threads in either order, one of 13)."""
    monkeypatch.setattr(measure_noise, "SMALL_CONTACTS", -1)
    monkeypatch.setattr(measure_noise, "BLOCK", block)
    m, n = 3000, 1000
    normals, fn, tangential, terms, regions, layer = _network(m, seed=11)
    rng = np.random.default_rng(12)
    index_i, index_j = rng.integers(0, n, m), rng.integers(0, n, m)
    statistic = _contact_statistic(regions, normals, fn, tangential, terms, layer, 4)
    assert hasattr(statistic, "of_columns")
    blocked = measure_noise.dyadic_bootstrap(statistic, index_i, index_j, n, 13, seed=2, threads=threads)
    by_rows = measure_noise.dyadic_bootstrap(lambda u: statistic(u), index_i, index_j, n, 13, seed=2)
    for got, want in zip(blocked, by_rows):
        np.testing.assert_array_equal(got, want)
    assert np.isfinite(blocked[0][:5]).all() and (blocked[0][:5] > 0).all()


def test_counts_above_a_byte_are_kept_exactly():
    counts = np.array([[0, 3, 255], [256, 1, 70000]])
    np.testing.assert_array_equal(measure_noise._compact(counts[0]), counts[0])
    assert measure_noise._compact(counts[0]).dtype == np.uint8
    np.testing.assert_array_equal(measure_noise._compact(counts[1]), counts[1])


@pytest.mark.parametrize("l", [0, 1, 2, 4, 6, 12])
def test_harmonics_are_scipys(l):
    rng = np.random.default_rng(l)
    unit = rng.normal(size=(500, 3))
    unit /= np.linalg.norm(unit, axis=1)[:, None]
    unit[:3] = [[0, 0, 1], [0, 0, -1], [1, 0, 0]]       # the poles and the equator
    theta, phi = _angles(unit)
    want = np.stack([sph_harm_y(l, m, theta, phi) for m in range(-l, l + 1)], axis=1)
    # the recurrence's rounding grows about linearly with l: 1e-14 at l = 12 (measured 1.3e-14 max)
    np.testing.assert_allclose(harmonics(l, unit), want, rtol=0, atol=5e-14)
