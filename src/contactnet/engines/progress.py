"""Progress of a long run: steps done of steps planned, and particles inserted of requested.

The plan is an estimate (insertion plus a settling allowance); when a run outlives it the bar's
total grows with it rather than overflowing.

A run in a worker process of a pool (`contactnet paper --jobs N`) cannot draw its own bar
without drawing over the others' bars: given a file instead of True, it writes its progress there
(a small JSON, at most every STATUS_INTERVAL seconds) and engines.progress_board draws every
running run's bar from those files in the pool's own process.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from contactnet.atomic import write_text_atomic

from contactnet.case import Case
from contactnet.physics.bodies import free_fall_time
from contactnet.physics.parameters import CaseParameters, release_height


# seconds between two writes of a progress file: a bar a person reads needs no more
STATUS_INTERVAL = 0.5


def read_status(path: Path) -> dict | None:
    """A progress file's content (label, step, planned, inserted, requested, done), None when
    it is absent or half-written."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


class _HiddenBar:
    """What RunProgress asks of a tqdm bar, for a bar that is not drawn (--no-progress, a status file)."""

    def __init__(self, total: int):
        self.total, self.n = total, 0

    def update(self, n: int) -> None:
        self.n += n

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


class RunProgress:
    """A tqdm bar over simulation steps that also shows particles inserted of requested.

    enabled: True draws the bar on stderr, False nothing; a Path writes the progress to that
    file instead (read_status reads it)."""

    def __init__(self, planned_steps: int, requested: int, label: str, enabled: bool | Path = True):
        self.requested = requested
        self.label = label
        self._status_path = Path(enabled) if isinstance(enabled, (str, Path)) else None
        self._written_at = -STATUS_INTERVAL
        # tracked here too: a disabled tqdm bar (the file's case) keeps no count
        self._step, self._planned, self._inserted = 0, max(1, planned_steps), 0
        if enabled is True:
            from tqdm import tqdm  # here: only a drawn bar needs it (~0.05-0.15 s to import)

            self._bar = tqdm(total=max(1, planned_steps), desc=label, unit="step", unit_scale=True,
                             file=sys.stderr, dynamic_ncols=True, leave=True)
        else:
            self._bar = _HiddenBar(max(1, planned_steps))
        self._bar.set_postfix_str(f"inserted 0/{requested}")
        self._write_status(force=True)

    def _write_status(self, force: bool = False, done: bool = False) -> None:
        now = time.monotonic()
        if self._status_path is None or not (force or now - self._written_at >= STATUS_INTERVAL):
            return
        self._written_at = now
        status = {"label": self.label, "step": self._step, "planned": self._planned,
                  "inserted": self._inserted, "requested": self.requested, "done": done}
        try:
            write_text_atomic(self._status_path, json.dumps(status))
        except OSError:
            pass        # a progress display must never stop a run

    def update(self, step: int, inserted: int | None = None) -> None:
        """Move the bar to `step` (absolute) and show the inserted count when known."""
        self._step, self._planned = step, max(self._planned, step)
        if step > self._bar.total:
            self._bar.total = step
        self._bar.update(max(0, step - self._bar.n))
        if inserted is not None:
            self._inserted = inserted
            self._bar.set_postfix_str(f"inserted {inserted}/{self.requested}", refresh=False)
        self._write_status()

    def close(self) -> None:
        # the run ends where it ends: an estimate that was too generous should not leave the bar short
        self._bar.total = max(self._bar.n, 1)
        self._bar.refresh()
        self._bar.close()
        self._write_status(force=True, done=True)

    def __enter__(self) -> "RunProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# Settling after the last particle lands, measured on the smoke cases (0.1-0.25 s of
# bouncing and creeping for strongly damped rapeseed); an estimate for the bar, not a limit.
SETTLE_ALLOWANCE = 0.15


def estimated_steps(case: Case, params: CaseParameters) -> int:
    """Steps a run is expected to take: the insertion, a fall from the release height (twice
    the free-fall time, for the bounces) and SETTLE_ALLOWANCE, and with a settlement step the
    floor's lowering and a second SETTLE_ALLOWANCE; never more than max_steps."""
    height = release_height(case)
    g = case.gravity if case.has("gravity") else 0.0
    fall = 2.0 * free_fall_time(height, 0.0, g) if g > 0 else 0.0
    seconds = fall + SETTLE_ALLOWANCE
    if case.settlement is not None:
        seconds += case.settlement.drop_time(case.particles.diameter) + SETTLE_ALLOWANCE
    return min(params.max_steps, params.insertion_steps + int(seconds / params.timestep))
