"""A ledger of analysed runs: one small JSON file per run, enough to judge claims without the
run's dumps, so that a sweep of many CPU-hours can be done a part at a time and committed.

A fill-settings sweep at full size (issue 18) is ~100 runs of 3000 spheres, up to 40 minutes
each: more than one sitting of a 2-core machine, and the run folders (dumps of several MB)
are not committed. The ledger keeps, per run, what the claims table reads (the run's claim
measures, status, wall time, provenance) under the run's full fingerprint (case hash, engine
and its version, contactnet version, the hash of the deck's commands, np: engines.fingerprint). A later
invocation, on another machine, takes an entry only when the fingerprint a new run would have
matches it exactly; any difference (a changed case, deck command or LIGGGHTS version) makes the
run be done again, never a mixed result. An entry lacks the maps and figures, so only claim
tables are judged from it (the sweep), never a report with figures (the reproduction writes
entries but reads its own run folders).

Entry name: `<case>-<case hash>-<engine>-np<N>.json` (the seed is part of the case hash).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from contactnet.case import Case
from contactnet.case.fingerprint import case_hash
from contactnet.engines.fingerprint import RunFingerprint, resolve_engine, run_fingerprint
from contactnet.engines.run_folder import read_run_json, write_json_atomic
from contactnet.errors import ContactnetError, SetupError
from contactnet.paper.results import SETTLED, SeedRun

LEDGER_FORMAT = 1


def _canonical(value: Any) -> str:
    """JSON text that compares equal for equal content (NaN included, which != itself)."""
    return json.dumps(value, sort_keys=True, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))


def entry_name(case: Case, engine: str, np: int) -> str:
    chosen = resolve_engine(engine)
    return f"{case.name}-{case_hash(case)}-{chosen}-np{max(1, int(np)) if chosen == 'liggghts' else 1}.json"


class Ledger:
    """The entries in one folder: `find` one for a seed's case, `record` an analysed run."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def path_of(self, case: Case, engine: str, np: int) -> Path:
        return self.folder / entry_name(case, engine, np)

    def find(self, case: Case, engine: str, np: int, case_name: str, seed_index: int) -> tuple[SeedRun | None, str]:
        """The ledger's run for this seeded case, or None and why not ("" when there is no entry)."""
        path = self.path_of(case, engine, np)
        if not path.is_file():
            return None, ""
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if data.get("format") != LEDGER_FORMAT:
                return None, f"ledger entry {path.name} has format {data.get('format')!r}, not {LEDGER_FORMAT}"
            old = RunFingerprint.from_json(data["fingerprint"])
            run = SeedRun.from_json(data["seed_run"], case_name)
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError, ContactnetError) as exc:
            return None, f"ledger entry {path.name} is unreadable ({type(exc).__name__}: {exc})"
        reasons = old.differences(run_fingerprint(case, engine, np))
        if reasons:
            return None, f"ledger entry {path.name} not used: " + "; ".join(reasons)
        if run.status != SETTLED or run.measures is None or run.seed_index != seed_index:
            return None, f"ledger entry {path.name} holds no settled, measured run of seed{seed_index}"
        return replace(run, reused=True, redone_because=""), ""

    def record(self, run: SeedRun, case: Case, engine: str, np: int) -> None:
        """Write the entry of a settled, measured run, with the fingerprint its run.json holds
        (the engine's own: it names the LIGGGHTS version that really ran). A run without one is
        not recorded: the ledger must never hold a run it cannot match."""
        if run.status != SETTLED or run.measures is None or run.error:
            return
        try:
            data = read_run_json(run.run_dir)
        except ContactnetError:
            return
        fingerprint = data.get("fingerprint") if isinstance(data, dict) else None
        if not isinstance(fingerprint, dict):
            return
        seed_run = replace(run, reused=False, redone_because="").to_json()
        path = self.path_of(case, engine, np)
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
            if _canonical([old.get("fingerprint"), old.get("seed_run")]) == _canonical([fingerprint, seed_run]):
                return      # the same run again (a reused folder): the committed entry stays as it is
        except (OSError, json.JSONDecodeError, AttributeError):
            pass
        entry = {"format": LEDGER_FORMAT, "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                 "fingerprint": fingerprint, "seed_run": seed_run}
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            write_json_atomic(path, entry)
        except OSError as exc:
            raise SetupError(f"cannot write the ledger entry: {exc.strerror}", str(self.folder),
                             "give --ledger a writable folder with free space") from None


def ledger_status(folder: Path) -> dict[str, Any]:
    """How many entries a ledger holds (for the sweep's report)."""
    entries = sorted(Path(folder).glob("*.json")) if Path(folder).is_dir() else []
    return {"folder": str(folder), "entries": len(entries)}
