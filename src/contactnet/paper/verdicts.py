"""The decision rule of the claims table and its cells: what a verdict is, how a measure's
runs (seeds) become mean ± spread and a verdict, and what kind of case a column holds.

Decision rule (used everywhere): σ is the larger of the seed-to-seed standard deviation and
the median noise of a single run (with one seed, that noise alone).
An effect |value - null| > 2σ is decided: "reproduced" when its sign (or position) is the
paper's, "not reproduced" otherwise; |value - null| <= 2σ is "undecidable at this noise level"
(for a claim of absence, a non-decided effect is "reproduced": no effect is seen, within 2σ).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np

from contactnet.paper.measures import RunMeasures


REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
UNDECIDABLE = "undecidable"
NOT_APPLICABLE = "n/a"
# A decided effect exceeds this many σ (about 95 % two-sided for a normal error).
DECISION_SIGMAS = 2.0

@dataclass(frozen=True)
class CaseKind:
    """What a case is, read from its content (never from its name): the container's shape
    ('cuboid' | 'cylinder') and the filling method ('centric' | 'in_volume' | 'dispersed')."""

    container: str
    filling: str

    @classmethod
    def of(cls, case: Any) -> "CaseKind":
        """The kind of a contactnet.case.Case."""
        return cls(case.container.shape, case.filling.method)


@dataclass
class Cell:
    """One case's entry in one claim row: mean ± std over seeds, σ used, verdict, details."""

    mean: float
    std: float
    sigma: float
    n_seeds: int
    verdict: str
    text: str

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Cell":
        return cls(float(data["mean"]), float(data["std"]), float(data["sigma"]), int(data["n_seeds"]),
                   str(data["verdict"]), str(data["text"]))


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

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Claim":
        return cls(data["key"], data["statement"], data["measure"], data["rule"],
                   {k: Cell.from_json(v) for k, v in data["cells"].items()}, data["verdict"], data["summary"])


def summarise(runs: Sequence[RunMeasures], key: str) -> tuple[float, float, float]:
    """Mean, seed std and decision σ of one measure over the runs of one case."""
    vals = np.array([r.values[key] for r in runs], dtype=float)
    boots = np.array([r.sigmas[key] for r in runs], dtype=float)
    std = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
    boot = float(np.median(boots)) if len(boots) else 0.0
    return float(vals.mean()), std, max(std, boot)


def signed_verdict(mean: float, null: float, sigma: float, expect_positive: bool | None) -> str:
    """The decision rule for a measure whose effect is its sign (None: a claimed absence)."""
    decided = abs(mean - null) > DECISION_SIGMAS * sigma
    if expect_positive is None:
        return NOT_REPRODUCED if decided else REPRODUCED
    if not decided:
        return UNDECIDABLE
    return REPRODUCED if (mean > null) == expect_positive else NOT_REPRODUCED


def spread_text(mean: float, std: float, sigma: float, n_seeds: int, digits: int = 3) -> str:
    """'mean ± seed std (σ used)'; with one seed there is no spread: 'value ± bootstrap σ'."""
    if n_seeds == 1:
        return f"{mean:.{digits}g} ± {sigma:.2g} (one seed: noise of one run)"
    return f"{mean:.{digits}g} ± {std:.2g} over {n_seeds} seeds (σ {sigma:.2g})"


def combine(verdicts: Iterable[str]) -> str:
    """A claim over several cases: reproduced only if every applicable case is."""
    vs = [v for v in verdicts if v != NOT_APPLICABLE]
    if not vs:
        return NOT_APPLICABLE
    if any(v == NOT_REPRODUCED for v in vs):
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in vs):
        return REPRODUCED
    return UNDECIDABLE


