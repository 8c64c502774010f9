"""Whether a study's finished task can stand for the task now: its key names the case and the
point, but not what ran it, so the task's run folders are asked.

A packing point's run is held to the fingerprint a new run of the point's case would have
(engines.fingerprint: LIGGGHTS version, contactnet version, the deck's commands, np): a
LIGGGHTS upgrade, a new contactnet or an edited deck template makes the point be run again,
never a table that mixes points of two codes. A collision probe runs two spheres from an
explicit start (its deck is not the case's), so its runs are held to the engine's and
contactnet's versions.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from contactnet import __version__
from contactnet.case import Case
from contactnet.engines.fingerprint import (current_engine_version, recorded_fingerprint, resolve_engine,
                                            reuse_verdict)
from contactnet.errors import ContactnetError
from contactnet.study.grid import apply_point

# the outcomes a study keeps as results (a run that failed deterministically is one)
KEPT_STATUSES = ("settled", "time_limit", "failed")
# the run folders of a collision probe (study.collision.measure_collision)
COLLISION_RUNS = ("damped", "elastic")


def stale_because(kind: str, point: dict, folder: Path, case: Case, engine: str) -> list[str]:
    """Why the finished task (`kind` 'packing' or 'collision' of `point`, in `folder`) cannot
    stand for the same task run now, one line each; [] when it can."""
    if kind == "packing":
        point_case = apply_point(case, point).case
        _, reasons = reuse_verdict(Path(folder) / "run", point_case, engine, 1, statuses=KEPT_STATUSES)
        return reasons
    chosen = resolve_engine(engine)
    version = current_engine_version(chosen)
    lines: list[str] = []
    for name in COLLISION_RUNS:
        try:
            old = recorded_fingerprint(Path(folder) / name)
        except ContactnetError as exc:
            return [f"{name} run: {exc.what}"]
        if old is None:
            return [f"{name} run: no fingerprint (made by an older contactnet)"]
        new = replace(old, engine=chosen, engine_version=version, contactnet_version=__version__)
        lines += [f"{name} run: {line}" for line in old.differences(new) if line not in lines]
    return sorted(set(lines), key=lines.index)
