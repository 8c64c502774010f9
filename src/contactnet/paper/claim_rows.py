"""The paper's claims, one function per row of the claims table: each turns the measures of
every case's runs into cells and a verdict. Which claim applies to a case, and which azimuthal
period it expects, follows from the case's content (its CaseKind: container shape and filling
method), never from its name.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Callable, Mapping, Sequence

from contactnet.case.materials import RAPESEED, Material
from contactnet.physics.contact_law import effective_modulus
from contactnet.paper.measures import LOWER_BAND_DEG, PERIODOGRAM_ALPHA, UPPER_BAND_DEG, RunMeasures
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


ROBUST_KEYS = ("ring_robust_dominant", "ring_robust_p")


def seed_ring_verdict(dominant: int, p_value: float, target: int) -> str:
    """One seed's ring verdict: significant with the paper's m, significant with another m, or not."""
    if p_value >= PERIODOGRAM_ALPHA:
        return UNDECIDABLE
    return REPRODUCED if dominant == target else NOT_REPRODUCED


def majority_verdict(seed_verdicts: Sequence[str]) -> str:
    """A case from its seeds: the verdict more than half of them share, else undecidable."""
    for verdict in (REPRODUCED, NOT_REPRODUCED):
        if sum(v == verdict for v in seed_verdicts) * 2 > len(seed_verdicts):
            return verdict
    return UNDECIDABLE


def claim_ring(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("azimuthal_order",
                  "Cuboid centric: equator spots every π/12; cylinder centric: every 2π/3.",
                  "dominant harmonic m (period 2π/m) of the equator ring's (88°-92°) φ profile, per seed; "
                  "the ±n symmetry allows only even m, so 2π/3 is tested as its symmetric image π/3 "
                  "(m = 6, a hexagonal layer); π/12 is m = 24. Null: the variance of resampling whole "
                  "particles (contacts of one particle correlated; ring_null.py); runs without their "
                  "contact list fall back to Schuster's test (independent contacts)",
                  f"per seed: largest z significant (p < {PERIODOGRAM_ALPHA:g}, max over the even m) with "
                  "the paper's m ⇒ agrees; significant with another m ⇒ disagrees; case: the verdict of "
                  "more than half the seeds, else undecidable")
    for case, runs in per_case.items():
        target = PAPER_RING_HARMONIC.get(kinds[case])
        robust = all(k in r.values for r in runs for k in ROBUST_KEYS)
        if robust:
            seeds = [(int(r.values["ring_robust_dominant"]), r.values["ring_robust_p"]) for r in runs]
        else:
            seeds = [(r.ring_dominant, r.ring_p_value) for r in runs]
        # the case's m: the one most seeds peak at (a sum over seeds would let one seed dominate)
        dominant = Counter(m for m, _ in seeds).most_common(1)[0][0]
        seed_text = ", ".join(f"m = {m} (p = {p:.2g})" for m, p in seeds)
        null = ("particle-resampling null" if robust else
                "no contact list: Schuster's null, which assumes independent contacts")
        if target is None:
            verdict, agree = NOT_APPLICABLE, ""
        else:
            verdicts = [seed_ring_verdict(m, p, target) for m, p in seeds]
            verdict = majority_verdict(verdicts)
            agree = f"{sum(v == REPRODUCED for v in verdicts)} of {len(runs)} seeds agree with m = {target}; "
        text = f"{agree}per seed ({null}): {seed_text}"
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
# The steps of the fill ranking the paper states, per container. "Centric filling of both
# containers generated material of a high degree of ordering, while in-volume filling resulted in
# a more chaotic structure. The structure closest to the random packing was obtained by dispersed
# filling of the cylindrical container." The paper shows no cuboid dispersed fill: the cuboid's
# in-volume/dispersed step is reported as a number and carries no verdict.
RANKED_STEPS = {"cuboid": (("centric", "in_volume"),),
                "cylinder": (("centric", "in_volume"), ("in_volume", "dispersed"))}
# The rotation-invariant order measure beside the map's: the fraction of FCC- or HCP-like
# particles by local bond order (analysis/order.py), which no orientation of a crystal changes.
CRYSTAL_KEY = "crystal_fraction"


def _ranking_verdict(cells: Mapping[str, Cell], kinds: Mapping[str, CaseKind], container: str) -> tuple[str, str]:
    """The paper's ranking steps for one container (RANKED_STEPS), each decided at 2σ; the
    unstated cuboid step is reported. The cases are found by their content; two cases of one
    kind make the ranking ambiguous (n/a)."""
    found: dict[str, str] = {}
    for method in FILL_ORDER:
        cases = [c for c in cells if kinds[c] == CaseKind(container, method)]
        if len(cases) > 1:
            return NOT_APPLICABLE, f"{container}: {len(cases)} {method} cases"
        if cases:
            found[method] = cases[0]
    steps, parts = [], []
    for hi, lo in zip(FILL_ORDER, FILL_ORDER[1:]):
        if hi not in found or lo not in found:
            continue
        a, b = cells[found[hi]], cells[found[lo]]
        diff, sigma = a.mean - b.mean, math.hypot(a.sigma, b.sigma)
        if (hi, lo) in RANKED_STEPS[container]:
            step = signed_verdict(diff, 0.0, sigma, True)
            steps.append(step)
            parts.append(f"{hi} − {lo} = {diff:+.3g} (σ {sigma:.2g}) [{step}]")
        else:
            parts.append(f"{hi} − {lo} = {diff:+.3g} (σ {sigma:.2g}) [no verdict: not a claim of the paper]")
    if not steps:
        return NOT_APPLICABLE, f"{container}: not all ranked fills"
    verdict = combine(steps)
    text = (f"{container}: " + ", ".join(f"{kinds[found[m]].filling} {cells[found[m]].mean:.3g}"
                                         for m in FILL_ORDER if m in found) + f" [{verdict}]: " + "; ".join(parts))
    return verdict, text


def _order_cells(per_case: Mapping[str, Sequence[RunMeasures]], key: str) -> dict[str, Cell]:
    cells = {}
    for case, runs in per_case.items():
        if all(key in r.values for r in runs):
            mean, std, sigma = summarise(runs, key)
            cells[case] = Cell(mean, std, sigma, len(runs), NOT_APPLICABLE, spread_text(mean, std, sigma, len(runs)))
    return cells


def claim_ordering(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("ordering",
                  "Centric filling of both containers gives a high degree of ordering, in-volume filling a "
                  "more chaotic structure; dispersed filling of the cylinder is closest to random.",
                  "(1) chi-square divergence of the map from isotropy (mean square of density/isotropic - 1, "
                  "Poisson noise subtracted, upper hemisphere, θ 10°-90°; isotropic 0), chosen over the "
                  "fabric deviator because lattice spots are high harmonics the fabric tensor cannot see; "
                  "(2) beside it, rotation-invariant: the fraction of FCC/HCP-like particles by local "
                  "bond order q4, q6 (analysis/order.py)",
                  "the paper's steps (cuboid: centric > in-volume; cylinder: centric > in-volume > "
                  "dispersed), each decided at 2σ for each measure (σ of a difference: quadrature sum) ⇒ "
                  "reproduced; a step reversed beyond 2σ ⇒ not reproduced. The cuboid's in-volume vs "
                  "dispersed step is reported without a verdict (the paper has no cuboid dispersed fill). "
                  "The dispersed stream's rate, which the paper does not give, decides the cylinder's "
                  "second step: a dilute stream lets spheres crystallise")
    claim.cells = _order_cells(per_case, "order_divergence")
    crystal = _order_cells(per_case, CRYSTAL_KEY)
    for case, cell in crystal.items():
        claim.cells[case].text += f"; crystal-like particles {cell.text}"
    verdicts, texts = [], []
    for label, cells in (("map χ²", claim.cells), ("crystal fraction", crystal)):
        if not cells:
            texts.append(f"{label}: not measured (awaits the next reproduction)")
            continue
        for container in ("cuboid", "cylinder"):
            v, t = _ranking_verdict(cells, kinds, container)
            if v != NOT_APPLICABLE:
                verdicts.append(v)
            texts.append(t if label == "map χ²" else f"{label}, {t}")
    claim.verdict = combine(verdicts)
    claim.summary = "; ".join(texts)
    return claim


def claim_force(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    claim = Claim("force_density",
                  "Contact forces are higher where contacts are denser in the cuboid (Fig. 5: "
                  "'densifications ... are accompanied by increased values of the contact forces'); no such "
                  "effect in the cylinder (Fig. 6: 'do not perfectly follow'; Fig. 7: 'with no increase').",
                  "dense cells (>= 2x their θ row's mean count, >= 2 contacts) against the other occupied "
                  "cells of their own row: dense-minus-other mean force of their contacts over the mean force, "
                  "rows 10°-90° (the mirror counted once), combined by inverse variance; null σ from the "
                  "spread of cell means within rows (analysis of variance). The Pearson r over all cells, dominated by θ, is shown for reference",
                  "cuboid: contrast > 2σ ⇒ reproduced; cylinder (claimed absent): |contrast| <= 2σ ⇒ reproduced")
    for case, runs in per_case.items():
        if not all("force_row_contrast" in r.values for r in runs):
            claim.cells[case] = Cell(math.nan, math.nan, math.nan, len(runs), NOT_APPLICABLE,
                                     "not measured (awaits the next reproduction)")
            continue
        _fill_signed(claim, {case: runs}, "force_row_contrast", _cuboid_only(kinds))
        r, r_std, r_sigma = summarise(runs, "force_density_correlation")
        claim.cells[case].text += f"; Pearson r over all cells {spread_text(r, r_std, r_sigma, len(runs))}"
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


def modulus_difference_text(material: Material = RAPESEED) -> str:
    """How the 'standard' E* differs from the printed one for a material, from the formulas
    themselves (physics.contact_law), e.g. '14.5 % softer; the printed formula is 17 % stiffer'."""
    paper = effective_modulus(material, material, "paper")
    standard = effective_modulus(material, material, "standard")
    return (f"{100.0 * (1.0 - standard / paper):.1f} % softer for ν = {material.poisson_ratio:g}; "
            f"the printed formula is {100.0 * (paper / standard - 1.0):.0f} % stiffer")


MODULUS_KEYS = ("equator_excess", "upper_band_contrast", "wall_line_excess", "order_divergence",
                "force_density_correlation")


def claim_modulus(case: str, paper_runs: Sequence[RunMeasures],
                   standard_runs: Sequence[RunMeasures]) -> Claim:
    claim = Claim("effective_modulus",
                  "(Not a claim of the paper.) Effect of the printed E*, B* formulas ('paper') "
                  f"against Hertz's ('standard', {modulus_difference_text()}) on these numbers.",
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
