"""Engine selection: run a Case with LIGGGHTS or the mini DEM into a run folder.

Both engines take the same Case and CaseParameters and leave the same kind of run folder
(runrecord.py). `engine="auto"` prefers LIGGGHTS and falls back to the mini DEM.
"""

from __future__ import annotations

import sys
from pathlib import Path

from contactnet.case import Case
from contactnet.errors import ContactnetError
from contactnet.engines.limits import check_run_limits
from contactnet.physics.parameters import derive
from contactnet.engines.run_folder import RunRecord
from contactnet.engines.liggghts import INSTALL_HINT, find_liggghts

ENGINES = ("auto", "liggghts", "minidem")
# Files and dump patterns a run writes; --force replaces these and deletes nothing else.
RUN_OUTPUTS = ("run.json", "in.deck", "log.liggghts", "initial.data", "insertion_face.stl", "scene.json",
               "post/atoms_*.dump", "post/pairs_*.dump", "post/final.restart")

__all__ = ["ENGINES", "find_liggghts", "run_case", "prepare_run_dir", "select_engine"]


def select_engine(engine: str) -> str:
    """'liggghts' or 'minidem' for a requested engine; 'auto' takes LIGGGHTS when it is installed."""
    if engine not in ENGINES:
        raise ContactnetError(f"unknown engine {engine!r}", "--engine", f"use one of {', '.join(ENGINES)}")
    if engine == "auto":
        if find_liggghts():
            return "liggghts"
        print("contactnet: LIGGGHTS is not installed; running the built-in mini DEM instead "
              f"({INSTALL_HINT})", file=sys.stderr)
        return "minidem"
    return engine


def prepare_run_dir(out_dir: str | Path, force: bool) -> Path:
    """Create the run folder; a non-empty one is reused only with force, and then only the
    outputs of a previous run (RUN_OUTPUTS) are removed, so stale frames cannot mix in."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ContactnetError(f"the output path {out_dir} exists and is not a folder", str(out_dir),
                              "choose another -o folder")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        if not force:
            raise ContactnetError(f"the output folder {out_dir} is not empty", str(out_dir),
                                  "choose another -o folder, or pass --force to overwrite the previous run in it")
        for pattern in RUN_OUTPUTS:
            for old in out_dir.glob(pattern):
                if old.is_file():
                    old.unlink()
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


def _minidem_run(engine: str):
    """The mini DEM's run(), imported only when it is used."""
    try:
        from contactnet.engines.minidem import run
    except ImportError:
        if engine == "auto":
            raise ContactnetError("LIGGGHTS is not installed and the mini DEM engine is not available",
                                  "engine 'auto'", INSTALL_HINT) from None
        raise ContactnetError("the mini DEM engine is not available in this installation",
                              "--engine minidem", "use --engine liggghts") from None
    return run


def run_case(case: Case, out_dir: str | Path, *, engine: str = "auto", np: int = 1,
             initial: str | Path | None = None, force: bool = False, progress: bool = True,
             check_timestep: bool = True) -> RunRecord:
    """Run `case` to a settled packing in out_dir with the chosen engine and return its RunRecord.

    The case is derived (and its time step checked unless check_timestep is False) before the
    folder is touched. `initial` is a LIGGGHTS dump custom file whose particles replace the
    filling; np > 1 runs LIGGGHTS under mpirun. A time-limited run is returned with status
    'time_limit'; failures raise ContactnetError with run.json left saying 'failed'.
    """
    params = derive(case, check_timestep=check_timestep)
    check_run_limits(case, params)     # steps, output size, insertion region: for both engines
    chosen = select_engine(engine)
    if chosen == "liggghts":
        from contactnet.engines import liggghts
        liggghts.require_liggghts()
        out = prepare_run_dir(out_dir, force)
        return liggghts.run(case, params, out, np=np, initial=initial, progress=progress)
    minidem_run = _minidem_run(engine)
    from contactnet.engines.minidem.scene import refuse_unsupported
    refuse_unsupported(case)      # before the folder is touched, so a refusal leaves nothing behind
    out = prepare_run_dir(out_dir, force)
    return minidem_run(case, params, out, initial=initial, progress=progress)
