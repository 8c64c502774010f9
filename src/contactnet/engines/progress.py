"""Progress of a long run: steps done of steps planned, and particles inserted of requested.

The plan is an estimate (insertion plus a settling allowance); when a run outlives it the bar's
total grows with it rather than overflowing.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

from contactnet.case import Case
from contactnet.physics.bodies import free_fall_time
from contactnet.physics.parameters import CaseParameters, release_height


class RunProgress:
    """A tqdm bar over simulation steps that also shows particles inserted of requested."""

    def __init__(self, planned_steps: int, requested: int, label: str, enabled: bool = True):
        self.requested = requested
        self._bar = tqdm(total=max(1, planned_steps), desc=label, unit="step", unit_scale=True,
                         disable=not enabled, file=sys.stderr, dynamic_ncols=True, leave=True)
        self._bar.set_postfix_str(f"inserted 0/{requested}")

    def update(self, step: int, inserted: int | None = None) -> None:
        """Move the bar to `step` (absolute) and show the inserted count when known."""
        if step > self._bar.total:
            self._bar.total = step
        self._bar.update(max(0, step - self._bar.n))
        if inserted is not None:
            self._bar.set_postfix_str(f"inserted {inserted}/{self.requested}", refresh=False)

    def close(self) -> None:
        # the run ends where it ends: an estimate that was too generous should not leave the bar short
        self._bar.total = max(self._bar.n, 1)
        self._bar.refresh()
        self._bar.close()

    def __enter__(self) -> "RunProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# Settling after the last particle lands, measured on the smoke cases (0.1-0.25 s of
# bouncing and creeping for strongly damped rapeseed); an estimate for the bar, not a limit.
SETTLE_ALLOWANCE = 0.15


def estimated_steps(case: Case, params: CaseParameters) -> int:
    """Steps a run is expected to take: the insertion, a fall from the release height (twice
    the free-fall time, for the bounces) and SETTLE_ALLOWANCE; never more than max_steps."""
    height = release_height(case)
    g = case.gravity if case.has("gravity") else 0.0
    fall = 2.0 * free_fall_time(height, 0.0, g) if g > 0 else 0.0
    settle = int((fall + SETTLE_ALLOWANCE) / params.timestep)
    return min(params.max_steps, params.insertion_steps + settle)
