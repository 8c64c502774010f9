"""The run folder both engines leave behind (its contract, defined here once), its machine-readable
record `run.json`, and taking a folder for a run (lock, refusal of a used folder, --force).

What a run folder holds (RUN_FOLDER_CONTRACT; the analysis relies on nothing else):
    run.json            RunRecord below
    in.deck | scene.json  the LIGGGHTS deck, or the mini DEM's scene description
    initial.data, insertion_face.stl   the deck's data file (--initial) and insertion mesh (dispersed)
    container.stl       the container of mesh walls (as the run ends)
    container_walls.stl, container_floor.stl   a settlement step's two meshes (the floor is lowered)
    log.liggghts | log.minidem          the engine's log
    restart_forced_liggghts_<step>.data  what LIGGGHTS writes when a signal stops it
    post/               everything the engine dumps:
        atoms_<step>.dump   dump custom frames (id type x y z vx vy vz fx fy fz omegax omegay omegaz radius)
        pairs_<step>.dump   dump local frames of compute pair/gran/local (keywords in run.json)
        walls_<step>.dump   dump local frames of compute wall/gran/local (mesh walls only)
        atoms_<step>.vtu    VTK frames (output.vtk), final.restart (LIGGGHTS)
    analysis/           what `contactnet analyze` / `run` made of the dumps: tables, maps, figures
`run --force` removes all of these (post/ and analysis/ whole), and the temporary files of
interrupted writes, before the new run starts, so nothing of the previous run can mix in;
files outside the contract (a user's notes) are kept.
"""

from __future__ import annotations

import contextlib
import json
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator

from contactnet.atomic import write_text_atomic
from contactnet.engines.faults import setup_error
from contactnet.engines.lock import LOCK_NAME, RunFolderLock
from contactnet.errors import ContactnetError, SetupError, locate

RUN_JSON = "run.json"
POST_DIR = "post"
ANALYSIS_DIR = "analysis"
ATOMS_PATTERN = "post/atoms_*.dump"
PAIRS_PATTERN = "post/pairs_*.dump"
# particle-wall contacts of compute wall/gran/local (LIGGGHTS with mesh walls), same keywords as
# the pairs; run.json names them in extra["walls_pattern"] and extra["wall_keywords"]
WALLS_PATTERN = "post/walls_*.dump"
PAIR_KEYWORDS = ("pos", "id", "force", "force_normal", "delta")
ATOM_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                "omegax", "omegay", "omegaz", "radius")



def wall_contacts_dumped(case: Any) -> bool:
    """Whether a LIGGGHTS run of the case dumps particle-wall contacts: mesh walls and pair dumps."""
    return case.container.mesh_walls and case.has("walls") and "pairs" in case.output.dumps


@dataclass(frozen=True)
class RunFile:
    """One entry of the run-folder contract: a file name or glob pattern (relative to the run
    folder; a folder entry covers everything in it), who writes it and what it is."""

    pattern: str
    writer: str          # "both", "liggghts", "minidem" or "analysis"
    what: str
    folder: bool = False


RUN_FOLDER_CONTRACT: tuple[RunFile, ...] = (
    RunFile(RUN_JSON, "both", "the run record (RunRecord): case, parameters, fingerprint, outcome"),
    RunFile("in.deck", "liggghts", "the LIGGGHTS deck"),
    RunFile("initial.data", "liggghts", "the read_data file of an --initial particle set"),
    RunFile("insertion_face.stl", "liggghts", "the insertion face of a dispersed fill"),
    RunFile("container.stl", "liggghts", "the container of mesh walls (container.walls = \"mesh\") as the run ends"),
    RunFile("container_walls.stl", "liggghts", "a settlement step's side walls, which reach below the lowered floor"),
    RunFile("container_floor.stl", "liggghts", "a settlement step's floor, the mesh fix move/mesh lowers"),
    RunFile("log.liggghts", "liggghts", "LIGGGHTS's output, as it printed it"),
    # LIGGGHTS answers SIGTERM (mpirun's, when another rank died) by writing this restart
    RunFile("restart_forced_liggghts_*.data", "liggghts", "the restart LIGGGHTS writes when a signal stops it"),
    RunFile("scene.json", "minidem", "the mini DEM's scene: walls, terms, time step"),
    RunFile("log.minidem", "minidem", "the mini DEM's log: one line per settling check"),
    RunFile(POST_DIR, "both", "the dumps: atoms_<step>.dump, pairs_<step>.dump, atoms_<step>.vtu, final.restart",
            folder=True),
    RunFile(ANALYSIS_DIR, "analysis", "the analysis of the dumps: maps, tables, summary, figures", folder=True),
    # atomic.atomic_path's temporary siblings, left only by a write that was killed
    RunFile(".*.tmp*", "both", "half-written files of an interrupted write"),
)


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
    status: str = "running"           # running | settled | time_limit | failed | interrupted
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
        """MPI processes of the run: its fingerprint's np, else the N of `mpirun -np N` in its
        command (records made before fingerprints), else 1."""
        if isinstance(self.fingerprint, dict) and isinstance(self.fingerprint.get("np"), int):
            return self.fingerprint["np"]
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


# what run.json keeps when the disk is too full for the whole record
ESSENTIAL_FIELDS = ("case_name", "engine", "engine_version", "seed", "status", "exit_code", "wall_time", "steps",
                    "message")


def write_record(run_dir: Path, record: RunRecord) -> None:
    """Write run.json atomically; an OSError (full disk, read-only folder) is a SetupError."""
    try:
        write_json_atomic(Path(run_dir) / RUN_JSON, asdict(record))
    except OSError as exc:
        raise setup_error(exc, f"write {RUN_JSON}", Path(run_dir) / RUN_JSON) from None


def write_final_record(run_dir: Path, record: RunRecord) -> SetupError | None:
    """Write the final run.json of a run, even on a full disk, so it never stays 'running'.

    The atomic write needs room for a second copy; when it fails, the record is written in
    place over the old one (whose blocks the truncation frees), and when even that fails, a
    record of the essentials, smaller than the running one. Returns None when the whole record
    was written, else the SetupError of the failed atomic write, for the caller to report.
    """
    path = Path(run_dir) / RUN_JSON
    try:
        write_record(run_dir, record)
        return None
    except SetupError as exc:
        failure = exc
    full = asdict(record)
    essentials = {k: full[k] for k in ESSENTIAL_FIELDS}
    for data in (full, essentials):
        try:
            with open(path, "w", encoding="utf-8") as f:
                f.write(json.dumps(data, default=_jsonable) + "\n")
        except OSError:
            continue
        return None if data is full else failure
    return failure


def read_run_json(run_dir: str | Path) -> Any:
    """The parsed content of a run folder's run.json; a missing or unreadable one is a user error."""
    path = Path(run_dir) / RUN_JSON
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ContactnetError(f"no {RUN_JSON} in {run_dir}", str(path),
                              "give the dump files directly, or run the case with contactnet run") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ContactnetError(f"cannot read {RUN_JSON}: {exc}", str(path),
                              "the run may have been interrupted; rerun it with --force") from None


def read_record(run_dir: Path) -> RunRecord:
    """Read run.json of a run folder; a missing, unreadable or malformed one is a user error.

    A record still 'running' whose folder no process holds (its run was killed before it could
    write the outcome: kill -9, a power cut) is returned as 'interrupted', saying so."""
    record = record_from_json(read_run_json(run_dir), Path(run_dir) / RUN_JSON)
    if record.status == "running" and not RunFolderLock(run_dir).held():
        record.status = "interrupted"
        record.message = "the run ended without recording its outcome (its process was killed); run it again"
    return record


# fields a run.json must have, and the JSON types each may take (None where the field allows it)
_REQUIRED = {"case_name": (str,), "case_text": (str,), "engine": (str,), "engine_version": (str,),
             "command": (list,), "seed": (int,), "parameters": (dict,),
             "case_file": (str, type(None))}
_TYPED = {"atoms_pattern": (str,), "pairs_pattern": (str, type(None)), "pair_keywords": (list,),
          "atom_columns": (list,), "status": (str,), "extra": (dict,), "fingerprint": (dict, type(None))}


def record_from_json(data: Any, path: Path) -> RunRecord:
    """A RunRecord from run.json's content; a record that is not an object, lacks a field the
    analysis needs or has one of the wrong type is a ContactnetError naming the key."""
    fix = "rerun the case with --force (run.json is written by contactnet run, not by hand)"
    if not isinstance(data, dict):
        raise ContactnetError(f"{RUN_JSON} does not hold a run record (a JSON object)", str(path), fix)
    for key, types in {**_REQUIRED, **_TYPED}.items():
        if key not in data:
            if key in _REQUIRED:
                raise ContactnetError(f"{RUN_JSON} lacks the key '{key}'", locate(path, key=key), fix)
        elif not isinstance(data[key], types) or isinstance(data[key], bool):
            raise ContactnetError(f"{RUN_JSON} has a {type(data[key]).__name__} for '{key}', which must be "
                                  f"{' or '.join('null' if t is type(None) else t.__name__ for t in types)}",
                                  locate(path, key=key), fix)
    known = set(RunRecord.__dataclass_fields__)
    return RunRecord(**{k: v for k, v in data.items() if k in known})


def is_run_folder(path: Path) -> bool:
    return Path(path).is_dir() and (Path(path) / RUN_JSON).is_file()


def previous_run_files(run_dir: Path) -> list[Path]:
    """Everything in run_dir that the contract says a run (or its analysis) wrote."""
    run_dir = Path(run_dir)
    found: dict[Path, None] = {}
    for entry in RUN_FOLDER_CONTRACT:
        for path in sorted(run_dir.glob(entry.pattern)):
            if path.name != LOCK_NAME:
                found[path] = None
    return list(found)


def clear_previous_run(run_dir: Path) -> list[Path]:
    """Remove every file and folder of a previous run (previous_run_files) and return them."""
    removed = previous_run_files(run_dir)
    for path in removed:
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink(missing_ok=True)
        except OSError as exc:
            raise setup_error(exc, "remove the previous run's files (--force)", path) from None
    return removed


def _check_output_path(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise SetupError(f"the output path {out_dir} exists and is not a folder", str(out_dir),
                         "choose another -o folder")


def _make_folder(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise setup_error(exc, "create the run folder", out_dir) from None


def _refuse_or_clear(out_dir: Path, force: bool) -> None:
    if not any(p.name != LOCK_NAME for p in out_dir.iterdir()):
        return
    if not force:
        raise SetupError(f"the output folder {out_dir} is not empty", str(out_dir),
                         "choose another -o folder, or pass --force to overwrite the previous run in it")
    clear_previous_run(out_dir)


@contextlib.contextmanager
def claim_run_folder(out_dir: str | Path, force: bool) -> Iterator[Path]:
    """Take out_dir for a run: create it, lock it against other runs (held until the block
    ends), refuse it when it holds anything unless `force`, and then clear the previous run
    (clear_previous_run). Every failure is a SetupError; a refusal leaves a new folder absent."""
    out_dir = Path(out_dir)
    _check_output_path(out_dir)
    created = not out_dir.exists()
    _make_folder(out_dir)
    lock = RunFolderLock(out_dir)
    try:
        lock.acquire()
        try:
            _refuse_or_clear(out_dir, force)
        except BaseException:
            lock.release()
            raise
    except SetupError:
        if created:
            _remove_if_empty(out_dir)
        raise
    try:
        yield out_dir
    finally:
        lock.release()


def _remove_if_empty(folder: Path) -> None:
    with contextlib.suppress(OSError):
        folder.rmdir()


def prepare_run_dir(out_dir: str | Path, force: bool) -> Path:
    """Create the run folder; a non-empty one is taken only with force, and then the previous
    run's files (RUN_FOLDER_CONTRACT) are removed, so stale frames cannot mix in. No lock is
    kept: for writing a deck; a run takes the folder with claim_run_folder."""
    with claim_run_folder(out_dir, force) as folder:
        return folder
