"""Rows of the claims table for the statements about single figures (Figs 4-8) that the first
rows (claim_rows.py) did not test: the circles of radius π/3, the strong spots of Fig. 4, the
dispersed cylinder's weakest equator line, and where the highest forces are. The measures are
in patterns.py; which case a statement is about follows from its CaseKind.
"""

from __future__ import annotations

import math
from statistics import NormalDist
from typing import Callable, Mapping, Sequence

from contactnet.paper.patterns import CUBOID_CIRCLE_PAIRS_DEG, SPOT_PHIS_DEG
from contactnet.paper.measures import RunMeasures
from contactnet.paper.verdicts import (DECISION_SIGMAS, NOT_APPLICABLE, CaseKind, Cell, Claim, combine,
                                       signed_verdict, spread_text, summarise)

AWAITS = "not measured: these runs were analysed before this measure existed (awaits the next reproduction)"

# The cylinder's circle centres are the best of three candidates (patterns.circle_candidates_deg).
# The largest of three null values exceeds k σ three times as often as one does, so the
# threshold is Šidák's: the one-sided 2σ level (2.3 %) shared among three, 2.39σ.
CIRCLE_CANDIDATES = 3
BEST_OF_THREE_SIGMAS = NormalDist().inv_cdf(1.0 - (1.0 - NormalDist().cdf(DECISION_SIGMAS)) / CIRCLE_CANDIDATES)

# The cases the paper shows (Figs 4-8); cuboid dispersed has no figure.
FIGURE_KINDS = (CaseKind("cuboid", "centric"), CaseKind("cuboid", "in_volume"), CaseKind("cylinder", "centric"),
                CaseKind("cylinder", "in_volume"), CaseKind("cylinder", "dispersed"))


def measured(runs: Sequence[RunMeasures], *keys: str) -> bool:
    """Whether every run has every measure (runs analysed by an older version may not)."""
    return bool(runs) and all(k in r.values for r in runs for k in keys)


def _not_measured(runs: Sequence[RunMeasures]) -> Cell:
    return Cell(math.nan, math.nan, math.nan, len(runs), NOT_APPLICABLE, AWAITS)


def _fill_per_kind(claim: Claim, per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind],
                   keys: Sequence[str] | Callable[[CaseKind], Sequence[str]],
                   expect: Callable[[CaseKind], bool | None | str],
                   threshold: float | Callable[[CaseKind], float] = DECISION_SIGMAS) -> Claim:
    """Cells for measures judged by their sign against 0; expect(kind) is True (a positive effect
    of every key is claimed), None (its absence), or NOT_APPLICABLE (the paper says nothing).
    keys and threshold may depend on the case's kind (given as functions of it)."""
    keys_of = keys if callable(keys) else (lambda _kind: keys)
    threshold_of = threshold if callable(threshold) else (lambda _kind: threshold)
    for case, runs in per_case.items():
        wanted = expect(kinds[case])
        keys, threshold = keys_of(kinds[case]), threshold_of(kinds[case])
        if not measured(runs, *keys):
            claim.cells[case] = _not_measured(runs)
            continue
        verdicts, texts = [], []
        for key in keys:
            mean, std, sigma = summarise(runs, key)
            verdicts.append(NOT_APPLICABLE if wanted == NOT_APPLICABLE
                            else signed_verdict(mean, 0.0, sigma * threshold / DECISION_SIGMAS, wanted))
            texts.append(f"{key}: {spread_text(mean, std, sigma, len(runs))}")
        first = summarise(runs, keys[0])
        claim.cells[case] = Cell(*first, len(runs), combine(verdicts), "; ".join(texts))
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


def claim_circles(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 4: four circles of radius π/3 centred on the equator at φ = π/2, π, 3π/2, 2π; Fig. 6:
    two circles (centres not tied to the walls); Figs 5, 7, 8: no circles."""
    claim = Claim("circles",
                  "Fig. 4: four circles of radius π/3 with centres on the equator at φ = π/2, π, 3π/2, 2π; "
                  "Fig. 6: only two circles, centres not tied to the horizontal coordinates; Figs 5, 7, 8: "
                  "no circles.",
                  "row-relative density (counts over their θ row's mean) on the circles at 60° ± 3° from an "
                  "equator point and its mirror, minus that of the 6° flanks on either side, θ 10°-84°. "
                  "Cuboid: the pairs centred at φ = 90°/270° and 180°/360°; cylinder: the best of the three "
                  "pairs centred on the equator ring's m = 6 spots",
                  f"cuboid centric: both pairs > 2σ ⇒ reproduced; cuboid in-volume (claimed absent): both "
                  f"|excess| <= 2σ ⇒ reproduced; cylinder centric: best pair > {BEST_OF_THREE_SIGMAS:.2f}σ "
                  f"(2σ level shared among 3 candidates, Šidák) ⇒ reproduced; cylinder in-volume and "
                  f"dispersed (claimed absent): best pair <= {BEST_OF_THREE_SIGMAS:.2f}σ ⇒ reproduced")
    cuboid_keys = tuple(f"circle_pair_{phi:.0f}" for phi in CUBOID_CIRCLE_PAIRS_DEG)

    def expect(kind: CaseKind) -> bool | None | str:
        if kind.container == "cuboid":
            return {"centric": True, "in_volume": None}.get(kind.filling, NOT_APPLICABLE)
        return True if kind.filling == "centric" else None

    return _fill_per_kind(claim, per_case, kinds,
                          lambda k: cuboid_keys if k.container == "cuboid" else ("circle_best",), expect,
                          lambda k: DECISION_SIGMAS if k.container == "cuboid" else BEST_OF_THREE_SIGMAS)


def claim_spots(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 4: strong densification near (π/6, π/2), (5π/6, 3π/2) and (π/6, 3π/2), (5π/6, π/2)."""
    claim = Claim("strong_spots",
                  "Fig. 4 (cuboid centric): another strong densification in close vicinity of (θ, φ) = "
                  "(π/6, π/2), (5π/6, 3π/2) and symmetrically (π/6, 3π/2), (5π/6, π/2).",
                  "row-relative density of θ 24°-36°, φ0 ± 6°, minus that of the same columns at θ "
                  "12°-20° and 40°-48°, for φ0 = 90° and 270° (the 150° spots are their mirrors)",
                  "cuboid centric: both > 2σ ⇒ reproduced; other cases: not stated by the paper (n/a)")
    keys = tuple(f"spot_{phi:.0f}" for phi in SPOT_PHIS_DEG)
    return _fill_per_kind(claim, per_case, kinds, keys,
                          lambda k: True if k == CaseKind("cuboid", "centric") else NOT_APPLICABLE)


def claim_forces_at_concentrations(per_case: Mapping[str, Sequence[RunMeasures]],
                                   kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 4: the highest forces at the concentrations of normals (at the equator, every ~π/12);
    Figs 7 and 8: forces raised at the equator."""
    claim = Claim("forces_at_concentrations",
                  "Fig. 4: the highest values of the contact forces correspond very well with the "
                  "concentrations of contact normals (at the equator, with a repetitive angle of about π/12); "
                  "Figs 7, 8: an increase in the force values at the equator.",
                  "equator_force_excess: mean force of the contacts at 88°-90° over that of those at 10°-88°, "
                  "minus 1; equator_force_spot_contrast: dense-minus-other mean force within the "
                  "equator row, over its mean; null σ of both from the spread of cell means within rows",
                  "cuboid centric: both > 2σ ⇒ reproduced; cylinder in-volume and dispersed: "
                  "equator_force_excess > 2σ ⇒ reproduced; others: not stated (n/a)")
    centric_cuboid = CaseKind("cuboid", "centric")

    def stated(kind: CaseKind) -> bool | str:
        cylinder = kind.container == "cylinder" and kind.filling in ("in_volume", "dispersed")
        return True if kind == centric_cuboid or cylinder else NOT_APPLICABLE

    return _fill_per_kind(claim, per_case, kinds,
                          lambda k: (("equator_force_excess", "equator_force_spot_contrast") if k == centric_cuboid
                                     else ("equator_force_excess",)), stated)


def claim_equator_weakest(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 8: the dispersed cylinder's equator line is the weakest of the figures."""
    claim = Claim("equator_weakest",
                  "Fig. 8: in the dispersed cylinder fill the equator concentration is 'the weakest and the "
                  "most blurred line' of Figs 4-8.",
                  "equator_excess of cylinder dispersed against each other case shown in Figs 4-7 (cuboid "
                  "dispersed has no figure and is left out); 'blurred' is not judged",
                  "every difference (other - dispersed cylinder) > 2σ (quadrature σ) ⇒ reproduced; any "
                  "< -2σ ⇒ not reproduced; otherwise undecidable")
    summary = {case: summarise(runs, "equator_excess") for case, runs in per_case.items()}
    for case, runs in per_case.items():
        mean, std, sigma = summary[case]
        claim.cells[case] = Cell(mean, std, sigma, len(runs), NOT_APPLICABLE, spread_text(mean, std, sigma, len(runs)))
    weakest = [c for c in per_case if kinds[c] == CaseKind("cylinder", "dispersed")]
    others = [c for c in per_case if kinds[c] in FIGURE_KINDS and kinds[c] != CaseKind("cylinder", "dispersed")]
    if len(weakest) != 1 or not others:
        claim.verdict = NOT_APPLICABLE
        claim.summary = "needs one cylinder dispersed case and at least one other case of Figs 4-7"
        return claim
    w = summary[weakest[0]]
    steps, texts = [], []
    for other in others:
        o = summary[other]
        diff, sigma = o[0] - w[0], math.hypot(o[2], w[2])
        steps.append(signed_verdict(diff, 0.0, sigma, True))
        texts.append(f"{other} − dispersed cylinder = {diff:+.3g} (σ {sigma:.2g}) [{steps[-1]}]")
    claim.verdict = combine(steps)
    claim.cells[weakest[0]].verdict = claim.verdict
    claim.summary = "; ".join(texts)
    return claim


def claim_wall_line_pairs(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 5 against Fig. 4: vertical lines at φ = π/2, π, 3π/2, 2π after in-volume filling,
    only at φ = π, 2π after centric filling."""
    claim = Claim("wall_line_pairs",
                  "Cuboid: 'vertical lines at approx. φ = π/2, π, 3π/2, 2π [in-volume] while in the case of "
                  "centric filling only at approx. φ = π, 2π'.",
                  "wall_line_excess of the columns within 2° of φ = 0°, 180° (wall_lines_x) and of "
                  "φ = 90°, 270° (wall_lines_y) apart, θ 10°-84° and 96°-170°",
                  "cuboid in-volume: both > 2σ ⇒ reproduced; cuboid centric: x lines > 2σ and y lines "
                  "within 2σ ⇒ reproduced; other cases: not stated (n/a)")
    for case, runs in per_case.items():
        kind = kinds[case]
        if not measured(runs, "wall_lines_x", "wall_lines_y"):
            claim.cells[case] = _not_measured(runs)
            continue
        x, y = summarise(runs, "wall_lines_x"), summarise(runs, "wall_lines_y")
        if kind == CaseKind("cuboid", "in_volume"):
            verdict = combine([signed_verdict(x[0], 0.0, x[2], True), signed_verdict(y[0], 0.0, y[2], True)])
        elif kind == CaseKind("cuboid", "centric"):
            verdict = combine([signed_verdict(x[0], 0.0, x[2], True), signed_verdict(y[0], 0.0, y[2], None)])
        else:
            verdict = NOT_APPLICABLE
        text = (f"x lines (φ = 0, π) {spread_text(x[0], x[1], x[2], len(runs))}; "
                f"y lines (φ = π/2, 3π/2) {spread_text(y[0], y[1], y[2], len(runs))}")
        claim.cells[case] = Cell(*x, len(runs), verdict, text)
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


def _pairwise(claim: Claim, per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind],
              key: str, pairs: Sequence[tuple[CaseKind, CaseKind]]) -> Claim:
    """Cells with each case's value of `key`, and a verdict per pair (higher, lower): the
    difference decided at 2σ (quadrature σ) ⇒ reproduced, reversed ⇒ not reproduced."""
    values, repeated = {}, set()
    for case, runs in per_case.items():
        mean, std, sigma = summarise(runs, key)
        if kinds[case] in values:
            repeated.add(kinds[case])      # two cases of one kind: their pairs are ambiguous
        values[kinds[case]] = (case, mean, sigma)
        claim.cells[case] = Cell(mean, std, sigma, len(runs), NOT_APPLICABLE, spread_text(mean, std, sigma, len(runs)))
    steps, texts = [], []
    for hi, lo in pairs:
        if hi not in values or lo not in values or {hi, lo} & repeated:
            continue
        (a, ma, sa), (b, mb, sb) = values[hi], values[lo]
        diff, sigma = ma - mb, math.hypot(sa, sb)
        steps.append(signed_verdict(diff, 0.0, sigma, True))
        texts.append(f"{a} − {b} = {diff:+.3g} (σ {sigma:.2g}) [{steps[-1]}]")
    claim.verdict = combine(steps) if steps else NOT_APPLICABLE
    claim.summary = "; ".join(texts) if texts else "no pair of the stated cases was run"
    return claim


def claim_cylinder_more_diffuse(per_case: Mapping[str, Sequence[RunMeasures]],
                                kinds: Mapping[str, CaseKind]) -> Claim:
    """'The deposit formed in the cylindrical container has a more diffused contact network.'"""
    claim = Claim("cylinder_more_diffuse",
                  "The deposit formed in the cylindrical container has a more diffused contact network (no "
                  "planar walls enforcing contacts in two perpendicular directions).",
                  "order_divergence (the ordering claim's map measure) of the cuboid against the cylinder, "
                  "for each filling run in both",
                  "every difference cuboid − cylinder > 2σ ⇒ reproduced; any reversed beyond 2σ ⇒ not reproduced")
    pairs = [(CaseKind("cuboid", m), CaseKind("cylinder", m)) for m in ("centric", "in_volume", "dispersed")]
    return _pairwise(claim, per_case, kinds, "order_divergence", pairs)


def claim_band_strength(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Figs 7 and 8: weaker bands at π/6 and 5π/6 than after centric filling (Fig. 6)."""
    claim = Claim("band_strength",
                  "Fig. 7: 'weaker and more blurred lines' at θ ≈ π/6 and 5π/6; Fig. 8: 'areas of weak "
                  "concentration' there (weaker than in the cylinder-centric fill).",
                  "upper_band_contrast (the bands claim's measure) of cylinder centric against cylinder "
                  "in-volume and dispersed; 'blurred' is not judged",
                  "both differences centric − other > 2σ ⇒ reproduced; any reversed beyond 2σ ⇒ not reproduced")
    centric = CaseKind("cylinder", "centric")
    pairs = [(centric, CaseKind("cylinder", "in_volume")), (centric, CaseKind("cylinder", "dispersed"))]
    return _pairwise(claim, per_case, kinds, "upper_band_contrast", pairs)


# Folded offsets run from 0° (aligned) to 30° (halfway): 15° is the midpoint between the readings.
OFFSET_MIDPOINT_DEG = 15.0


def claim_band_spot_offset(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind]) -> Claim:
    """Fig. 6: the band's spots 'at the horizontal angle rotated by π/3' from the equator's."""
    claim = Claim("band_spot_offset",
                  "Fig. 6 (cylinder centric): densifications at θ ≈ 7π/36 'at the horizontal angle rotated by "
                  "π/3 as compared to the densification at the equator' (every 2π/3).",
                  "φ offset of the upper band's (30°-36°) m = 3 spots from the equator ring's m = 6 spots, "
                  "folded to 0°-30°. The map holds n and -n, so spots every 2π/3 at the equator come with "
                  "their mirrors (every π/3): 'rotated by π/3' puts the band's spots at the φ of equator "
                  "spots (offset 0°); a close-packed layer's interlayer bonds sit halfway (30°)",
                  "cylinder centric: offset + 2σ < 15° ⇒ reproduced; offset - 2σ > 15° ⇒ not reproduced; "
                  "otherwise undecidable; other cases: not stated (n/a)")
    for case, runs in per_case.items():
        if not measured(runs, "band_spot_offset_deg"):
            claim.cells[case] = _not_measured(runs)
            continue
        mean, std, sigma = summarise(runs, "band_spot_offset_deg")
        verdict = NOT_APPLICABLE
        if kinds[case] == CaseKind("cylinder", "centric"):
            verdict = signed_verdict(OFFSET_MIDPOINT_DEG - mean, 0.0, sigma, True)
        claim.cells[case] = Cell(mean, std, sigma, len(runs), verdict, spread_text(mean, std, sigma, len(runs)) + "°")
    claim.verdict = combine(c.verdict for c in claim.cells.values())
    return claim


FIGURE_ROWS = (claim_circles, claim_spots, claim_forces_at_concentrations, claim_equator_weakest,
               claim_wall_line_pairs, claim_cylinder_more_diffuse, claim_band_strength, claim_band_spot_offset)

