"""The paper's claims as measured quantities, and the table that judges them.

Each statement under "What the paper reports" (PHYSICS.md) becomes a number computed from a
contact map (`projection.ContactMap`: counts [θ-row, φ-column], force map, binning), with a
null value that an isotropic network would give. `measure_map` computes all of them for one
run, with a bootstrap noise per measure; `claims_table` combines runs (seeds) per case into
mean ± spread and a verdict per case and per claim.

Decision rule (used everywhere): σ is the larger of the seed-to-seed standard deviation and
the median noise of a single run (with one seed, that noise alone; see DECISION_RULE).
An effect |value - null| > 2σ is decided: "reproduced" when its sign (or position) is the
paper's, "not reproduced" otherwise; |value - null| <= 2σ is "undecidable at this noise level"
(for a claim of absence, a non-decided effect is "reproduced": no effect is seen, within 2σ).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
from scipy import stats as scipy_stats

from contactnet.analysis.projection import ContactMap, binning, density_from_probability
from contactnet.analysis.stats import row_solid_angle, theta_profile

REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
UNDECIDABLE = "undecidable"
NOT_APPLICABLE = "n/a"
# A decided effect exceeds this many σ (about 95 % two-sided for a normal error).
DECISION_SIGMAS = 2.0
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


def wall_line_excess(cmap: ContactMap) -> float:
    """Relative excess of density in the φ-columns at φ = kπ/2 (k = 0..3), off the equator.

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
    to_line = np.abs(((phi_deg + 45.0) % 90.0) - 45.0)    # angular distance to the nearest kπ/2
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
    spectrum = ring_spectrum(cmap)
    values["ring_dominant_harmonic"] = float(spectrum.dominant)
    sigmas["ring_dominant_harmonic"] = 0.0
    return RunMeasures(values, sigmas, spectrum.power.tolist(), spectrum.dominant,
                       spectrum.p_value, cmap.total // 2)


# --------------------------------------------------------------------------- the table

@dataclass
class Cell:
    """One case's entry in one claim row: mean ± std over seeds, σ used, verdict, details."""

    mean: float
    std: float
    sigma: float
    n_seeds: int
    verdict: str
    text: str


@dataclass
class Claim:
    """One row: the paper's statement, the measure that tests it, the rule, cells per case."""

    key: str
    statement: str
    measure: str
    rule: str
    cells: dict[str, Cell] = field(default_factory=dict)
    verdict: str = UNDECIDABLE
    summary: str = ""


@dataclass
class ClaimsTable:
    cases: list[str]
    claims: list[Claim]
    decision_rule: str

    def to_dict(self) -> dict[str, Any]:
        return {"cases": self.cases, "decision_rule": self.decision_rule,
                "claims": [asdict(c) for c in self.claims]}


DECISION_RULE = (
    "Per case, mean ± std over seeds; σ = max(seed std, median noise of one run), the noise of one "
    f"run being the std over {BOOTSTRAP_SAMPLES} bootstrap resamples of its contacts (equator, bands, "
    "wall lines), the exact isotropic Poisson σ (order divergence) or Fisher's 1/sqrt(K-3) "
    f"(correlation). An effect is decided when |value - null| > {DECISION_SIGMAS:g}σ: 'reproduced' if it "
    "has the paper's sign/position, 'not reproduced' otherwise; not decided: 'undecidable' (for a "
    "claimed absence: 'reproduced'). Ring order: Schuster periodogram of the equator ring, seed "
    f"powers summed, significant at p < {PERIODOGRAM_ALPHA:g} for the largest of the even harmonics.")


def _summarise(runs: Sequence[RunMeasures], key: str) -> tuple[float, float, float]:
    """Mean, seed std and decision σ of one measure over the runs of one case."""
    vals = np.array([r.values[key] for r in runs], dtype=float)
    boots = np.array([r.sigmas[key] for r in runs], dtype=float)
    std = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
    boot = float(np.median(boots)) if len(boots) else 0.0
    return float(vals.mean()), std, max(std, boot)


def _signed_verdict(mean: float, null: float, sigma: float, expect_positive: bool | None) -> str:
    """The decision rule for a measure whose effect is its sign (None: a claimed absence)."""
    decided = abs(mean - null) > DECISION_SIGMAS * sigma
    if expect_positive is None:
        return NOT_REPRODUCED if decided else REPRODUCED
    if not decided:
        return UNDECIDABLE
    return REPRODUCED if (mean > null) == expect_positive else NOT_REPRODUCED


def _fmt(mean: float, std: float, sigma: float, n_seeds: int, digits: int = 3) -> str:
    """'mean ± seed std (σ used)'; with one seed there is no spread: 'value ± bootstrap σ'."""
    if n_seeds == 1:
        return f"{mean:.{digits}g} ± {sigma:.2g} (one seed: noise of one run)"
    return f"{mean:.{digits}g} ± {std:.2g} over {n_seeds} seeds (σ {sigma:.2g})"


def _combine(verdicts: Iterable[str]) -> str:
    """A claim over several cases: reproduced only if every applicable case is."""
    vs = [v for v in verdicts if v != NOT_APPLICABLE]
    if not vs:
        return NOT_APPLICABLE
    if any(v == NOT_REPRODUCED for v in vs):
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in vs):
        return REPRODUCED
    return UNDECIDABLE


def container_of(case: str) -> str:
    return "cuboid" if case.startswith("cuboid") else "cylinder"


def method_of(case: str) -> str:
    for method in ("centric", "in_volume", "dispersed"):
        if method in case:
            return method
    return ""


def _fill_signed(claim: Claim, per_case: Mapping[str, Sequence[RunMeasures]], key: str,
                 expect: Callable[[str], bool | None]) -> Claim:
    """Fill a claim whose measure is judged by its sign; expect(case) is True (a positive
    effect is claimed) or None (absence is claimed)."""
    for case, runs in per_case.items():
        mean, std, sigma = _summarise(runs, key)
        claim.cells[case] = Cell(mean, std, sigma, len(runs), _signed_verdict(mean, 0.0, sigma, expect(case)),
                                 _fmt(mean, std, sigma, len(runs)))
    claim.verdict = _combine(c.verdict for c in claim.cells.values())
    return claim


def _cuboid_only(case: str) -> bool | None:
    return True if container_of(case) == "cuboid" else None


def _claim_equator(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("equator_excess",
                  "All methods: a concentration of normals at the equator θ = π/2 (flat floor).",
                  "density per steradian within 88°-92° / (1/4π) - 1; isotropic 0",
                  "excess > 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "equator_excess", lambda case: True)


def _claim_bands(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("bands",
                  "Bands at θ ≈ 30°-35° and symmetric 145°-150° (a particle resting on three or four below).",
                  "contrast of density in θ 30°-36° (144°-150°) over flanks 20-26°, 40-46° "
                  "(134-140°, 154-160°), in units of 1/4π; peak θ of the per-steradian profile "
                  "in 20°-45° (135°-160°)",
                  "both contrasts > 2σ and both peaks within the band ± 1° (half a cell) ⇒ reproduced; "
                  "a contrast < -2σ or a decided peak outside ⇒ not reproduced")
    for case, runs in per_case.items():
        verdicts, peaks = [], []
        for side, band in (("upper", UPPER_BAND_DEG), ("lower", LOWER_BAND_DEG)):
            mean, std, sigma = _summarise(runs, f"{side}_band_contrast")
            peak, peak_std, _ = _summarise(runs, f"{side}_band_peak_deg")
            contrast_verdict = _signed_verdict(mean, 0.0, sigma, True)
            in_band = band[0] - 1.0 <= peak <= band[1] + 1.0
            if contrast_verdict == REPRODUCED and not in_band:
                contrast_verdict = NOT_REPRODUCED
            verdicts.append(contrast_verdict)
            peaks.append(f"{peak:.0f}°")
        # The map holds n and -n, so the θ profile is symmetric about 90° and the lower band's
        # contrast equals the upper one's: one number is shown, both peaks.
        m, s, sig = _summarise(runs, "upper_band_contrast")
        _, peak_std, _ = _summarise(runs, "upper_band_peak_deg")
        spread = f" (seed std {peak_std:.1f}°)" if len(runs) > 1 else ""
        text = f"contrast {_fmt(m, s, sig, len(runs))}; peaks {' and '.join(peaks)}{spread}"
        claim.cells[case] = Cell(m, s, sig, len(runs), _combine(verdicts), text)
    claim.verdict = _combine(c.verdict for c in claim.cells.values())
    return claim


# The paper's azimuthal periods, as ring harmonics m = 2π/period. 2π/3 (m = 3) cannot appear
# in a centrally symmetric ring; three spots every 2π/3 plus their mirrors are six spots every
# π/3, so the cylinder-centric claim is tested at m = 6 (a hexagonal layer).
PAPER_RING_HARMONIC = {"cuboid_centric": 24, "cylinder_centric": 6}


def _claim_ring(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("azimuthal_order",
                  "Cuboid centric: equator spots every π/12; cylinder centric: every 2π/3.",
                  "dominant harmonic m (period 2π/m) of the equator ring's (88°-92°) φ profile by "
                  "Fourier transform; the ±n symmetry allows only even m, so 2π/3 is tested as "
                  "its symmetric image π/3 (m = 6, a hexagonal layer); π/12 is m = 24",
                  f"summed periodogram significant (p < {PERIODOGRAM_ALPHA:g}) and dominant m equal to "
                  "the paper's ⇒ reproduced; significant with another m ⇒ not reproduced; "
                  "not significant ⇒ undecidable")
    for case, runs in per_case.items():
        power = np.sum([r.ring_power for r in runs], axis=0)
        even = np.arange(2, power.size, 2)
        dominant = int(even[np.argmax(power[even])])
        p = _max_exponential_p(float(power[dominant]), len(even), len(runs))
        seeds_m = [r.ring_dominant for r in runs]
        target = PAPER_RING_HARMONIC.get(case)
        significant = p < PERIODOGRAM_ALPHA
        if target is None:
            verdict = NOT_APPLICABLE
        elif not significant:
            verdict = UNDECIDABLE
        else:
            verdict = REPRODUCED if dominant == target else NOT_REPRODUCED
        target_text = ""
        if target:
            # The paper's harmonic tested alone (pre-specified: no search over m, one Gamma tail).
            p_target = float(scipy_stats.gamma.sf(power[target], len(runs)))
            target_text = (f"; paper's m = {target}: power {power[target] / len(runs):.1f}/seed "
                           f"(null 1), p = {p_target:.2g} alone")
        text = (f"m = {dominant} (period {360.0 / dominant:.1f}°), p = {p:.2g}; per seed m = "
                f"{seeds_m}{target_text}")
        claim.cells[case] = Cell(float(dominant), 0.0, 0.0, len(runs), verdict, text)
    claim.verdict = _combine(c.verdict for c in claim.cells.values())
    return claim


def _claim_wall_lines(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("wall_lines",
                  "Cuboid fills: vertical lines at φ = π/2, π, 3π/2, 2π (walls); not in the cylinder.",
                  "relative excess of counts in the φ-columns within 2° of kπ/2, θ in 10°-84° and "
                  "96°-170°, against the same θ-rows; isotropic 0",
                  "cuboid: excess > 2σ ⇒ reproduced; cylinder (claimed absent): |excess| <= 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "wall_line_excess", _cuboid_only)


def _ranking_verdict(cells: Mapping[str, Cell], container: str) -> tuple[str, str]:
    """centric > in_volume > dispersed for one container, each step decided at 2σ."""
    order = [f"{container}_{m}" for m in ("centric", "in_volume", "dispersed")]
    if not all(c in cells for c in order):
        return NOT_APPLICABLE, f"{container}: not all three fills"
    steps = []
    for hi, lo in zip(order, order[1:]):
        diff = cells[hi].mean - cells[lo].mean
        sigma = math.hypot(cells[hi].sigma, cells[lo].sigma)
        steps.append(_signed_verdict(diff, 0.0, sigma, True))
    text = f"{container}: " + " > ".join(f"{method_of(c)} {cells[c].mean:.3g}" for c in order)
    return _combine(steps), text


def _claim_ordering(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("ordering",
                  "Centric filling gives the most ordered network, in-volume less, dispersed "
                  "(cylinder) the most random.",
                  "chi-square divergence of the map from isotropy (mean square of density/isotropic - 1, "
                  "Poisson noise subtracted, upper hemisphere, θ 10°-90°); isotropic 0. Chosen over the "
                  "fabric deviator because lattice spots are high harmonics the fabric tensor cannot see",
                  "each step centric > in-volume > dispersed decided at 2σ (σ of a difference: "
                  "quadrature sum) ⇒ reproduced; a step reversed beyond 2σ ⇒ not reproduced")
    for case, runs in per_case.items():
        mean, std, sigma = _summarise(runs, "order_divergence")
        claim.cells[case] = Cell(mean, std, sigma, len(runs), NOT_APPLICABLE, _fmt(mean, std, sigma, len(runs)))
    verdicts, texts = [], []
    for container in ("cuboid", "cylinder"):
        v, t = _ranking_verdict(claim.cells, container)
        verdicts.append(v)
        texts.append(f"{t} [{v}]")
    claim.verdict = _combine(verdicts)
    claim.summary = "; ".join(texts)
    return claim


def _claim_force(per_case: Mapping[str, Sequence[RunMeasures]]) -> Claim:
    claim = Claim("force_density",
                  "Contact forces are higher where contacts are denser in the cuboid; no such effect "
                  "in the cylinder.",
                  "Pearson correlation of the force map (mean normal force per cell) with P over "
                  "occupied cells; σ of one run 1/sqrt(K-3)",
                  "cuboid: r > 2σ ⇒ reproduced; cylinder (claimed absent): |r| <= 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "force_density_correlation", _cuboid_only)


MODULUS_KEYS = ("equator_excess", "upper_band_contrast", "wall_line_excess", "order_divergence",
                "force_density_correlation")


def _claim_modulus(case: str, paper_runs: Sequence[RunMeasures],
                   standard_runs: Sequence[RunMeasures]) -> Claim:
    claim = Claim("effective_modulus",
                  "(Not a claim of the paper.) Effect of the printed E*, B* formulas ('paper') "
                  "against Hertz's ('standard', 17 % stiffer for ν = 0.17) on these numbers.",
                  f"standard - paper for {case}, per measure",
                  "a difference > 2σ (quadrature σ) ⇒ the formula matters for that measure")
    parts, decided = [], []
    for key in MODULUS_KEYS:
        m1, s1, g1 = _summarise(paper_runs, key)
        m2, s2, g2 = _summarise(standard_runs, key)
        diff, sigma = m2 - m1, math.hypot(g1, g2)
        is_decided = abs(diff) > DECISION_SIGMAS * sigma
        decided.append(is_decided)
        parts.append(f"Δ {key} = {diff:+.3g} (σ {sigma:.2g}){' *' if is_decided else ''}")
    verdict = "significant effect" if any(decided) else "no significant effect"
    claim.cells[case] = Cell(float(sum(decided)), 0.0, 0.0, len(standard_runs), verdict, "; ".join(parts))
    claim.verdict = verdict
    claim.summary = f"{sum(decided)} of {len(MODULUS_KEYS)} measures differ by more than 2σ (marked *)"
    return claim


def claims_table(per_case: Mapping[str, Sequence[RunMeasures]],
                 modulus_variant: tuple[str, Sequence[RunMeasures]] | None = None) -> ClaimsTable:
    """The claims table: one row per paper statement, one cell per case (and the modulus row).

    `per_case` maps case names (cuboid_centric, ...) to the measures of each seed;
    `modulus_variant` is (case name, measures of that case run with the 'standard' formula).
    """
    per_case = {k: list(v) for k, v in per_case.items() if v}
    claims = [_claim_equator(per_case), _claim_bands(per_case), _claim_ring(per_case),
              _claim_wall_lines(per_case), _claim_ordering(per_case), _claim_force(per_case)]
    if modulus_variant is not None and modulus_variant[0] in per_case and modulus_variant[1]:
        claims.append(_claim_modulus(modulus_variant[0], per_case[modulus_variant[0]],
                                     list(modulus_variant[1])))
    return ClaimsTable(list(per_case), claims, DECISION_RULE)
