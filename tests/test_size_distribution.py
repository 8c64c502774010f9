"""Size distributions (contactnet.case.size_distribution): the draw of classes, mass and number
fractions, and the discretisation of continuous laws with its error in the moments, against
closed forms computed here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from contactnet.case.model import SizeDistribution
from contactnet.case.size_distribution import (MOMENT_TOLERANCE, discretise, discretise_continuous, draw_class_counts,
                                               law_moment, number_fractions)

# quadrature (epsrel 1e-12) against a closed form: equal to far better than this
QUADRATURE = 1e-9


def test_unit_events_draw_fractions_within_binomial_noise():
    """One particle per event (a centric fill): each class count is binomial(N, p); all three
    land within 4 standard deviations (a false alarm once in ~16,000 such tests)."""
    fractions = np.array([0.2, 0.5, 0.3])
    rng = np.random.default_rng(7)
    n = 20000
    counts = sum(draw_class_counts(fractions, 1, rng) for _ in range(n))
    assert counts.sum() == n
    sigma = np.sqrt(n * fractions * (1.0 - fractions))
    assert np.all(np.abs(counts - n * fractions) <= 4.0 * sigma), counts
    # and they are random, not the whole shares of one big event: some class misses n p by > 1
    assert np.max(np.abs(counts - n * fractions)) > 1.0


def test_one_large_event_gets_each_class_within_one_particle():
    """An in-volume fill is one event: whole shares plus at most one more per class, as LIGGGHTS."""
    fractions = np.array([0.123, 0.456, 0.421])
    for seed in range(20):
        counts = draw_class_counts(fractions, 301, np.random.default_rng(seed))
        assert counts.sum() == 301
        assert np.all(np.abs(counts - 301 * fractions) < 1.0), counts


def test_systematic_remainder_keeps_the_expected_count():
    """Events of 3 particles with p = (0.7, 0.3): whole shares (2, 0) and the third particle to
    class 1 with probability 0.9 (its fractional part), so the mean count is 3 p exactly."""
    fractions = np.array([0.7, 0.3])
    rng = np.random.default_rng(3)
    events = 20000
    counts = sum(draw_class_counts(fractions, 3, rng) for _ in range(events))
    # class 1 gets its one particle as a Bernoulli(0.9) per event: 4 sigma of that
    assert abs(counts[1] - 0.9 * events) <= 4.0 * math.sqrt(events * 0.9 * 0.1)


def test_mass_fractions_become_number_fractions():
    """Equal masses of 1 mm and 2 mm spheres: eight small ones for each large one."""
    f = number_fractions([0.001, 0.002], [0.5, 0.5], "mass", density=1000.0)
    assert f == pytest.approx([8.0 / 9.0, 1.0 / 9.0], rel=1e-12)
    assert discretise(SizeDistribution("discrete", (0.002, 0.001), (0.5, 0.5), basis="mass")).number_fractions == \
        pytest.approx((8.0 / 9.0, 1.0 / 9.0), rel=1e-12)


def test_uniform_discretisation_error_against_the_analytic_moments():
    """Uniform on [a, b]: E[d] = (a+b)/2, E[d^2] = (a^2+ab+b^2)/3, E[d^3] = (a+b)(a^2+b^2)/4.
    The classes keep E[d^3] (each class is the cube root of its bin's mean d^3) and the stated
    errors of E[d] and E[d^2] are those of the classes against these closed forms."""
    a, b = 0.0015, 0.0025
    size = SizeDistribution("uniform", minimum=a, maximum=b)
    exact = {1: (a + b) / 2, 2: (a * a + a * b + b * b) / 3, 3: (a + b) * (a * a + b * b) / 4}
    for k in (1, 2, 3):
        assert law_moment(size, k) == pytest.approx(exact[k], rel=QUADRATURE)
    disc = discretise_continuous(size, 4)
    d, p = np.array(disc.diameters), np.array(disc.number_fractions)
    assert p == pytest.approx(np.full(4, 0.25), rel=QUADRATURE)      # equal-width bins of a uniform law
    assert float(np.sum(p * d ** 3)) == pytest.approx(exact[3], rel=QUADRATURE)
    for k in (1, 2):
        error = float(np.sum(p * d ** k)) / exact[k] - 1.0
        assert disc.moment_errors[str(k)] == pytest.approx(error, rel=1e-6, abs=1e-12)
        assert error != 0.0            # the classes do move the lower moments
    std_exact = (b - a) / math.sqrt(12.0)
    std = math.sqrt(float(np.sum(p * d * d)) - float(np.sum(p * d)) ** 2)
    assert disc.moment_errors["std"] == pytest.approx(std / std_exact - 1.0, rel=1e-6)


def test_truncated_normal_mean_against_its_closed_form():
    """Mean of a normal cut to [lo, hi]: mu + s (phi(al) - phi(be)) / (Phi(be) - Phi(al))."""
    mu, s, lo, hi = 0.002, 0.0004, 0.0013, 0.0026
    al, be = (lo - mu) / s, (hi - mu) / s
    mean = mu + s * (stats.norm.pdf(al) - stats.norm.pdf(be)) / (stats.norm.cdf(be) - stats.norm.cdf(al))
    size = SizeDistribution("normal", mean=mu, std=s, minimum=lo, maximum=hi)
    assert law_moment(size, 1) == pytest.approx(mean, rel=QUADRATURE)


@pytest.mark.parametrize("size", [
    SizeDistribution("normal", mean=0.002, std=0.0003, minimum=0.0011, maximum=0.0029),
    SizeDistribution("lognormal", median=0.002, log_std=0.25, minimum=0.002 * math.exp(-0.75),
                     maximum=0.002 * math.exp(0.75)),
    SizeDistribution("uniform", minimum=0.001, maximum=0.003),
], ids=["normal", "lognormal", "uniform"])
def test_automatic_classes_are_the_fewest_within_the_tolerance(size):
    disc = discretise(size)
    worst = max(abs(disc.moment_errors[k]) for k in ("1", "2", "std"))
    assert worst <= MOMENT_TOLERANCE
    fewer = discretise_continuous(size, disc.classes - 1)
    assert max(abs(fewer.moment_errors[k]) for k in ("1", "2", "std")) > MOMENT_TOLERANCE
    assert sum(disc.number_fractions) == pytest.approx(1.0, rel=1e-12)
    assert size.minimum < min(disc.diameters) and max(disc.diameters) < size.maximum
