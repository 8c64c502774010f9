"""The run folder both engines leave behind, and its machine-readable record `run.json`.

Layout (the analysis relies on nothing else):
    run.json            RunRecord below
    in.deck | scene.json  the LIGGGHTS deck, or the mini DEM's scene description
    log.liggghts        the engine's log
    post/atoms_<step>.dump   dump custom frames (id type x y z vx vy vz fx fy fz omegax omegay omegaz radius)
    post/pairs_<step>.dump   dump local frames of compute pair/gran/local (keywords in run.json)
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from contactnet.atomic import write_text_atomic
from contactnet.errors import ContactnetError

RUN_JSON = "run.json"
POST_DIR = "post"
ATOMS_PATTERN = "post/atoms_*.dump"
PAIRS_PATTERN = "post/pairs_*.dump"
PAIR_KEYWORDS = ("pos", "id", "force", "force_normal", "delta")
ATOM_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                "omegax", "omegay", "omegaz", "radius")


@dataclass
class RunRecord:
    """What a run did: enough to reproduce it and to read its dumps without guessing."""

    case_name: str
    case_file: str | None
    case_text: str
    engine: str                       # "liggghts" or "minidem"
    engine_version: str
    command: list[str]
    seed: int
    parameters: dict[str, Any]        # CaseParameters.to_dict()
    atoms_pattern: str = ATOMS_PATTERN
    pairs_pattern: str | None = PAIRS_PATTERN
    pair_keywords: list[str] = field(default_factory=lambda: list(PAIR_KEYWORDS))
    atom_columns: list[str] = field(default_factory=lambda: list(ATOM_COLUMNS))
    status: str = "running"           # running | settled | time_limit | failed
    exit_code: int | None = None
    wall_time: float | None = None
    engine_time: float | None = None  # seconds inside the engine's own loop, when it says
    steps: int | None = None
    simulated_time: float | None = None
    particles_requested: int | None = None
    particles_inserted: int | None = None
    particles_final: int | None = None
    max_speed: float | None = None
    kinetic_energy: float | None = None
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    fingerprint: dict[str, Any] | None = None   # engines.fingerprint.RunFingerprint.to_json()

    @property
    def processes(self) -> int:
        """MPI processes of the run: the N of `mpirun -np N` in its command, else 1."""
        if "-np" in self.command[:-1]:
            return int(self.command[self.command.index("-np") + 1])
        return 1


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to a temporary name and rename it, so a reader never sees half a file."""
    write_text_atomic(path, json.dumps(data, indent=2, default=_jsonable) + "\n")


def _jsonable(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    if isinstance(obj, float):
        return repr(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_record(run_dir: Path, record: RunRecord) -> None:
    write_json_atomic(Path(run_dir) / RUN_JSON, asdict(record))


def read_record(run_dir: Path) -> RunRecord:
    """Read run.json of a run folder; a missing or unreadable one is a user error."""
    path = Path(run_dir) / RUN_JSON
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ContactnetError(f"no {RUN_JSON} in {run_dir}", str(path),
                              "give the dump files directly, or run the case with contactnet run") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ContactnetError(f"cannot read {RUN_JSON}: {exc}", str(path),
                              "the run may have been interrupted; rerun it with --force") from None
    known = {f for f in RunRecord.__dataclass_fields__}
    return RunRecord(**{k: v for k, v in data.items() if k in known})


def is_run_folder(path: Path) -> bool:
    return Path(path).is_dir() and (Path(path) / RUN_JSON).is_file()
