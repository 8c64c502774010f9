"""Measures of the patterns the paper describes in Figs 4-8 beyond the θ profile: the circles of
radius π/3 centred on the equator, the strong spots near (θ, φ) = (π/6, π/2) and (π/6, 3π/2),
and where the contact forces are high (dense cells against their own θ row, the equator).

Every pattern measure compares counts with the mean count of the same θ row ("row-relative"),
so that the equator and the bands, which are θ structure and have claims of their own, cannot
make a circle or a spot. The map is centrally symmetric (it holds n and -n), so only the upper
hemisphere is used: each contact, and each mirror pair of patterns, is counted once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from contactnet.analysis.projection import Binning, ContactMap, binning

# Upper hemisphere without the polar caps (φ is meaningless there, and cells are up to 57x
# smaller) and without the equator ring (its lattice spots are the ring claim's).
PATTERN_ROWS_DEG = (10.0, 84.0)
# Circles: radius π/3 (the paper's), an annulus 6° wide (three 2° cells: the narrowest that
# holds a circle drawn through cell centres), flanks 6° wide on each side as the background.
CIRCLE_RADIUS_DEG = 60.0
CIRCLE_HALF_WIDTH_DEG = 3.0
CIRCLE_FLANK_DEG = 6.0
# The cuboid-centric circles, centred at φ = π/2, π, 3π/2, 2π: by the central symmetry the
# circle at φ0 + π is the mirror of the one at φ0, so two pairs are independent.
CUBOID_CIRCLE_PAIRS_DEG = (90.0, 180.0)
# Strong spots (Fig. 4): (π/6, π/2) and (π/6, 3π/2); (5π/6, 3π/2) and (5π/6, π/2) are their mirrors.
SPOT_THETA_DEG = 30.0
SPOT_PHIS_DEG = (90.0, 270.0)
SPOT_HALF_WIDTH_DEG = 6.0          # "in close vicinity": 3 cells either way
# The spot's background: the same φ columns above and below the band (not the band itself,
# whose lattice spots at 35° lie in every column of a crystal).
SPOT_FLANKS_DEG = ((12.0, 20.0), (40.0, 48.0))
# Force: a cell is a concentration when it holds at least twice its row's mean count and at
# least 2 contacts (a single contact is not a concentration).
DENSE_FACTOR = 2.0
DENSE_MIN_COUNT = 2
FORCE_ROWS_DEG = (10.0, 90.0)
EQUATOR_ROW_DEG = (88.0, 90.0)


def _row_mask(grid: Binning, lo_deg: float, hi_deg: float) -> np.ndarray:
    """θ-rows whose cells lie inside [lo, hi] degrees."""
    edges = np.degrees(grid.theta_edges)
    return (edges[:-1] >= lo_deg - 1e-9) & (edges[1:] <= hi_deg + 1e-9)


@lru_cache(maxsize=8)
def _cell_directions(n_theta: int, n_phi: int) -> np.ndarray:
    """(n_theta, n_phi, 3) unit vectors of the cell centres."""
    theta = (np.arange(n_theta) + 0.5) * math.pi / n_theta
    phi = (np.arange(n_phi) + 0.5) * 2.0 * math.pi / n_phi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def _angle_to(grid: Binning, theta_deg: float, phi_deg: float) -> np.ndarray:
    """(n_theta, n_phi) angle in degrees between each cell centre and the direction (θ, φ)."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    c = np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])
    dots = _cell_directions(grid.n_theta, grid.n_phi) @ c
    return np.degrees(np.arccos(np.clip(dots, -1.0, 1.0)))


def _row_expected(cmap: ContactMap) -> np.ndarray:
    """Each cell's expected count if its row were uniform in φ (the row's mean count)."""
    return np.broadcast_to(cmap.counts.mean(axis=1, keepdims=True), cmap.counts.shape)


def row_relative_ratio(cmap: ContactMap, mask: np.ndarray) -> float:
    """Counts in the masked cells over their rows' uniform expectation (φ-uniform map: 1)."""
    expected = float(_row_expected(cmap)[mask].sum())
    return float(cmap.counts[mask].sum()) / expected if expected > 0 else 1.0


@lru_cache(maxsize=512)
def _circle_masks(n_theta: int, n_phi: int, phi0_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(annulus, flanks) cell masks of the circle pair centred at the equator point φ0."""
    grid = binning(180.0 / n_theta)
    rows = _row_mask(grid, *PATTERN_ROWS_DEG)[:, None]
    to_c = _angle_to(grid, 90.0, phi0_deg)
    off = np.minimum(np.abs(to_c - CIRCLE_RADIUS_DEG), np.abs(to_c - (180.0 - CIRCLE_RADIUS_DEG)))
    annulus = rows & (off <= CIRCLE_HALF_WIDTH_DEG)
    flanks = rows & (off > CIRCLE_HALF_WIDTH_DEG) & (off <= CIRCLE_HALF_WIDTH_DEG + CIRCLE_FLANK_DEG)
    return annulus, flanks


def circle_pair_excess(cmap: ContactMap, phi0_deg: float) -> float:
    """Row-relative density on the circles of radius π/3 around the equator point φ0 and its
    mirror φ0 + π, minus that of their flanks (upper hemisphere; φ-uniform map: 0).

    Circle and mirror: the cells at 60° from c = (φ0, equator) and those at 120° from it. φ0 is
    rounded to a whole degree (half a cell), which lets the masks be reused.
    """
    grid = cmap.binning
    annulus, flanks = _circle_masks(grid.n_theta, grid.n_phi, float(round(phi0_deg) % 360))
    return row_relative_ratio(cmap, annulus) - row_relative_ratio(cmap, flanks)


def ring_phase_deg(cmap: ContactMap, harmonic: int = 6) -> float:
    """φ (degrees, in [0, 360/m)) of a maximum of harmonic m of the equator ring's φ profile."""
    rows = _row_mask(cmap.binning, 88.0, 92.0)
    profile = cmap.counts[rows].sum(axis=0)
    coeff = np.sum(profile * np.exp(-1j * harmonic * cmap.binning.phi_centres))
    return float(np.degrees(-np.angle(coeff) / harmonic) % (360.0 / harmonic))


BAND_SPOT_ROWS_DEG = (30.0, 36.0)     # the upper band (UPPER_BAND_DEG of the bands claim)


def band_spot_offset_deg(cmap: ContactMap) -> float:
    """How far (degrees, 0-30) the band's spots sit in φ from the equator's spots.

    The upper band (30°-36°, one hemisphere, so odd harmonics survive) has its m = 3 maximum at
    φ_b; the ring's spots are every 60° from its m = 6 maximum φ_e. The offset (φ_b - φ_e) mod
    60°, folded to [0°, 30°], is 0 when the band's spots lie at the φ of equator spots and 30°
    when they sit halfway between, as a close-packed layer's interlayer bonds do (hollow sites).
    """
    rows = _row_mask(cmap.binning, *BAND_SPOT_ROWS_DEG)
    profile = cmap.counts[rows].sum(axis=0)
    coeff = np.sum(profile * np.exp(-3j * cmap.binning.phi_centres))
    band = float(np.degrees(-np.angle(coeff) / 3.0))
    offset = (band - ring_phase_deg(cmap)) % 60.0
    return float(min(offset, 60.0 - offset))


def circle_candidates_deg(cmap: ContactMap) -> tuple[float, float, float]:
    """The three circle-pair centres of a hexagonal first layer: the ring's m = 6 spot and the
    spots 60° and 120° on (the other three spots are their mirrors). In a cylinder the layer's
    orientation is arbitrary (the paper: "not uniquely tied with the horizontal coordinates"),
    so the centres are taken from the equator ring, which the circle measure leaves out."""
    phase = ring_phase_deg(cmap)
    return tuple(phase + 60.0 * k for k in range(3))


def best_circle_excess(cmap: ContactMap) -> float:
    """The largest circle_pair_excess of the three candidate centres (circle_candidates_deg)."""
    return max(circle_pair_excess(cmap, phi0) for phi0 in circle_candidates_deg(cmap))


def spot_excess(cmap: ContactMap, phi0_deg: float, theta0_deg: float = SPOT_THETA_DEG) -> float:
    """Row-relative density of the window θ0 ± 6°, φ0 ± 6°, minus that of the same φ columns
    above and below the band (a spot, not a wall line or a band; φ-uniform map: 0)."""
    grid = cmap.binning
    phi = np.degrees(grid.phi_centres)
    columns = np.abs((phi - phi0_deg + 180.0) % 360.0 - 180.0) <= SPOT_HALF_WIDTH_DEG
    window = _row_mask(grid, theta0_deg - SPOT_HALF_WIDTH_DEG, theta0_deg + SPOT_HALF_WIDTH_DEG)
    flank = _row_mask(grid, *SPOT_FLANKS_DEG[0]) | _row_mask(grid, *SPOT_FLANKS_DEG[1])
    return (row_relative_ratio(cmap, window[:, None] & columns[None, :])
            - row_relative_ratio(cmap, flank[:, None] & columns[None, :]))


# --------------------------------------------------------------------------- forces
#
# The map holds per cell the count k and the mean force m of its contacts, not the forces
# themselves. Cells are compared by their contacts (means weighted by k), and the null variance
# of a contact's force is estimated from the spread of the cell means within rows (one-way
# analysis of variance: E[Σ k (m - m̄)²] = (cells - 1) σ² when the force does not depend on the
# cell). A shuffle of cell means would be wrong here: a dense cell's mean is far less noisy
# than a single contact's, so cells are not exchangeable.

@dataclass(frozen=True)
class _Row:
    """One θ-row's occupied cells: counts, mean forces, which are dense."""

    k: np.ndarray
    m: np.ndarray
    dense: np.ndarray


def _occupied_rows(cmap: ContactMap, rows_deg: tuple[float, float]) -> list[_Row]:
    out = []
    for r in np.flatnonzero(_row_mask(cmap.binning, *rows_deg)):
        counts = cmap.counts[r]
        occupied = counts > 0
        threshold = max(DENSE_MIN_COUNT, DENSE_FACTOR * counts.mean())
        out.append(_Row(counts[occupied].astype(float), cmap.force_map[r, occupied].astype(float),
                        counts[occupied] >= threshold))
    return out


def _weighted_mean(row: _Row, which: np.ndarray) -> float:
    return float((row.k[which] * row.m[which]).sum() / row.k[which].sum())


def _force_variance(rows: list[_Row]) -> float:
    """Pooled per-contact force variance from the spread of cell means around their row's mean."""
    ss, dof = 0.0, 0
    for row in rows:
        if row.k.size > 1:
            ss += float((row.k * (row.m - _weighted_mean(row, np.ones_like(row.dense))) ** 2).sum())
            dof += row.k.size - 1
    return ss / dof if dof else 0.0


def _mean_force(rows: list[_Row]) -> float:
    k = sum(float(r.k.sum()) for r in rows)
    return sum(float((r.k * r.m).sum()) for r in rows) / k if k else 0.0


def _row_contrast(cmap: ContactMap, rows_deg: tuple[float, float]) -> tuple[float, float]:
    """(contrast, σ): the dense-minus-other mean force of the contacts of each row, combined over
    rows by inverse variance, over the mean force; σ is its null standard deviation."""
    rows = _occupied_rows(cmap, rows_deg)
    variance, mean_force = _force_variance(rows), _mean_force(rows)
    if variance <= 0 or mean_force <= 0:
        return 0.0, 0.0
    num, den = 0.0, 0.0
    for row in rows:
        if row.dense.any() and not row.dense.all():
            diff = _weighted_mean(row, row.dense) - _weighted_mean(row, ~row.dense)
            var = variance * (1.0 / row.k[row.dense].sum() + 1.0 / row.k[~row.dense].sum())
            num += diff / var
            den += 1.0 / var
    if den == 0:
        return 0.0, 0.0
    return num / den / mean_force, 1.0 / math.sqrt(den) / mean_force


def force_row_contrast(cmap: ContactMap, rows_deg: tuple[float, float] = FORCE_ROWS_DEG) -> float:
    """How much higher the mean force of the contacts in dense cells is than that of the other
    contacts of the same θ row, relative to the mean force (upper hemisphere: the mirror
    counted once); rows combined by inverse variance.

    Comparing within rows removes the θ dependence that dominates a correlation over all
    cells (equator rows hold both more contacts and larger forces). 0 when forces do not
    follow density within rows; rows without a dense or without another cell are skipped.
    """
    return _row_contrast(cmap, rows_deg)[0]


def force_row_contrast_sigma(cmap: ContactMap, rows_deg: tuple[float, float] = FORCE_ROWS_DEG) -> float:
    """The null standard deviation of force_row_contrast (forces independent of the cell)."""
    return _row_contrast(cmap, rows_deg)[1]


def _equator_excess(cmap: ContactMap) -> tuple[float, float]:
    equator = _occupied_rows(cmap, EQUATOR_ROW_DEG)
    rest = _occupied_rows(cmap, (FORCE_ROWS_DEG[0], EQUATOR_ROW_DEG[0]))
    n_eq, n_rest = sum(float(r.k.sum()) for r in equator), sum(float(r.k.sum()) for r in rest)
    f_eq, f_rest = _mean_force(equator), _mean_force(rest)
    if n_eq == 0 or n_rest == 0 or f_rest <= 0:
        return 0.0, 0.0
    sigma = math.sqrt(_force_variance(equator + rest) * (1.0 / n_eq + 1.0 / n_rest)) / f_rest
    return f_eq / f_rest - 1.0, sigma


def equator_force_excess(cmap: ContactMap) -> float:
    """Mean force of the contacts at the equator (88°-90°) over that of the other contacts of
    the upper hemisphere (10°-88°), minus 1 (forces unrelated to θ: 0)."""
    return _equator_excess(cmap)[0]


def equator_force_excess_sigma(cmap: ContactMap) -> float:
    """The null standard deviation of equator_force_excess (to first order in the ratio)."""
    return _equator_excess(cmap)[1]


# Measures whose σ is the bootstrap's (redrawn contacts), keyed as in RunMeasures.values.
BOOTSTRAPPED = {
    "circle_pair_90": lambda m: circle_pair_excess(m, CUBOID_CIRCLE_PAIRS_DEG[0]),
    "circle_pair_180": lambda m: circle_pair_excess(m, CUBOID_CIRCLE_PAIRS_DEG[1]),
    "circle_best": best_circle_excess,
    "spot_90": lambda m: spot_excess(m, SPOT_PHIS_DEG[0]),
    "spot_270": lambda m: spot_excess(m, SPOT_PHIS_DEG[1]),
    "band_spot_offset_deg": band_spot_offset_deg,
}


def force_measures(cmap: ContactMap) -> tuple[dict[str, float], dict[str, float]]:
    """Values and null σ of the force measures (a bootstrap of contacts keeps the force map
    fixed, so it cannot give their noise)."""
    pairs = {"force_row_contrast": _row_contrast(cmap, FORCE_ROWS_DEG),
             "equator_force_spot_contrast": _row_contrast(cmap, EQUATOR_ROW_DEG),
             "equator_force_excess": _equator_excess(cmap)}
    return {k: v[0] for k, v in pairs.items()}, {k: v[1] for k, v in pairs.items()}
