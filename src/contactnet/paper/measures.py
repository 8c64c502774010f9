"""The measures behind the paper's claims: numbers computed from one contact map.

Each statement under "What the paper reports" (PHYSICS.md) becomes a number computed from a
contact map (`projection.ContactMap`: counts [θ-row, φ-column], force map, binning), with a
null value that an isotropic network would give. `measure_map` computes all of them for one
run, with a bootstrap noise per measure (`RunMeasures`). The verdicts are in claim_rows.py.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np
from scipy import stats as scipy_stats

from contactnet.analysis.projection import ContactMap, binning, density_from_probability
from contactnet.analysis.stats import row_solid_angle, theta_profile
from contactnet.paper import patterns

# Significance level of the ring periodogram test (same ~95 % as 2σ).
PERIODOGRAM_ALPHA = 0.05
BOOTSTRAP_SAMPLES = 100

# Windows in degrees. The paper's equator is θ = π/2; a 4° ring is two 2° rows, the narrowest
# ring that is symmetric about the equator on the paper's grid.
EQUATOR_DEG = (88.0, 92.0)
# Bands: the paper's 30°-35° and 145°-150° widened to the 2° cell edges that contain them.
UPPER_BAND_DEG = (30.0, 36.0)
LOWER_BAND_DEG = (144.0, 150.0)
# Flanks 6° wide, 4° away from each band: the background the band must stand out from.
UPPER_FLANKS_DEG = ((20.0, 26.0), (40.0, 46.0))
LOWER_FLANKS_DEG = ((134.0, 140.0), (154.0, 160.0))
UPPER_SEARCH_DEG = (20.0, 45.0)
LOWER_SEARCH_DEG = (135.0, 160.0)
# Wall lines: the two 2° columns on each side of φ = kπ/2, over θ away from the poles (where
# φ is meaningless) and away from the equator ring (whose spots are a separate claim).
WALL_LINE_HALF_WIDTH_DEG = 2.0
WALL_LINE_THETA_DEG = ((10.0, 84.0), (96.0, 170.0))
# Order measure: polar caps within 10° of the axis are left out, because their cells are up to
# 57x smaller and a single count there would dominate the chi-square.
ORDER_THETA_DEG = (10.0, 90.0)


# --------------------------------------------------------------------------- map helpers

def map_from_arrays(counts: np.ndarray, force_map: np.ndarray | None = None) -> ContactMap:
    """A ContactMap from a counts array [θ-row, φ-column] (and a force map), e.g. from maps.npz.

    The grid is the projection's own for the cell size implied by the number of rows.
    """
    counts = np.asarray(counts, dtype=np.int64)
    grid = binning(180.0 / counts.shape[0])
    total = int(counts.sum())
    probability = counts / total if total else np.zeros(grid.shape)
    fmap = np.zeros(grid.shape) if force_map is None else np.asarray(force_map, dtype=float)
    return ContactMap(grid, counts, probability, density_from_probability(probability, grid),
                      fmap, total)


def _rows(cmap: ContactMap, lo_deg: float, hi_deg: float) -> np.ndarray:
    """Boolean mask of θ-rows whose cells lie inside [lo, hi] degrees."""
    edges = np.degrees(cmap.binning.theta_edges)
    return (edges[:-1] >= lo_deg - 1e-9) & (edges[1:] <= hi_deg + 1e-9)


def band_density_ratio(cmap: ContactMap, lo_deg: float, hi_deg: float) -> float:
    """Density per steradian of the θ-band [lo, hi] over the isotropic 1/4π (isotropic: 1)."""
    rows = _rows(cmap, lo_deg, hi_deg)
    share = cmap.counts[rows].sum() / max(cmap.total, 1)
    solid_angle = float(row_solid_angle(cmap.binning)[rows].sum())
    return share / solid_angle * 4.0 * math.pi


# --------------------------------------------------------------------------- the measures

def equator_excess(cmap: ContactMap) -> float:
    """Density per steradian within 88°-92° over the isotropic 1/4π, minus 1 (isotropic: 0)."""
    return band_density_ratio(cmap, *EQUATOR_DEG) - 1.0


def band_contrast(cmap: ContactMap, band: tuple[float, float],
                  flanks: tuple[tuple[float, float], tuple[float, float]]) -> float:
    """Density ratio of a θ-band minus the mean ratio of its two flanks (isotropic: 0).

    A fixed-window contrast rather than the height of the profile's maximum, because the
    maximum of noisy rows is biased upwards even for an isotropic network.
    """
    flank = 0.5 * (band_density_ratio(cmap, *flanks[0]) + band_density_ratio(cmap, *flanks[1]))
    return band_density_ratio(cmap, *band) - flank


def band_peak_deg(cmap: ContactMap, window: tuple[float, float]) -> float:
    """θ (degrees, row centre) of the largest per-steradian density within a search window."""
    centres = np.degrees(cmap.binning.theta_centres)
    density = theta_profile(cmap.probability, cmap.binning).density
    inside = (centres >= window[0]) & (centres <= window[1])
    return float(centres[inside][np.argmax(density[inside])])


def ring_phi_profile(cmap: ContactMap, ring_deg: tuple[float, float] = EQUATOR_DEG) -> np.ndarray:
    """Counts per φ-column summed over the θ-rows of the equator ring."""
    return cmap.counts[_rows(cmap, *ring_deg)].sum(axis=0).astype(float)


@dataclass(frozen=True)
class RingSpectrum:
    """Fourier analysis of the equator ring's φ profile.

    amplitude[m] = |F_m| / F_0, the relative modulation of harmonic m (period 2π/m).
    power[m] = n_ring · amplitude[m]², which for isotropic φ of n_ring independent contacts is
    exponentially distributed with mean 1 (Schuster's test). Only even m can be non-zero: the
    ring holds n and -n, whose φ differ by π.
    """

    amplitude: np.ndarray
    power: np.ndarray
    n_contacts: float
    dominant: int
    p_value: float


def ring_spectrum(cmap: ContactMap, ring_deg: tuple[float, float] = EQUATOR_DEG) -> RingSpectrum:
    """Dominant φ harmonic of the equator ring and its significance against isotropic φ.

    The p-value is that of the largest of the M independent even harmonics under the null,
    1 - (1 - exp(-z_max))^M, so that a lattice is not found in noise by picking the best m.
    """
    profile = ring_phi_profile(cmap, ring_deg)
    total = profile.sum()
    n_phi = profile.size
    if total <= 0:
        zeros = np.zeros(n_phi // 2 + 1)
        return RingSpectrum(zeros, zeros, 0.0, 0, 1.0)
    phi = cmap.binning.phi_centres
    harmonics = np.arange(n_phi // 2 + 1)
    coeff = (profile[None, :] * np.exp(-1j * harmonics[:, None] * phi[None, :])).sum(axis=1)
    amplitude = np.abs(coeff) / total
    n_contacts = total / 2.0    # every contact is in the ring twice (n and -n)
    power = n_contacts * amplitude ** 2
    even = harmonics[2::2]
    dominant = int(even[np.argmax(power[even])])
    p_value = _max_exponential_p(float(power[dominant]), len(even), 1)
    return RingSpectrum(amplitude, power, n_contacts, dominant, p_value)


def _max_exponential_p(z: float, n_harmonics: int, n_runs: int) -> float:
    """P(max of n_harmonics Gamma(n_runs, 1) variables >= z): the periodogram's null."""
    single = float(scipy_stats.gamma.sf(z, n_runs))
    return float(1.0 - (1.0 - single) ** n_harmonics)


WALL_LINES_DEG = (0.0, 90.0, 180.0, 270.0)


def wall_line_excess(cmap: ContactMap, lines_deg: tuple[float, ...] = WALL_LINES_DEG) -> float:
    """Relative excess of density in the φ-columns at the given lines (default φ = kπ/2,
    k = 0..3), off the equator.

    (counts in those columns / their expected share at the same θ-rows) - 1; comparing with
    the same rows cancels any θ dependence, so an isotropic or φ-uniform network gives 0.
    """
    rows = np.zeros(cmap.binning.n_theta, dtype=bool)
    for lo, hi in WALL_LINE_THETA_DEG:
        rows |= _rows(cmap, lo, hi)
    sub = cmap.counts[rows]
    total = sub.sum()
    if total == 0:
        return 0.0
    phi_deg = np.degrees(cmap.binning.phi_centres)
    to_line = np.min([np.abs((phi_deg - line + 180.0) % 360.0 - 180.0) for line in lines_deg], axis=0)
    columns = to_line < WALL_LINE_HALF_WIDTH_DEG
    return float(sub[:, columns].sum() / (total * columns.mean()) - 1.0)


def order_divergence(cmap: ContactMap) -> float:
    """Mean square of (density / isotropic - 1) over the sphere, with Poisson noise removed.

    The chi-square divergence of the map from isotropy, estimated without bias as
    (χ² - dof) / N over the upper hemisphere (each contact once) outside the polar caps. It
    is 0 for an isotropic network and grows with every kind of concentration (equator, bands,
    lattice spots), which is what "ordered" means in the paper's maps; the Satake fabric's
    deviator would only see the second-order (vertical vs horizontal) part of it.
    """
    rows = _rows(cmap, *ORDER_THETA_DEG)
    counts = cmap.counts[rows].astype(float)
    n = counts.sum()
    if n == 0:
        return 0.0
    solid = np.broadcast_to(cmap.binning.cell_solid_angle[rows][:, None], counts.shape)
    expected = n * solid / solid.sum()
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    return (chi2 - (counts.size - 1)) / n


def order_divergence_sigma(cmap: ContactMap) -> float:
    """Standard deviation of order_divergence for an isotropic map with this many contacts.

    Exact for Poisson counts: Var[(c - λ)²/λ] = 1/λ + 2 per cell, so σ = sqrt(Σ(1/λ + 2)) / N.
    Used instead of the bootstrap, which resamples from the spiky empirical map (cells of 0, 1,
    2 counts where λ ~ 0.1) and so roughly doubles the noise of a chi-square on a sparse map.
    """
    rows = _rows(cmap, *ORDER_THETA_DEG)
    n = float(cmap.counts[rows].sum())
    if n == 0:
        return 0.0
    solid = np.broadcast_to(cmap.binning.cell_solid_angle[rows][:, None], cmap.counts[rows].shape)
    expected = n * solid / solid.sum()
    return float(math.sqrt(float((1.0 / expected + 2.0).sum())) / n)


def force_density_correlation(cmap: ContactMap) -> float:
    """Pearson correlation between the force map and P over the cells that hold contacts."""
    occupied = cmap.counts > 0
    p = cmap.probability[occupied]
    f = cmap.force_map[occupied]
    if p.size < 3 or np.std(p) == 0 or np.std(f) == 0:
        return 0.0
    return float(np.corrcoef(p, f)[0, 1])


def correlation_sigma(cmap: ContactMap) -> float:
    """Standard error of a correlation over K occupied cells, 1/sqrt(K-3) (Fisher z)."""
    k = int((cmap.counts > 0).sum())
    return 1.0 / math.sqrt(k - 3) if k > 3 else float("inf")


# --------------------------------------------------------------------------- bootstrap

def resample(cmap: ContactMap, rng: np.random.Generator) -> ContactMap:
    """A bootstrap copy of a map: its contacts redrawn with replacement from the map itself.

    total/2 contacts are drawn from P and each is entered with its mirror cell (row T-1-r,
    column c+P/2), as projection does; the force map is kept (it is a per-cell mean).
    """
    grid = cmap.binning
    n_contacts = cmap.total // 2
    if n_contacts == 0:
        return cmap
    draws = rng.multinomial(n_contacts, cmap.probability.ravel()).reshape(grid.shape)
    mirrored = np.roll(draws[::-1, :], grid.n_phi // 2, axis=1)
    counts = draws + mirrored
    return ContactMap(grid, counts, counts / cmap.total,
                      density_from_probability(counts / cmap.total, grid), cmap.force_map, cmap.total)


# --------------------------------------------------------------------------- per run

MeasureFn = Callable[[ContactMap], float]

# Measures whose σ is the bootstrap's (the others have their own noise models, below).
MEASURES: dict[str, MeasureFn] = {
    "equator_excess": equator_excess,
    "upper_band_contrast": lambda m: band_contrast(m, UPPER_BAND_DEG, UPPER_FLANKS_DEG),
    "lower_band_contrast": lambda m: band_contrast(m, LOWER_BAND_DEG, LOWER_FLANKS_DEG),
    "upper_band_peak_deg": lambda m: band_peak_deg(m, UPPER_SEARCH_DEG),
    "lower_band_peak_deg": lambda m: band_peak_deg(m, LOWER_SEARCH_DEG),
    "wall_line_excess": wall_line_excess,
    # the lines through the walls facing x (φ = 0, π) and y (φ = π/2, 3π/2) apart
    "wall_lines_x": lambda m: wall_line_excess(m, (0.0, 180.0)),
    "wall_lines_y": lambda m: wall_line_excess(m, (90.0, 270.0)),
    **patterns.BOOTSTRAPPED,
}


@dataclass
class RunMeasures:
    """All claim measures of one run (one seed): values, bootstrap σ, ring spectrum, counts."""

    values: dict[str, float]
    sigmas: dict[str, float]
    ring_power: list[float]
    ring_dominant: int
    ring_p_value: float
    n_contacts: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON values (the inverse of from_json)."""
        return self.to_dict()

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "RunMeasures":
        return cls({k: float(v) for k, v in data["values"].items()},
                   {k: float(v) for k, v in data["sigmas"].items()},
                   [float(x) for x in data["ring_power"]], int(data["ring_dominant"]),
                   float(data["ring_p_value"]), int(data["n_contacts"]))


def measure_map(cmap: ContactMap, *, seed: int = 0, samples: int = BOOTSTRAP_SAMPLES) -> RunMeasures:
    """Every claim measure of one contact map, with its bootstrap standard deviation.

    The correlation's σ is the Fisher 1/sqrt(K-3) (the bootstrap keeps the force map fixed);
    the order divergence's is its exact isotropic (Poisson) σ; the ring's significance comes
    from its periodogram test, not from a σ.
    """
    rng = np.random.default_rng(seed)
    values = {name: float(fn(cmap)) for name, fn in MEASURES.items()}
    copies = [resample(cmap, rng) for _ in range(samples)]
    sigmas = {name: float(np.std([fn(c) for c in copies], ddof=1)) if samples > 1 else 0.0
              for name, fn in MEASURES.items()}
    values["order_divergence"] = order_divergence(cmap)
    sigmas["order_divergence"] = order_divergence_sigma(cmap)
    values["force_density_correlation"] = force_density_correlation(cmap)
    sigmas["force_density_correlation"] = correlation_sigma(cmap)
    force_values, force_sigmas = patterns.force_measures(cmap)
    values.update(force_values)
    sigmas.update(force_sigmas)
    spectrum = ring_spectrum(cmap)
    values["ring_dominant_harmonic"] = float(spectrum.dominant)
    sigmas["ring_dominant_harmonic"] = 0.0
    return RunMeasures(values, sigmas, spectrum.power.tolist(), spectrum.dominant,
                       spectrum.p_value, cmap.total // 2)

