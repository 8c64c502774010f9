"""A run's fingerprint: what a run was made from, so that a result is reused only for the same
case, engine and code.

The fingerprint holds the normalised case and its hash (contactnet.case.fingerprint), the
engine and its version, the contactnet version, the hash of the LIGGGHTS deck the run was given
(its commands and the files it reads, without comments: engines.liggghts.deck_hash) and the
number of MPI processes. Every run writes it into run.json (RunRecord.fingerprint);
`reuse_verdict` compares a run folder's fingerprint with the one a new run would have and says,
one line per difference, why the old run cannot stand for the new one
(`particles.friction 0.3 → 0.9`, `engine minidem → liggghts`).
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from contactnet import __version__
from contactnet.case import Case
from contactnet.case.fingerprint import case_hash, differences, normalised_case
from contactnet.engines.base import check_engine_name
from contactnet.engines.run_folder import read_run_json
from contactnet.errors import ContactnetError

# the statuses a run may be reused with by default: only a packing that settled answers its case
REUSABLE_STATUSES = ("settled",)


@dataclass(frozen=True)
class RunFingerprint:
    """What a run is made of. `engine_version` is None where it is not known (LIGGGHTS not
    installed here); `deck_hash` is None for the mini DEM, which reads no deck, and for a
    LIGGGHTS run that stopped before its deck was written; `np` is 1 for the mini DEM, which
    runs in one process."""

    case_hash: str
    engine: str
    engine_version: str | None
    contactnet_version: str
    deck_hash: str | None
    np: int
    initial_hash: str | None = None   # the --initial particle set's content, when a run started from one
    case: dict[str, Any] = field(default_factory=dict, compare=False)   # the normalised case, for words

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "RunFingerprint":
        """The fingerprint of a run.json entry; a malformed one is a ContactnetError."""
        try:
            return cls(case_hash=str(data["case_hash"]), engine=str(data["engine"]),
                       engine_version=None if data.get("engine_version") is None else str(data["engine_version"]),
                       contactnet_version=str(data["contactnet_version"]),
                       # a run made before deck hashes has a templates_hash instead: None here,
                       # so it differs from every deck (its deck is not known)
                       deck_hash=None if data.get("deck_hash") is None else str(data["deck_hash"]),
                       np=int(data["np"]),
                       initial_hash=None if data.get("initial_hash") is None else str(data["initial_hash"]),
                       case=dict(data.get("case") or {}))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ContactnetError(f"the run fingerprint is malformed ({type(exc).__name__}: {exc})",
                                  "run.json, key 'fingerprint'", "rerun the case with --force") from None

    def differences(self, new: "RunFingerprint") -> list[str]:
        """What changed from this (an old run's) fingerprint to `new`, one line each; empty if
        they match. An engine version unknown on either side is not counted as a change."""
        lines: list[str] = []
        if self.case_hash != new.case_hash:
            lines += differences(self.case, new.case) or [f"case hash {self.case_hash} → {new.case_hash}"]
        if self.engine != new.engine:
            lines.append(f"engine {self.engine} → {new.engine}")
        elif None not in (self.engine_version, new.engine_version) and self.engine_version != new.engine_version:
            lines.append(f"{self.engine} version {self.engine_version} → {new.engine_version}")
        if self.contactnet_version != new.contactnet_version:
            lines.append(f"contactnet version {self.contactnet_version} → {new.contactnet_version}")
        if self.deck_hash != new.deck_hash and self.engine == new.engine:
            old = self.deck_hash or "not recorded (a run made before decks were hashed)"
            lines.append(f"LIGGGHTS deck {old} → {new.deck_hash}")
        if self.np != new.np:
            lines.append(f"np {self.np} → {new.np}")
        if self.initial_hash != new.initial_hash:
            lines.append(f"initial particles {self.initial_hash or 'none'} → {new.initial_hash or 'none'}")
        return lines


def initial_hash(initial: Any) -> str | None:
    """SHA-256 (16 hex digits) of an initial particle set: a file's bytes, or an in-memory
    frame's ids, positions, radii and velocities; None without one."""
    if initial is None:
        return None
    digest = hashlib.sha256()
    if isinstance(initial, (str, Path)):
        try:
            digest.update(Path(initial).read_bytes())
        except OSError as exc:
            raise ContactnetError(f"cannot read the initial particle file: {exc.strerror}", str(initial),
                                  "give an existing, readable LIGGGHTS dump custom file to --initial") from None
    else:
        for name in ("ids", "positions", "radii", "velocities"):
            value = getattr(initial, name, None)
            if value is not None:
                digest.update(name.encode() + value.tobytes())
    return digest.hexdigest()[:16]


def resolve_engine(engine: str) -> str:
    """'liggghts' or 'minidem' for a requested engine, quietly ('auto': LIGGGHTS when installed)."""
    from contactnet.engines.liggghts.binary import find_liggghts

    check_engine_name(engine)
    if engine == "auto":
        return "liggghts" if find_liggghts() else "minidem"
    return engine


def current_engine_version(engine: str) -> str | None:
    """The version a run with `engine` would record: LIGGGHTS's banner version (None when the
    binary is absent), or the contactnet version for the mini DEM, which is part of it."""
    if engine == "liggghts":
        from contactnet.engines.liggghts.binary import liggghts_version
        return liggghts_version()
    return __version__


def run_fingerprint(case: Case, engine: str, np: int = 1, *, initial: Any = None,
                    engine_version: str | None = None, with_deck: bool = True) -> RunFingerprint:
    """The fingerprint a run of `case` with `engine` ('auto', 'liggghts', 'minidem') on `np`
    processes (from the particle set `initial`, if any) has. The engine version is asked of
    the installed engine unless given (a run passes the version its engine reported). The
    LIGGGHTS deck is rendered into a scratch folder and hashed, unless `with_deck` is False
    (a run hashes the deck it writes itself)."""
    chosen = resolve_engine(engine)
    deck_hash = None
    if chosen == "liggghts" and with_deck:
        from contactnet.engines.liggghts.deck_hash import expected_deck_hash
        deck_hash = expected_deck_hash(case, initial)
    return RunFingerprint(
        case_hash=case_hash(case), engine=chosen,
        engine_version=engine_version if engine_version is not None else current_engine_version(chosen),
        contactnet_version=__version__,
        deck_hash=deck_hash,
        np=max(1, int(np)) if chosen == "liggghts" else 1,
        initial_hash=initial_hash(initial), case=normalised_case(case))


def _run_json(run_dir: str | Path) -> dict[str, Any]:
    data = read_run_json(run_dir)
    if not isinstance(data, dict):
        raise ContactnetError("run.json does not hold a run record", str(Path(run_dir) / "run.json"),
                              "rerun the case with --force")
    return data


def recorded_fingerprint(run_dir: str | Path) -> RunFingerprint | None:
    """The fingerprint in a run folder's run.json, or None when the run has none (made before
    fingerprints were recorded). A missing or unreadable run.json is a ContactnetError."""
    data = _run_json(run_dir).get("fingerprint")
    return RunFingerprint.from_json(data) if isinstance(data, dict) else None


def reuse_verdict(run_dir: str | Path, case: Case, engine: str, np: int = 1, *, initial: Any = None,
                  statuses: tuple[str, ...] = REUSABLE_STATUSES) -> tuple[bool, list[str]]:
    """Whether the run in `run_dir` may stand for a run of `case` with `engine` on `np`
    processes (from the particle set `initial`, if any), and the reasons when not, one line each (`particles.friction 0.3 → 0.9`,
    `engine minidem → liggghts`, `status failed (reusable: settled)`). A folder without a
    run.json, with an unreadable one or without a fingerprint is not reusable, with its reason."""
    try:
        data = _run_json(run_dir)
        old = RunFingerprint.from_json(data["fingerprint"]) if isinstance(data.get("fingerprint"), dict) else None
    except ContactnetError as exc:
        return False, [exc.what]
    if old is None:
        return False, ["the run has no fingerprint (made by an older contactnet)"]
    try:
        new = run_fingerprint(case, engine, np, initial=initial)
    except ContactnetError as exc:       # a case its deck refuses: no run can stand for it
        return False, [exc.what]
    reasons = old.differences(new)
    status = data.get("status")
    if status not in statuses:
        reasons.append(f"status {status} (reusable: {', '.join(statuses)})")
    return not reasons, reasons
