"""Where a result comes from, and whether a run folder may stand for a case.

Provenance: every output of an analysis, a study or a reproduction names the engine and its
version, the case and its hash (`case.fingerprint.case_hash`) and the contactnet version.
Dumps analysed without a run.json say so ("dumps from <path>, engine unknown").

Reuse: a run folder stands for a case only when the fingerprint recorded in its run.json
matches the case's. This module holds the one function that decides it (`reuse_verdict`), used
by the reproduction and the study alike; the engines' own fingerprint API can replace it
behind the same signature. The keys read from run.json are, in this order of preference:

    run.json["fingerprint"]              (a top-level block, as the engines may record it)
    run.json["extra"]["fingerprint"]     (the block `stamp_fingerprint` writes)

and inside that block:

    "case_hash"   16 hex digits of case_hash(case)          (required: no hash, no reuse)
    "engine"      "liggghts" | "minidem"                   (else run.json["engine"])
    "np"          processes of the run                      (else the -np of run.json["command"])
    "case"        normalised_case(case), for the why-line   (optional)
    "outcome"     "settled" | "time_limit" | "run_error"   (optional; set by stamp_fingerprint)

and, outside it, run.json["seed"] (the seed the engine says it used), run.json["status"].
A run.json without a fingerprint block (a run made before fingerprints) stands for a case
when the case it recorded (run.json["case_text"] with run.json["seed"]) hashes equal, and
its run.json["engine"] and np match; it is never reused on its name alone.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

from contactnet import __version__
from contactnet.case import Case, parse_case
from contactnet.case.fingerprint import case_hash, differences, normalised_case
from contactnet.engines.run_folder import RUN_JSON, RunRecord, read_record, write_record
from contactnet.errors import ContactnetError

FINGERPRINT_KEY = "fingerprint"
# Outcomes of a run that a reproduction or a study may keep: the solver ran and answered.
RUN_OUTCOMES = ("settled", "time_limit", "run_error")


# --------------------------------------------------------------------------- provenance

@dataclass(frozen=True)
class Provenance:
    """What made a result: engine and version, case name and hash, contactnet version.

    `engine` is None for plain dumps with no run.json; `source` is the run folder or the
    dumps' path; `case_hash_from` says where the hash came from ("fingerprint": recorded by
    the run; "case text": computed from the case text the run recorded, with its seed).
    """

    source: str
    engine: str | None = None
    engine_version: str | None = None
    case_name: str | None = None
    case_hash: str | None = None
    case_hash_from: str | None = None
    contactnet_version: str = __version__

    @property
    def engine_text(self) -> str:
        if self.engine is None:
            return "engine unknown"
        return f"{self.engine} {self.engine_version or '(version unknown)'}"

    def line(self) -> str:
        """One line for a figure's footer or a file's header."""
        if self.engine is None:
            return f"contactnet {self.contactnet_version}: dumps from {self.source}, engine unknown"
        case = f"case {self.case_name} (hash {self.case_hash or 'unknown'})"
        return f"contactnet {self.contactnet_version}: {self.engine_text}, {case}, run {self.source}"

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Provenance":
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in data.items() if k in known})


def of_dumps(paths: Sequence[str | Path]) -> Provenance:
    """Provenance of dumps analysed without a run folder: nothing known but their path."""
    shown = ", ".join(str(p) for p in paths[:2]) + (", …" if len(paths) > 2 else "")
    return Provenance(source=shown or "<no files>")


def of_run(run_dir: Path, record: RunRecord | None = None) -> Provenance:
    """Provenance of a run folder from its run.json: the recorded fingerprint's case hash, or
    else the hash of the case text the run recorded (with the run's seed)."""
    run_dir = Path(run_dir)
    record = record or read_record(run_dir)
    block = recorded_fingerprint(run_dir)
    digest, origin = (block.get("case_hash"), "fingerprint") if block.get("case_hash") else (None, None)
    if digest is None:
        recorded = recorded_case(run_dir, record)
        if recorded is not None:
            digest, origin = case_hash(recorded), "case text"
    # the engine named by its own record (the stamp names the one asked for; they agree for real runs)
    return Provenance(source=str(run_dir), engine=record.engine,
                      engine_version=record.engine_version, case_name=record.case_name,
                      case_hash=digest, case_hash_from=origin)


# --------------------------------------------------------------------------- fingerprints

def recorded_case(run_dir: Path, record: RunRecord) -> Case | None:
    """The case a run recorded (its case text, with the seed it ran), or None when the text
    is not a readable case."""
    try:
        case = parse_case(record.case_text, record.case_file or str(Path(run_dir) / RUN_JSON))
    except ContactnetError:
        return None
    return replace(case, seed=record.seed)


def _raw_record(run_dir: Path) -> dict[str, Any]:
    try:
        data = json.loads((Path(run_dir) / RUN_JSON).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def recorded_fingerprint(run_dir: Path) -> dict[str, Any]:
    """The fingerprint block of a run's run.json (top-level first, then extra), or {}."""
    data = _raw_record(run_dir)
    block = data.get(FINGERPRINT_KEY)
    if not isinstance(block, dict):
        block = (data.get("extra") or {}).get(FINGERPRINT_KEY)
    return block if isinstance(block, dict) else {}


def fingerprint_of(case: Case, engine: str, np: int) -> dict[str, Any]:
    """The fingerprint block of a case run with an engine on np processes."""
    return {"case_hash": case_hash(case), "engine": engine, "np": int(np),
            "contactnet_version": __version__, "case": normalised_case(case)}


def stamp_fingerprint(run_dir: Path, case: Case, engine: str, np: int, outcome: str) -> None:
    """Record the case's fingerprint and the run's outcome in run.json's extra, unless the
    engine recorded one itself. Called after a run answered (settled, time limit, run error):
    a set-up failure gets no stamp, so it is never taken for an outcome."""
    run_dir = Path(run_dir)
    if recorded_fingerprint(run_dir).get("case_hash"):
        return
    record = read_record(run_dir)
    record.extra[FINGERPRINT_KEY] = {**fingerprint_of(case, engine, np), "outcome": outcome}
    write_record(run_dir, record)


@dataclass(frozen=True)
class ReuseVerdict:
    """Whether a run folder may stand for a case, and if not, why (one short line each)."""

    reusable: bool
    reasons: list[str] = field(default_factory=list)
    outcome: str | None = None       # the recorded outcome when reusable

    @property
    def why(self) -> str:
        return "; ".join(self.reasons)


def reuse_verdict(run_dir: Path, case: Case, engine: str, np: int,
                  outcomes: Sequence[str] = RUN_OUTCOMES) -> ReuseVerdict:
    """May the run in run_dir stand for `case` run by `engine` on `np` processes?

    Yes only when its run.json records a fingerprint whose case hash, engine and np match, and
    its outcome is one of `outcomes` (a run that failed to set up is never kept). The reasons
    name what differs, e.g. `particles.friction 0.3 → 0.9`.
    """
    run_dir = Path(run_dir)
    if not (run_dir / RUN_JSON).is_file():
        return ReuseVerdict(False, ["no run yet"])
    try:
        record = read_record(run_dir)
    except ContactnetError:
        return ReuseVerdict(False, ["its run.json is unreadable"])
    engine_block = _raw_record(run_dir).get(FINGERPRINT_KEY)
    if isinstance(engine_block, dict):
        # the engine's own fingerprint (case, engine and its version, contactnet version, deck
        # templates, np, initial set) is compared by engines.fingerprint; the run's status is
        # judged below as an outcome (a kept run error is reusable here, not there)
        from contactnet.engines.fingerprint import reuse_verdict as fingerprint_verdict
        _, reasons = fingerprint_verdict(run_dir, case, engine, np, statuses=(record.status,))
    else:
        reasons = _legacy_reasons(run_dir, record, case, engine, np)
    outcome = _outcome_of(recorded_fingerprint(run_dir), record)
    if outcome not in outcomes:
        reasons.append(f"its run ended '{record.status}'" + (f" ({record.message})" if record.message else ""))
    return ReuseVerdict(not reasons, reasons, outcome if not reasons else None)


def _legacy_reasons(run_dir: Path, record: RunRecord, case: Case, engine: str, np: int) -> list[str]:
    """Why a run without an engine fingerprint (made before fingerprints, or stamped by
    `stamp_fingerprint`) cannot stand for `case`: judged by its stamp or its recorded case text."""
    block = recorded_fingerprint(run_dir)
    if block.get("case_hash"):
        recorded_hash, old = block["case_hash"], block.get("case")
    else:
        recorded = recorded_case(run_dir, record)
        if recorded is None:
            return ["its run.json records no fingerprint and no readable case"]
        recorded_hash, old = case_hash(recorded), normalised_case(recorded)
    reasons: list[str] = []
    if recorded_hash != case_hash(case):
        reasons += differences(old, normalised_case(case)) if isinstance(old, dict) else []
        if not reasons:
            reasons.append(f"case hash {recorded_hash} → {case_hash(case)}")
    if record.seed != case.seed and not reasons:
        # the engine's own record of its seed disagrees with the stamp: trust the engine
        reasons.append(f"seed {record.seed} → {case.seed}")
    recorded_engine = block.get("engine") or record.engine
    if recorded_engine != engine:
        reasons.append(f"engine {recorded_engine} → {engine}")
    recorded_np = int(block.get("np") or record.processes)
    if recorded_np != int(np):
        reasons.append(f"np {recorded_np} → {np}")
    return reasons


def _outcome_of(block: dict[str, Any], record: RunRecord) -> str | None:
    """What a run answered: the stamped outcome, else its status; a failed run counts as a run
    error only when its life cycle recorded it so (a set-up failure, or a failure of unknown
    kind, is left undecided and so retried)."""
    if block.get("outcome"):
        return block["outcome"]
    if record.status in ("settled", "time_limit"):
        return record.status
    if record.status == "failed" and record.extra.get("failure_kind") == "run_error":
        return "run_error"
    return None
