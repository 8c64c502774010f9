"""Secondary outputs a user sees, tested on their numbers (issue 11): the bootstrap error band
of the θ profile (its value and the band drawn in the density figure), and the band contrast,
whose two flanks are given different densities so that each flank is seen to count.

Statistical assertions use bounds with a stated false-alarm rate of at most 1e-3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from contactnet.analysis import plots
from contactnet.analysis.projection import binning, cells, project
from contactnet.analysis.stats import bootstrap_noise, theta_profile
from contactnet.paper import claims

M_CONTACTS = 20_000
RESAMPLES = 400
ROWS = (44, 15)          # the equator row 88°-90° and a band row 30°-32° of the 2° grid


def _isotropic(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def _row_solid_angle(row: int, bins_deg: float = 2.0) -> float:
    """2π (cos θ_lo − cos θ_hi) of one θ row, by hand."""
    lo, hi = math.radians(row * bins_deg), math.radians((row + 1) * bins_deg)
    return 2.0 * math.pi * (math.cos(lo) - math.cos(hi))


def test_theta_profile_bootstrap_std_is_the_binomial_one():
    """A resample draws M contacts; the share of row r is X/(2M) with X ~ Binomial(M, q_r), q_r
    the fraction of contacts whose own cell is in row r or its mirror 89 − r (each contact
    enters both). So σ_r = sqrt(q_r (1 − q_r) / M) / 2 / ΔΩ_r per steradian.

    Bound: the bootstrap's sample variance s² over B resamples follows σ² χ²(B−1)/(B−1) (the
    binomial shares are near normal at M q_r ≈ 450). Two rows, two-sided, each tail at 2.5e-4:
    a false alarm at most 4 × 2.5e-4 = 1e-3. With B = 400 that allows s/σ within about ±12 %.
    """
    normals = _isotropic(M_CONTACTS, seed=5)
    grid = binning(2.0)
    c = cells(normals, grid)
    noise = bootstrap_noise(c, resamples=RESAMPLES, seed=9)
    dof = RESAMPLES - 1
    lo = scipy_stats.chi2.ppf(2.5e-4, dof) / dof
    hi = scipy_stats.chi2.ppf(1 - 2.5e-4, dof) / dof
    for row in ROWS:
        q = np.mean((c.row == row) | (c.row == 89 - row))
        sigma = math.sqrt(q * (1 - q) / M_CONTACTS) / 2.0 / _row_solid_angle(row)
        ratio = (noise.theta_profile_std[row] / sigma) ** 2
        assert lo < ratio < hi, (row, ratio, lo, hi)


def test_density_figure_draws_the_band_at_one_std(monkeypatch):
    normals = _isotropic(3000, seed=6)
    cmap = project(normals)
    grid = cmap.binning
    noise = bootstrap_noise(cells(normals, grid), resamples=50, seed=3)
    profile = theta_profile(cmap.probability, grid).density
    drawn = {}

    def capture(fig, stem):
        drawn["axes"] = [ax for ax in fig.axes if ax.get_title().startswith("θ profile")]
        drawn["bands"] = [coll.get_paths()[0].vertices for coll in drawn["axes"][0].collections]
        import matplotlib.pyplot as plt
        plt.close(fig)
        return []
    monkeypatch.setattr(plots, "save_figure", capture)
    plots.density_figure(cmap, profile, noise.theta_profile_std, "t", None)
    (band,) = drawn["bands"]
    # the band polygon runs along density + std one way and density - std back (exact values)
    upper, lower = profile + noise.theta_profile_std, profile - noise.theta_profile_std
    for y in (upper, lower):
        for x, value in zip(grid.theta_centres, y):
            assert np.any(np.isclose(band[:, 0], x, rtol=0, atol=1e-12) & np.isclose(band[:, 1], value, rtol=1e-12)), x
    assert band[:, 1].max() == pytest.approx(upper.max(), rel=1e-12)
    assert band[:, 1].min() == pytest.approx(lower.min(), rel=1e-12)


# Counts per cell (every φ column alike) of the rows in each window of claims.py; all other rows 10.
UPPER = {"band": (range(15, 18), 40), "flank_lo": (range(10, 13), 20), "flank_hi": (range(20, 23), 60)}
LOWER = {"band": (range(72, 75), 25), "flank_lo": (range(67, 70), 5), "flank_hi": (range(77, 80), 70)}


def _ratio(counts: np.ndarray, rows) -> float:
    """Density per steradian of a set of rows over the isotropic 1/4π, by hand."""
    share = counts[list(rows)].sum() / counts.sum()
    solid = sum(_row_solid_angle(r) for r in rows)
    return share / solid * 4.0 * math.pi


def test_band_contrast_uses_both_flanks():
    counts = np.full((90, 180), 10, dtype=np.int64)
    for windows in (UPPER, LOWER):
        for rows, value in windows.values():
            counts[list(rows)] = value
    cmap = claims.map_from_arrays(counts)
    for name, windows in (("upper_band_contrast", UPPER), ("lower_band_contrast", LOWER)):
        band = _ratio(counts, windows["band"][0])
        flanks = (_ratio(counts, windows["flank_lo"][0]), _ratio(counts, windows["flank_hi"][0]))
        expected = band - 0.5 * (flanks[0] + flanks[1])
        # 1e-12: the same sums in another order
        assert claims.MEASURES[name](cmap) == pytest.approx(expected, rel=1e-12)
        # the flanks differ, so a contrast against either flank alone is another number
        assert min(abs(expected - (band - f)) for f in flanks) > 0.1
