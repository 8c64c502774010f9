"""The claims table: the paper's claims judged per case and overall, and its JSON form.

The measures of one run live in measures.py, the decision rule and the cells in verdicts.py,
one function per claim in claim_rows.py; this module assembles the table. The names of those
modules are re-exported here, so `claims.measure_map`, `claims.REPRODUCED` and the like keep
working for callers of the former single module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from contactnet.paper import claim_rows, figure_claims
from contactnet.paper.claim_rows import PAPER_RING_HARMONIC, claim_modulus
from contactnet.paper.measures import (BOOTSTRAP_SAMPLES, EQUATOR_DEG, LOWER_BAND_DEG, LOWER_FLANKS_DEG,
                                       LOWER_SEARCH_DEG, MEASURES, PERIODOGRAM_ALPHA, UPPER_BAND_DEG,
                                       UPPER_FLANKS_DEG, UPPER_SEARCH_DEG, RingSpectrum, RunMeasures,
                                       band_contrast, band_density_ratio, band_peak_deg, correlation_sigma,
                                       equator_excess, force_density_correlation, map_from_arrays, measure_map,
                                       order_divergence, order_divergence_sigma, resample, ring_phi_profile,
                                       ring_spectrum, wall_line_excess)
from contactnet.paper.verdicts import (DECISION_SIGMAS, NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED, UNDECIDABLE,
                                       CaseKind, Cell, Claim)


@dataclass
class ClaimsTable:
    """The judged claims: the case columns, one Claim per row, and the rule in words."""

    cases: list[str]
    claims: list[Claim]
    decision_rule: str

    def to_dict(self) -> dict[str, Any]:
        return {"cases": self.cases, "decision_rule": self.decision_rule,
                "claims": [c.to_json() for c in self.claims]}

    to_json = to_dict

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "ClaimsTable":
        return cls(list(data["cases"]), [Claim.from_json(c) for c in data["claims"]], data["decision_rule"])


# The rows in the order the report shows them (the modulus row is added apart): the first
# statements (claim_rows), then those about single figures (figure_claims).
CLAIM_ROWS = claim_rows.CLAIM_ROWS + figure_claims.FIGURE_ROWS

DECISION_RULE = (
    "Per case, mean ± std over seeds; σ = max(seed std, median noise of one run), the noise of one "
    f"run being the std over {BOOTSTRAP_SAMPLES} bootstrap resamples of its contacts (equator, bands, "
    "wall lines, circles, spots), the exact isotropic Poisson σ (order divergence), the null σ of the "
    "forces from the spread of cell means within θ rows (force measures) or Fisher's 1/sqrt(K-3) "
    f"(correlation). An effect is decided when |value - null| > {DECISION_SIGMAS:g}σ: 'reproduced' if it "
    "has the paper's sign/position, 'not reproduced' otherwise; not decided: 'undecidable' (for a "
    "claimed absence: 'reproduced'). Ring order: decided per seed, the largest even harmonic of the "
    "equator ring against the variance of resampling whole particles (contacts of one particle "
    f"correlated), significant at p < {PERIODOGRAM_ALPHA:g} for the largest of the even harmonics; a "
    "case takes the verdict of more than half its seeds. "
    "Which claim applies to a case follows from its container shape and filling method, not its name.")


def claims_table(per_case: Mapping[str, Sequence[RunMeasures]], kinds: Mapping[str, CaseKind],
                 modulus_variant: tuple[str, Sequence[RunMeasures]] | None = None) -> ClaimsTable:
    """The claims table: one row per paper statement, one cell per case (and the modulus row).

    `per_case` maps case names to the measures of each seed; `kinds` maps the same names to
    what each case is (CaseKind.of(case): container shape, filling method), which routes the
    verdicts; `modulus_variant` is (case name, measures of that case run with the 'standard'
    formula).
    """
    per_case = {k: list(v) for k, v in per_case.items() if v}
    missing = [k for k in per_case if k not in kinds]
    if missing:
        raise ValueError(f"no CaseKind for case(s) {', '.join(missing)}: verdicts need the container and filling")
    claims = [row(per_case, kinds) for row in CLAIM_ROWS]
    if modulus_variant is not None and modulus_variant[0] in per_case and modulus_variant[1]:
        claims.append(claim_modulus(modulus_variant[0], per_case[modulus_variant[0]],
                                    list(modulus_variant[1])))
    return ClaimsTable(list(per_case), claims, DECISION_RULE)


__all__ = [
    "BOOTSTRAP_SAMPLES", "DECISION_RULE", "DECISION_SIGMAS", "EQUATOR_DEG", "LOWER_BAND_DEG", "LOWER_FLANKS_DEG",
    "LOWER_SEARCH_DEG", "MEASURES", "NOT_APPLICABLE", "NOT_REPRODUCED", "PAPER_RING_HARMONIC", "PERIODOGRAM_ALPHA",
    "REPRODUCED", "UNDECIDABLE", "UPPER_BAND_DEG", "UPPER_FLANKS_DEG", "UPPER_SEARCH_DEG", "CaseKind", "Cell",
    "Claim", "ClaimsTable", "RingSpectrum", "RunMeasures", "band_contrast", "band_density_ratio", "band_peak_deg",
    "claims_table", "correlation_sigma", "equator_excess", "force_density_correlation", "map_from_arrays",
    "measure_map", "order_divergence", "order_divergence_sigma", "resample", "ring_phi_profile", "ring_spectrum",
    "wall_line_excess",
]
