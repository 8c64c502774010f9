"""jobs.json: the Slurm tasks a command submitted and has not collected yet, by point key.

It lives in the command's output folder (the shared file system), so that the next
invocation of the same command, on any login node, finds the tasks again instead of
submitting their points twice.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from contactnet.engines.run_folder import write_json_atomic

RECORD = "jobs.json"


@dataclass(frozen=True)
class Submitted:
    """One submitted array task: its Slurm id ('123_4'), submitit's folder and its files."""

    job_id: str
    folder: str
    label: str
    stdout: str
    stderr: str
    result: str
    submitted_at: float

    @property
    def task_id(self) -> str:
        return self.job_id

    @property
    def array_id(self) -> str:
        """The job array's id ('123' of '123_4')."""
        return self.job_id.split("_")[0]

    @property
    def result_file(self) -> Path:
        return Path(self.result)


class JobRecord:
    """The key -> Submitted table of one state folder, read once and written by save()."""

    def __init__(self, state_dir: Path):
        self.path = Path(state_dir) / RECORD
        self._entries: dict[str, Submitted] = {}
        self._changed = False
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            data = {}
        for key, entry in (data.get("tasks", {}) if isinstance(data, dict) else {}).items():
            try:
                self._entries[key] = Submitted(**entry)
            except TypeError:       # an entry of another version: as if never submitted
                self._changed = True

    def get(self, key: str) -> Submitted | None:
        return self._entries.get(key)

    def put(self, key: str, submitted: Submitted) -> None:
        self._entries[key] = submitted
        self._changed = True

    def drop(self, key: str) -> None:
        if self._entries.pop(key, None) is not None:
            self._changed = True

    def save(self) -> None:
        """Write the table when it changed (atomically: a reader never sees half of it)."""
        if not self._changed:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.path, {"tasks": {k: asdict(v) for k, v in self._entries.items()}})
        self._changed = False
