"""Error measures of a study: distances between contact maps and θ profiles, seed-to-seed
noise, and the rule that calls a setting "free" (within noise) or "changes the answer".

Maps are the analysis's P maps of shape (90, 180): 2°-rows of θ in [0, π] by 2°-columns of
φ in [0, 2π), summing to 1. Nothing here projects contacts: it compares what the analysis
wrote.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Callable, Hashable, Mapping, Sequence

import numpy as np

from contactnet.analysis import stats
from contactnet.analysis.projection import Binning, binning

# A setting differs from the reference when the difference exceeds this many seed-to-seed
# noise units (the brief's rule; about a 95 % two-sided band for a normal scatter).
FREE_NOISE_FACTOR = 2.0
# The probability with which a difference must be seen for the study to claim it could see it
# (the usual 80 % of a power calculation).
DETECTION_POWER = 0.8
# A stated accuracy of the single contact: a setting whose engine collision misses the exact
# Kuwabara-Kono restitution by more than this is never "free", whatever the packing measures say
# (a small packing's seed noise can hide a wrong contact law; the contact law is the model).
SINGLE_CONTACT_TOLERANCE = 0.10


def _grid_of(p_map: np.ndarray) -> Binning:
    """The analysis's (φ, θ) grid that a P map of this shape was binned on."""
    n_theta = p_map.shape[0]
    grid = binning(180.0 / n_theta)
    if grid.shape != p_map.shape:
        raise ValueError(f"a P map has θ rows x φ columns {grid.shape}, got shape {p_map.shape}")
    return grid


def theta_density_profile(p_map: np.ndarray) -> np.ndarray:
    """Density of contact normals per steradian in each θ row (stats.theta_profile): an
    isotropic network gives 1/(4π) in every row."""
    p_map = np.asarray(p_map, dtype=float)
    return stats.theta_profile(p_map, _grid_of(p_map)).density


def map_l1(p_a: np.ndarray, p_b: np.ndarray) -> float:
    """L1 distance of two P maps, sum |Pa - Pb|: 0 for equal maps, 2 for disjoint ones."""
    a, b = np.asarray(p_a, float), np.asarray(p_b, float)
    if a.shape != b.shape:
        raise ValueError(f"maps of different shapes {a.shape} and {b.shape}")
    return float(np.abs(a - b).sum())


def profile_rms(p_a: np.ndarray, p_b: np.ndarray) -> float:
    """Solid-angle-weighted RMS difference of the per-steradian θ profiles of two P maps,
    in units of the isotropic density 1/(4π) (so 0.1 means a 10 % typical deviation)."""
    w = stats.row_solid_angle(_grid_of(np.asarray(p_a)))
    diff = (theta_density_profile(p_a) - theta_density_profile(p_b)) * 4.0 * math.pi
    return float(math.sqrt(np.sum(w * diff ** 2) / np.sum(w)))


def relative_error(value: float | None, exact: float | None) -> float | None:
    """|value - exact| / |exact|, or None when either is unknown."""
    if value is None or exact is None or exact == 0 or not math.isfinite(value):
        return None
    return abs(value - exact) / abs(exact)


# --------------------------------------------------------------------------- noise and the rule

def pooled_seed_std(groups: Mapping[Hashable, Sequence[float]]) -> float | None:
    """Seed-to-seed standard deviation of a scalar, pooled over every setting run with two
    seeds or more (each setting's own mean removed). None when no setting has two seeds."""
    ss, dof = 0.0, 0
    for values in groups.values():
        v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
        if v.size >= 2:
            ss += float(np.sum((v - v.mean()) ** 2))
            dof += v.size - 1
    return math.sqrt(ss / dof) if dof else None


def pooled_pair_distance(groups: Mapping[Hashable, Sequence[np.ndarray]],
                         distance: Callable[[np.ndarray, np.ndarray], float]) -> float | None:
    """Mean distance between two runs of the same setting with different seeds, pooled over
    settings: the seed-to-seed noise of a map or profile distance. None without two seeds."""
    d = [distance(a, b) for maps in groups.values() for a, b in itertools.combinations(maps, 2)]
    return float(np.mean(d)) if d else None


@dataclass(frozen=True)
class Verdict:
    """A setting's difference from the reference in one measure, against the noise."""

    measure: str
    difference: float | None
    noise: float | None
    free: bool | None          # None: no noise estimate (a single seed), so no verdict

    @property
    def text(self) -> str:
        if self.free is None:
            return "n/a"
        return "free" if self.free else "changes"


def detectable_difference(noise: float | None, n_seeds: int, n_reference_seeds: int,
                          power: float = DETECTION_POWER) -> float | None:
    """The smallest true difference the rule flags with probability `power`.

    The rule calls a difference when |mean - reference mean| > FREE_NOISE_FACTOR x noise; the
    difference of the two means scatters with standard error noise·sqrt(1/n + 1/n_ref), so a
    true difference D is flagged with probability Φ((D - 2 noise) / se): D = 2 noise + z_power·se.
    A "free" verdict means no difference of this size or larger, not no difference at all.
    """
    if noise is None or not math.isfinite(noise) or n_seeds < 1 or n_reference_seeds < 1:
        return None
    se = noise * math.sqrt(1.0 / n_seeds + 1.0 / n_reference_seeds)
    return FREE_NOISE_FACTOR * noise + NormalDist().inv_cdf(power) * se


def not_free_because(above_limit: bool, restitution_error: float | None,
                     tolerance: float = SINGLE_CONTACT_TOLERANCE) -> str:
    """Why a setting may not be called free whatever its packing measures ('' if it may): a
    step above the stability limit, or a single contact off by more than the stated tolerance."""
    if above_limit:
        return "above the stability limit"
    # 1e-9: a setting's error is the mean of its points' (equal) collision errors, which
    # float rounding may put a hair above an error exactly at the tolerance
    if restitution_error is not None and math.isfinite(restitution_error) and restitution_error > tolerance + 1e-9:
        return f"collision e error {restitution_error:.1%} > {tolerance:.0%}"
    return ""


def judge(measure: str, difference: float | None, noise: float | None) -> Verdict:
    """Apply the rule: |difference| < FREE_NOISE_FACTOR x noise means the setting is free."""
    if difference is None or noise is None or not math.isfinite(difference):
        return Verdict(measure, difference, noise, None)
    # an exact tie is free even when the seeds agree exactly (zero noise)
    return Verdict(measure, difference, noise, difference == 0 or abs(difference) < FREE_NOISE_FACTOR * noise)
