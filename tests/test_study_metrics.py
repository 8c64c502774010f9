"""Error measures of a study on synthetic maps with known answers, the noise pooling, the rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.projection import binning, project
from contactnet.study.metrics import (judge, map_l1, pooled_pair_distance, pooled_seed_std, profile_rms,
                                      relative_error, theta_density_profile)

SHAPE = (90, 180)


def isotropic_map() -> np.ndarray:
    """The exact P map of an isotropic network: P proportional to each cell's solid angle."""
    omega = binning(2.0).cell_solid_angle
    p = np.repeat(omega[:, None], SHAPE[1], axis=1)
    return p / p.sum()


def test_isotropic_profile_is_one_over_four_pi():
    # exact: every row holds P = row solid angle / 4π; float sums to ~1e-15
    assert np.allclose(theta_density_profile(isotropic_map()), 1.0 / (4.0 * math.pi), rtol=1e-12)


def test_sampled_isotropic_normals_approach_the_isotropic_profile():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(200_000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    p = project(n).probability
    # 4e5 normals over 90 rows: ~4400 per row, Poisson 1.5 %; the RMS over rows must be near that
    assert profile_rms(p, isotropic_map()) < 0.03


def test_map_l1_known_values():
    a = np.zeros(SHAPE)
    b = np.zeros(SHAPE)
    a[10, 10] = 1.0
    b[20, 20] = 1.0
    assert map_l1(a, a) == 0.0
    assert map_l1(a, b) == pytest.approx(2.0)        # disjoint probability maps: the maximum
    c = 0.5 * (a + b)
    assert map_l1(a, c) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        map_l1(a, np.zeros((45, 90)))


def test_profile_rms_of_an_equator_band():
    """All normals on the two equator rows (θ in [88°, 92°]): the density there is 1/(ΔΩ_row
    pair) and zero elsewhere; the weighted RMS against isotropy is then sqrt(4π/ΔΩ - 1)."""
    p = np.zeros(SHAPE)
    p[44:46, :] = 1.0 / (2 * SHAPE[1])
    domega = 2 * math.pi * (math.cos(math.radians(88)) - math.cos(math.radians(92)))
    expected = math.sqrt(4 * math.pi / domega - 1.0)
    assert profile_rms(p, isotropic_map()) == pytest.approx(expected, rel=1e-9)


def test_pooled_seed_std():
    # two settings, each with its own mean; the within-setting scatter is 1 in both
    groups = {"a": [1.0, 2.0, 3.0], "b": [11.0, 12.0, 13.0], "c": [5.0]}
    assert pooled_seed_std(groups) == pytest.approx(1.0)
    assert pooled_seed_std({"a": [1.0], "b": [2.0]}) is None


def test_pooled_pair_distance():
    maps = {"a": [np.array([0.0]), np.array([1.0]), np.array([3.0])], "b": [np.array([5.0])]}
    d = pooled_pair_distance(maps, lambda x, y: float(abs(x - y).sum()))
    assert d == pytest.approx((1 + 3 + 2) / 3)


def test_rule_two_noise_units():
    assert judge("x", 0.19, 0.1).free is True
    assert judge("x", -0.21, 0.1).free is False
    assert judge("x", 0.5, None).free is None
    assert judge("x", 0.5, None).text == "n/a"
    assert judge("x", 0.0, 0.0).free is True and judge("x", 1e-9, 0.0).free is False


def test_relative_error():
    assert relative_error(1.1, 1.0) == pytest.approx(0.1)
    assert relative_error(None, 1.0) is None
    assert relative_error(1.0, 0.0) is None
