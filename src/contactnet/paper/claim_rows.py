"""The paper's claims, one function per row of the claims table: each turns the measures of
every case's runs into cells and a verdict. Which claim applies to a case, and which azimuthal
period it expects, follows from the case's content (its CaseKind: container shape and filling
method), never from its name.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy import stats as scipy_stats

from contactnet.paper.measures import (LOWER_BAND_DEG, PERIODOGRAM_ALPHA, UPPER_BAND_DEG, RunMeasures,
                                       _max_exponential_p)
from contactnet.paper.verdicts import (DECISION_SIGMAS, NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED, UNDECIDABLE,
                                       CaseKind, Cell, Claim, combine, signed_verdict, spread_text, summarise)


def _fill_signed(claim: Claim, per_case: Mapping[str, Sequence[RunMeasures]], key: str,
                 expect: Callable[[str], bool | None]) -> Claim:
    """Fill a claim whose measure is judged by its sign; expect(case) is True (a positive
    effect is claimed) or None (absence is claimed)."""
    for case, runs in per_case.items():
        mean, std, sigma = summarise(runs, key)
        claim.cells[case] = Cell(mean, std, sigma, len(runs), signed_verdict(mean, 0.0, sigma, expect(case)),
                                 spread_text(mean, std, sigma, len(runs)))
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


def _cuboid_only(kinds: Mapping[str, CaseKind]) -> Callable[[str], bool | None]:
    """expect(case) for a cuboid-only effect: claimed in a cuboid, claimed absent elsewhere."""
    return lambda case: True if kinds[case].container == "cuboid" else None


def claim_equator(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("equator_excess",
                  "All methods: a concentration of normals at the equator θ = π/2 (flat floor).",
                  "density per steradian within 88°-92° / (1/4π) - 1; isotropic 0",
                  "excess > 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "equator_excess", lambda case: True)


def claim_bands(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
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
            mean, std, sigma = summarise(runs, f"{side}_band_contrast")
            peak, peak_std, _ = summarise(runs, f"{side}_band_peak_deg")
            contrast_verdict = signed_verdict(mean, 0.0, sigma, True)
            in_band = band[0] - 1.0 <= peak <= band[1] + 1.0
            if contrast_verdict == REPRODUCED and not in_band:
                contrast_verdict = NOT_REPRODUCED
            verdicts.append(contrast_verdict)
            peaks.append(f"{peak:.0f}°")
        # The map holds n and -n, so the θ profile is symmetric about 90° and the lower band's
        # contrast equals the upper one's: one number is shown, both peaks.
        m, s, sig = summarise(runs, "upper_band_contrast")
        _, peak_std, _ = summarise(runs, "upper_band_peak_deg")
        spread = f" (seed std {peak_std:.1f}°)" if len(runs) > 1 else ""
        text = f"contrast {spread_text(m, s, sig, len(runs))}; peaks {' and '.join(peaks)}{spread}"
        claim.cells[case] = Cell(m, s, sig, len(runs), combine(verdicts), text)
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


# The paper's azimuthal periods, as ring harmonics m = 2π/period. 2π/3 (m = 3) cannot appear
# in a centrally symmetric ring; three spots every 2π/3 plus their mirrors are six spots every
# π/3, so the cylinder-centric claim is tested at m = 6 (a hexagonal layer).
PAPER_RING_HARMONIC = {CaseKind("cuboid", "centric"): 24, CaseKind("cylinder", "centric"): 6}


def claim_ring(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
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
        target = PAPER_RING_HARMONIC.get(kinds[case])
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
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


def claim_wall_lines(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("wall_lines",
                  "Cuboid fills: vertical lines at φ = π/2, π, 3π/2, 2π (walls); not in the cylinder.",
                  "relative excess of counts in the φ-columns within 2° of kπ/2, θ in 10°-84° and "
                  "96°-170°, against the same θ-rows; isotropic 0",
                  "cuboid: excess > 2σ ⇒ reproduced; cylinder (claimed absent): |excess| <= 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "wall_line_excess", _cuboid_only(kinds))


FILL_ORDER = ("centric", "in_volume", "dispersed")


def _ranking_verdict(cells: Mapping[str, Cell], kinds: Mapping[str, CaseKind], container: str) -> tuple[str, str]:
    """centric > in_volume > dispersed for one container, each step decided at 2σ. The cases
    are found by their content; two cases of one kind make the ranking ambiguous (n/a)."""
    order = []
    for method in FILL_ORDER:
        found = [c for c in cells if kinds[c] == CaseKind(container, method)]
        if len(found) != 1:
            why = "not all three fills" if not found else f"{len(found)} {method} cases"
            return NOT_APPLICABLE, f"{container}: {why}"
        order.append(found[0])
    steps = []
    for hi, lo in zip(order, order[1:]):
        diff = cells[hi].mean - cells[lo].mean
        sigma = math.hypot(cells[hi].sigma, cells[lo].sigma)
        steps.append(signed_verdict(diff, 0.0, sigma, True))
    text = f"{container}: " + " > ".join(f"{kinds[c].filling} {cells[c].mean:.3g}" for c in order)
    return combine(steps), text


def claim_ordering(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("ordering",
                  "Centric filling gives the most ordered network, in-volume less, dispersed "
                  "(cylinder) the most random.",
                  "chi-square divergence of the map from isotropy (mean square of density/isotropic - 1, "
                  "Poisson noise subtracted, upper hemisphere, θ 10°-90°); isotropic 0. Chosen over the "
                  "fabric deviator because lattice spots are high harmonics the fabric tensor cannot see",
                  "each step centric > in-volume > dispersed decided at 2σ (σ of a difference: "
                  "quadrature sum) ⇒ reproduced; a step reversed beyond 2σ ⇒ not reproduced")
    for case, runs in per_case.items():
        mean, std, sigma = summarise(runs, "order_divergence")
        claim.cells[case] = Cell(mean, std, sigma, len(runs), NOT_APPLICABLE, spread_text(mean, std, sigma, len(runs)))
    verdicts, texts = [], []
    for container in ("cuboid", "cylinder"):
        v, t = _ranking_verdict(claim.cells, kinds, container)
        verdicts.append(v)
        texts.append(f"{t} [{v}]")
    claim.verdict = combine(verdicts)
    claim.summary = "; ".join(texts)
    return claim


def claim_force(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("force_density",
                  "Contact forces are higher where contacts are denser in the cuboid; no such effect "
                  "in the cylinder.",
                  "Pearson correlation of the force map (mean normal force per cell) with P over "
                  "occupied cells; σ of one run 1/sqrt(K-3)",
                  "cuboid: r > 2σ ⇒ reproduced; cylinder (claimed absent): |r| <= 2σ ⇒ reproduced")
    return _fill_signed(claim, per_case, "force_density_correlation", _cuboid_only(kinds))


MODULUS_KEYS = ("equator_excess", "upper_band_contrast", "wall_line_excess", "order_divergence",
                "force_density_correlation")


def claim_modulus(case: str, paper_runs: Sequence[RunMeasures],
                   standard_runs: Sequence[RunMeasures]) -> Claim:
    claim = Claim("effective_modulus",
                  "(Not a claim of the paper.) Effect of the printed E*, B* formulas ('paper') "
                  "against Hertz's ('standard', 17 % stiffer for ν = 0.17) on these numbers.",
                  f"standard - paper for {case}, per measure",
                  "a difference > 2σ (quadrature σ) ⇒ the formula matters for that measure")
    parts, decided = [], []
    for key in MODULUS_KEYS:
        m1, s1, g1 = summarise(paper_runs, key)
        m2, s2, g2 = summarise(standard_runs, key)
        diff, sigma = m2 - m1, math.hypot(g1, g2)
        is_decided = abs(diff) > DECISION_SIGMAS * sigma
        decided.append(is_decided)
        parts.append(f"Δ {key} = {diff:+.3g} (σ {sigma:.2g}){' *' if is_decided else ''}")
    verdict = "significant effect" if any(decided) else "no significant effect"
    claim.cells[case] = Cell(float(sum(decided)), 0.0, 0.0, len(standard_runs), verdict, "; ".join(parts))
    claim.verdict = verdict
    claim.summary = f"{sum(decided)} of {len(MODULUS_KEYS)} measures differ by more than 2σ (marked *)"
    return claim




# The rows of the table in the order the report shows them (the modulus row is added apart).
CLAIM_ROWS = (claim_equator, claim_bands, claim_ring, claim_wall_lines, claim_ordering, claim_force)
