"""The results of a study as they cross modules: one task's result (a packing point or a
collision probe), its packing summary and its collision errors. The runner fills them and
writes them as result.json; the report reads them. Each has `to_json`/`from_json`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

RESULT_VERSION = 2      # 2: fingerprint key (case hash), provenance, dataclasses
FAILED = "failed"                  # a run outcome: the case failed (kept, like a settled run)
SETUP_FAILED = "setup_failed"      # could not start or keep its files: never kept, retried


def _known(cls: type, data: dict[str, Any]) -> dict[str, Any]:
    """The entries of `data` that are fields of the dataclass `cls` (newer keys ignored)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in data.items() if k in names}


class FlatRecord:
    """to_json/from_json of a dataclass whose fields are plain JSON values."""

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]):
        return cls(**_known(cls, data))


@dataclass
class PackingSummary(FlatRecord):
    """The analysis numbers a study compares between settings (from summary.json)."""

    n_particles: int | None = None
    n_contacts: int | None = None
    coordination_number: float | None = None
    packing_fraction_core: float | None = None
    equator_fraction: float | None = None
    mean_force: float | None = None
    force_source: str | None = None


@dataclass
class CollisionErrors(FlatRecord):
    """A collision probe against the exact Kuwabara-Kono collision (study.collision)."""

    restitution: float | None = None
    exact_restitution: float | None = None
    restitution_error: float | None = None
    peak_overlap: float | None = None
    exact_peak_overlap: float | None = None
    peak_overlap_error: float | None = None
    energy_error: float | None = None


@dataclass
class TaskResult:
    """One finished task of a study: what it ran (point, derived numerics), how it ended, what
    it cost and measured, and what made it (provenance: engine, version, case and hash)."""

    # Only the key is required: a hand-written or partial result.json reads with defaults.
    key: str
    kind: str = "packing"           # "packing" | "collision"
    point: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    above_limit: bool = False
    damping_factor: float = 1.0
    timestep: float | None = None
    timestep_rayleigh_fraction: float | None = None
    timestep_limit_fraction: float | None = None
    rayleigh_time: float | None = None
    impact_speed: float | None = None
    notes: list[str] = field(default_factory=list)
    status: str | None = None       # settled | time_limit | failed | ok (collision) | setup_failed
    message: str = ""
    wall_time: float | None = None
    steps: int | None = None
    simulated_time: float | None = None
    n_particles: int | None = None
    atom_steps_per_s: float | None = None
    summary: PackingSummary | None = None
    maps: str | None = None         # maps.npz relative to the task folder
    collision: CollisionErrors | None = None
    provenance: dict[str, Any] | None = None    # analysis.provenance.Provenance.to_json()
    version: int = RESULT_VERSION

    @property
    def failed(self) -> bool:
        return self.status in (FAILED, SETUP_FAILED)

    def to_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["summary"] = self.summary.to_json() if self.summary else None
        out["collision"] = self.collision.to_json() if self.collision else None
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "TaskResult":
        values = _known(cls, data)
        if values.get("summary") is not None:
            values["summary"] = PackingSummary.from_json(values["summary"])
        if values.get("collision") is not None:
            values["collision"] = CollisionErrors.from_json(values["collision"])
        return cls(**values)
