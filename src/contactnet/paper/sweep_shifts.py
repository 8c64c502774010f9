"""How far each claim measure moves between a sweep point and the baseline, against the noise.

A verdict can flip for a point because the point's mean crossed 2σ of the null by seed noise,
and a verdict can stay although the measure moved: the verdicts alone cannot say whether a fill
setting matters. This module compares the measures themselves. Per case and measure:

    d = mean(point) − mean(baseline),   σ_d = sqrt(σ_b² / n_b + σ_p² / n_p)

with σ the claims' σ of one run (verdicts.summarise: the larger of the seed std and the noise
of one run) and n the seeds. A point of one seed has no spread of its own, so its σ_p is the
baseline's σ_b (the same fill noise assumed). A θ or φ position (a measure in degrees) is read off
map cells, so its σ is at least the cell's quantisation error, cell/√12.

σ from three seeds is itself uncertain, so the test is Student's t: a move when |d| exceeds
t(0.975, ν) σ_d with ν = (n_b − 1) + (n_p − 1) (two seeds of error freedom for one seed against
three, four for three against three), which keeps the chance of a move at 5 % per comparison for
normal errors; when both sides have one seed σ is the bootstrap noise alone and the normal
quantile stands. `detectable` = t σ_d is the smallest shift the comparison could show: one seed
against three detects only shifts above 4.30 × sqrt(4/3) ≈ 5.0 σ_b, three against three above
2.78 × sqrt(2/3) ≈ 2.3 σ: that is what "one seed is enough" can promise.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

from contactnet.paper.measures import RunMeasures
from contactnet.paper.verdicts import summarise

CONFIDENCE = 0.95          # two-sided: a move is a shift outside the 95 % interval of the noise

# The ring's harmonics are decided per seed against their own null (ring_null.py): a harmonic
# number or a p-value has no mean and σ to compare. The lower band's measures are the upper's
# mirror images (the map holds n and −n: the same contrast, the peak at 180° minus the upper's),
# so comparing both would count one shift twice.
_NOT_COMPARED_PREFIXES = ("ring_", "lower_band_")


@dataclass(frozen=True)
class Shift:
    """One measure of one case at a point against the baseline."""

    case: str
    measure: str
    baseline: float
    point: float
    difference: float
    sigma: float            # σ_d of the difference
    detectable: float       # t σ_d: the smallest shift this comparison can show
    seeds: tuple[int, int]  # (point, baseline)

    @property
    def moved(self) -> bool:
        return abs(self.difference) > self.detectable

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "seeds": list(self.seeds), "moved": self.moved}


def compared_measures(runs: Sequence[RunMeasures]) -> list[str]:
    """The measures every run has, in the runs' order, without the per-seed ring statistics and
    the lower band's mirror images."""
    keys = [k for k in runs[0].values if not k.startswith(_NOT_COMPARED_PREFIXES)]
    return [k for k in keys if all(k in r.values and k in r.sigmas for r in runs)]


@functools.lru_cache(maxsize=None)
def critical_t(n_point: int, n_baseline: int) -> float:
    """t(0.975, ν) for ν = (n_b − 1) + (n_p − 1); the normal quantile when ν is 0."""
    from scipy import stats    # the sweep's report only: analyses never import this module
    dof = (n_baseline - 1) + (n_point - 1)
    q = 0.5 + CONFIDENCE / 2.0
    return float(stats.t.ppf(q, dof) if dof > 0 else stats.norm.ppf(q))


def _summary(runs: Sequence[RunMeasures], key: str, cell_deg: float) -> tuple[float, float]:
    mean, _, sigma = summarise(runs, key)
    if key.endswith("_deg"):
        sigma = max(sigma, cell_deg / math.sqrt(12.0))   # a position read off cells: their quantisation
    return mean, sigma


def measure_shifts(point: Mapping[str, Sequence[RunMeasures]],
                   baseline: Mapping[str, Sequence[RunMeasures]], *, cell_deg: float) -> list[Shift]:
    """Every measure of every case the point ran (and the baseline has), point against baseline;
    cell_deg is the maps' cell size (the resolution of the measures in degrees)."""
    shifts = []
    for case, runs in point.items():
        base = list(baseline.get(case) or [])
        runs = list(runs)
        if not runs or not base:
            continue
        for key in compared_measures([*base, *runs]):
            b_mean, b_sigma = _summary(base, key, cell_deg)
            p_mean, p_sigma = _summary(runs, key, cell_deg)
            if len(runs) == 1:
                p_sigma = b_sigma     # one seed has no spread: the baseline's fill noise stands in
            sigma = math.sqrt(b_sigma ** 2 / len(base) + p_sigma ** 2 / len(runs))
            if not all(math.isfinite(x) for x in (b_mean, p_mean, sigma)):
                continue      # a measure a run could not take (no spots to offset): no shift to speak of
            shifts.append(Shift(case, key, b_mean, p_mean, p_mean - b_mean, sigma,
                                critical_t(len(runs), len(base)) * sigma, (len(runs), len(base))))
    return shifts


def _row(s: Shift) -> str:
    return (f"| {s.case} | {s.measure} | {s.baseline:.3g} | {s.point:.3g} | {s.difference:+.3g} | "
            f"{s.detectable:.2g} | {abs(s.difference) / s.sigma if s.sigma else math.inf:.1f} |")


def markdown(shifts: Mapping[str, Sequence[Shift]], full: Sequence[str] = ()) -> str:
    """The sweep.md section: per point, how many measures moved (and the chance count), the moves;
    for the points in `full` (those of fewer seeds) every comparison with its detectable shift."""
    head = ("| case | measure | baseline | point | d | detectable (t σ_d) | |d|/σ_d |\n"
            "|---|---|---|---|---|---|---|")
    parts = [f"## Measures that moved\n\nPer point and case, each claim measure's mean against the baseline's: "
             f"d = point − baseline, σ_d = sqrt(σ_b²/n_b + σ_p²/n_p) from the claims' σ of one run (a point of "
             f"one seed takes the baseline's σ; a position in degrees at least the cell's cell/√12), a move when "
             f"|d| > t σ_d, t being Student's {100 * CONFIDENCE:g} % quantile for the seeds' degrees of freedom "
             f"((n_b − 1) + (n_p − 1): t = 4.30 for one seed against three, 2.78 for three against three), so "
             f"{100 * (1 - CONFIDENCE):g} % of comparisons move by chance for normal errors. The detectable column is the smallest shift the comparison "
             f"could show."]
    for label, rows in shifts.items():
        moved = [s for s in rows if s.moved]
        seeds = sorted({s.seeds for s in rows})
        seed_text = ", ".join(f"{p} seed(s) against {b}" for p, b in seeds)
        parts.append(f"### {label}\n\n{len(moved)} of {len(rows)} comparisons moved ({seed_text}; "
                     f"about {(1 - CONFIDENCE) * len(rows):.1f} expected by chance)"
                     + (":\n\n" + head + "\n" + "\n".join(_row(s) for s in moved) if moved else "."))
        if label in full:
            parts.append(f"Every comparison of {label} (the point has fewer seeds than the baseline):\n\n"
                         + head + "\n" + "\n".join(_row(s) for s in rows))
    return "\n\n".join(parts) + "\n"
