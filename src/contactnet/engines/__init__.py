"""The engines: run a Case with LIGGGHTS or the mini DEM into a run folder.

Both engines implement one protocol (base.Engine: check, write input, execute, read results)
and share one life cycle (lifecycle.execute_run: the folder, its lock, run.json from
"running" to a final state on every exit path) and one run-folder contract (run_folder).
`engine="auto"` prefers LIGGGHTS and falls back to the mini DEM.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from contactnet.engines.liggghts.binary import INSTALL_HINT, find_liggghts
from contactnet.errors import SetupError

if TYPE_CHECKING:
    from contactnet.case import Case
    from contactnet.engines.base import Engine
    from contactnet.engines.launch import LaunchProfile
    from contactnet.engines.run_folder import RunRecord

__all__ = ["ENGINES", "engine_named", "find_liggghts", "run_case", "prepare_run_dir", "select_engine"]

# Names offered from their modules on first use (a module `__getattr__`): a command that needs
# one engine module (check: the limits) does not import the life cycle, the runner and its
# templates (jinja2) by importing this package.
_LAZY = {"ENGINES": "contactnet.engines.base", "Engine": "contactnet.engines.base",
         "check_engine_name": "contactnet.engines.base", "LaunchProfile": "contactnet.engines.launch",
         "execute_run": "contactnet.engines.lifecycle", "check_run_limits": "contactnet.engines.limits",
         "RunRecord": "contactnet.engines.run_folder", "prepare_run_dir": "contactnet.engines.run_folder",
         "derive": "contactnet.physics.parameters"}


def __getattr__(name: str):
    import importlib

    if name not in _LAZY:
        raise AttributeError(f"module 'contactnet.engines' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)


def select_engine(engine: str) -> str:
    """'liggghts' or 'minidem' for a requested engine; 'auto' takes LIGGGHTS when it is installed."""
    from contactnet.engines.base import check_engine_name

    check_engine_name(engine)
    if engine == "auto":
        if find_liggghts():
            return "liggghts"
        print("contactnet: LIGGGHTS is not installed; running the built-in mini DEM instead "
              f"({INSTALL_HINT})", file=sys.stderr)
        return "minidem"
    return engine


def engine_named(chosen: str, requested: str = "", profile: LaunchProfile | None = None) -> Engine:
    """The Engine object of 'liggghts' or 'minidem' (the mini DEM imported only when used);
    `profile` is LIGGGHTS's launch profile (default: serial, or mpirun for np > 1)."""
    if chosen == "liggghts":
        from contactnet.engines.liggghts.runner import LiggghtsEngine
        return LiggghtsEngine(profile)
    try:
        from contactnet.engines.minidem import MiniDemEngine
    except ImportError:
        if requested == "auto":
            raise SetupError("LIGGGHTS is not installed and the mini DEM engine is not available",
                             "engine 'auto'", INSTALL_HINT) from None
        raise SetupError("the mini DEM engine is not available in this installation",
                         "--engine minidem", "use --engine liggghts") from None
    return MiniDemEngine()


def run_case(case: Case, out_dir: str | Path, *, engine: str = "auto", np: int = 1,
             initial: Any = None, force: bool = False, progress: bool = True,
             check_timestep: bool = True, profile: LaunchProfile | None = None) -> RunRecord:
    """Run `case` to a settled packing in out_dir with the chosen engine and return its RunRecord.

    The case is derived (and its time step checked unless check_timestep is False) and the
    engine's own checks are made before the folder is touched. `initial` is a LIGGGHTS dump
    custom file whose particles replace the filling; np > 1 runs LIGGGHTS under mpirun, or under
    the given launch `profile`. A time-limited run is returned with status 'time_limit';
    failures raise SetupError or RunError with run.json left 'failed' (or 'interrupted').
    """
    from contactnet.engines.lifecycle import execute_run
    from contactnet.engines.limits import check_run_limits
    from contactnet.physics.parameters import derive

    params = derive(case, check_timestep=check_timestep)
    check_run_limits(case, params)     # steps, output size, insertion region: for both engines
    chosen = select_engine(engine)
    return execute_run(engine_named(chosen, engine, profile), case, params, out_dir, np=np, initial=initial,
                       force=force, progress=progress)
