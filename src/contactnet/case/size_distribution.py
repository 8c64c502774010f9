"""Size distributions, written once: the size classes of a discrete mixture or of a continuous
law (normal, log-normal, uniform, cut off) discretised into classes, the error that
discretisation makes in the moments of the distribution, and the draw of sizes from the classes.

Both engines take their classes from here: LIGGGHTS gets one `particletemplate/sphere` per class
and their number fractions in `particledistribution/discrete/numberbased`; the mini DEM draws
the class of every particle from the same fractions with the case's seed.

A continuous law is cut into `classes` bins of equal width (in d; in ln d for the log-normal)
between its cut-offs. A bin's probability is the law's mass in it (renormalised to the cut-off
range) and its diameter the cube root of the law's mean d^3 in it, so that the volume (mass)
of the particles, the third moment, is kept exactly; the first two moments (mean diameter,
surface) and the spread are not, and `Discretisation.moment_errors` says by how much.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from contactnet.case.model import MAX_SIZE_CLASSES, MIN_SIZE_CLASSES, SizeDistribution

# Relative error of the mean diameter, of E[d^2] and of the standard deviation of d that an
# automatic discretisation accepts: 1 %, below the seed-to-seed noise of a 3000-sphere bed's
# packing statistics (a few %), so the classes do not show in the results.
MOMENT_TOLERANCE = 0.01


@dataclass(frozen=True)
class Discretisation:
    """The size classes of one distribution. diameters (K,) [m] ascending, number_fractions (K,)
    summing to 1; moment_errors: the relative error (discrete - law) / law of E[d^k] for k = 1, 2, 3
    and of the standard deviation ("std"), all 0 for a discrete mixture."""

    diameters: tuple[float, ...]
    number_fractions: tuple[float, ...]
    moment_errors: dict[str, float]

    @property
    def classes(self) -> int:
        return len(self.diameters)

    def describe(self) -> str:
        """One line for `check` and the deck header: the classes and the moment errors."""
        if not any(self.moment_errors.values()):
            return f"{self.classes} size class(es), exact"
        e = self.moment_errors
        return (f"{self.classes} size classes: relative error of mean d {e['1']:+.2e}, of E[d^2] {e['2']:+.2e}, "
                f"of E[d^3] {e['3']:+.2e}, of the std of d {e['std']:+.2e}")


def number_fractions(diameters, fractions, basis: str, density=1.0) -> np.ndarray:
    """Number fractions of classes given by number or by mass (basis "number" or "mass");
    a mass fraction w of spheres of diameter d and density rho counts w / (rho d^3) particles."""
    w = np.asarray(fractions, float)
    if basis == "mass":
        w = w / (np.asarray(density, float) * np.asarray(diameters, float) ** 3)
    elif basis != "number":
        raise ValueError(f"fraction basis must be 'number' or 'mass', not {basis!r}")
    return w / w.sum()


def _law(size: SizeDistribution):
    """The scipy law of a continuous distribution and whether it is binned in ln d."""
    from scipy import stats  # here: scipy.stats takes ~1 s to import, and only a continuous mixture needs it
    if size.kind == "normal":
        return stats.norm(loc=size.mean, scale=size.std), False
    if size.kind == "lognormal":
        return stats.lognorm(s=size.log_std, scale=size.median), True
    if size.kind == "uniform":
        return stats.uniform(loc=size.minimum, scale=size.maximum - size.minimum), False
    raise ValueError(f"no continuous law {size.kind!r}")


# Gauss-Legendre on a smooth density: 16 nodes on each of 32 pieces of an interval integrate
# d^k p(d) over a cut-off range to ~1e-14 relative (checked against closed forms in the tests),
# a hundred times faster than adaptive quadrature, which the search over class counts repeats.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(16)
_PIECES = 32


def _partial_moment(law, k: int, a: float, b: float) -> float:
    """Integral of d^k p(d) over [a, b] (composite Gauss-Legendre of the law's density)."""
    edges = np.linspace(a, b, _PIECES + 1)
    half = 0.5 * np.diff(edges)
    d = (0.5 * (edges[:-1] + edges[1:]))[:, None] + half[:, None] * _NODES[None, :]
    return float(np.sum(half[:, None] * _WEIGHTS[None, :] * d ** k * law.pdf(d)))


def law_moment(size: SizeDistribution, k: int) -> float:
    """E[d^k] of a continuous law cut off to [minimum, maximum] (renormalised)."""
    law, _ = _law(size)
    a, b = float(size.minimum), float(size.maximum)
    return _partial_moment(law, k, a, b) / (law.cdf(b) - law.cdf(a))


def _edges(size: SizeDistribution, classes: int) -> np.ndarray:
    _, logarithmic = _law(size)
    a, b = float(size.minimum), float(size.maximum)
    if logarithmic:
        return np.exp(np.linspace(math.log(a), math.log(b), classes + 1))
    return np.linspace(a, b, classes + 1)


def discretise_continuous(size: SizeDistribution, classes: int) -> Discretisation:
    """A continuous law in `classes` equal-width bins (see the module), with its moment errors."""
    law, _ = _law(size)
    edges = _edges(size, classes)
    mass = np.array([law.cdf(hi) - law.cdf(lo) for lo, hi in zip(edges[:-1], edges[1:])])
    third = np.array([_partial_moment(law, 3, lo, hi) for lo, hi in zip(edges[:-1], edges[1:])])
    keep = mass > 0.0
    diameters = np.cbrt(third[keep] / mass[keep])
    fractions = mass[keep] / mass[keep].sum()
    return Discretisation(tuple(float(d) for d in diameters), tuple(float(f) for f in fractions),
                          _moment_errors(size, diameters, fractions))


def _moment_errors(size: SizeDistribution, diameters: np.ndarray, fractions: np.ndarray) -> dict[str, float]:
    exact = {k: law_moment(size, k) for k in (1, 2, 3)}
    discrete = {k: float(np.sum(fractions * diameters ** k)) for k in (1, 2, 3)}
    errors = {str(k): discrete[k] / exact[k] - 1.0 for k in (1, 2, 3)}
    std_exact = math.sqrt(max(exact[2] - exact[1] ** 2, 0.0))
    std_discrete = math.sqrt(max(discrete[2] - discrete[1] ** 2, 0.0))
    errors["std"] = std_discrete / std_exact - 1.0 if std_exact > 0.0 else 0.0
    return errors


def _worst(errors: dict[str, float]) -> float:
    return max(abs(errors["1"]), abs(errors["2"]), abs(errors["std"]))


@functools.lru_cache(maxsize=64)
def discretise(size: SizeDistribution, density: float = 1.0) -> Discretisation:
    """The size classes of a distribution: a discrete mixture as given (mass fractions turned into
    number fractions with `density`), a continuous law in size.classes bins, or in the fewest bins
    (MIN_SIZE_CLASSES to MAX_SIZE_CLASSES) whose moment errors stay within MOMENT_TOLERANCE.
    Cached: a case's classes are asked for by every part of derive (the result is frozen)."""
    if size.kind == "discrete":
        order = np.argsort(size.diameters)
        d = np.asarray(size.diameters, float)[order]
        f = number_fractions(d, np.asarray(size.fractions, float)[order], size.basis, density)
        return Discretisation(tuple(float(x) for x in d), tuple(float(x) for x in f),
                              {"1": 0.0, "2": 0.0, "3": 0.0, "std": 0.0})
    if size.classes is not None:
        return discretise_continuous(size, size.classes)
    best = None
    for classes in range(MIN_SIZE_CLASSES, MAX_SIZE_CLASSES + 1):
        best = discretise_continuous(size, classes)
        if _worst(best.moment_errors) <= MOMENT_TOLERANCE:
            break
    assert best is not None
    return best


def draw_class_counts(number_fractions, count: int, rng: np.random.Generator) -> np.ndarray:
    """How many of `count` particles (one insertion event) fall in each class, (K,) ints.

    Each class gets its whole share floor(count x fraction), as LIGGGHTS's discrete
    distribution does, and the remaining particles go to classes by systematic sampling of the
    fractional parts (one uniform number): class k gets one more with a probability equal to its
    fractional part, so its expected count is exactly count x fraction. Over events of one
    particle each (a centric fill) the counts are multinomial; in one event of many they are
    within one particle of count x fraction.
    """
    p = np.asarray(number_fractions, float)
    share = count * p / p.sum()
    whole = np.floor(share)
    edges = np.concatenate([[0.0], np.cumsum(share - whole)])
    edges[-1] = round(edges[-1])     # the remainder is a whole number of particles: no rounding residue
    u = rng.uniform()
    extra = np.ceil(edges[1:] - u) - np.ceil(edges[:-1] - u)
    return (whole + extra).astype(np.int64)
