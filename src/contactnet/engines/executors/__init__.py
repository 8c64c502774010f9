"""Executors: where the independent calls of a study, a reproduction or one run are computed.

`local` runs them in worker processes here (engines.pool); `slurm` submits them as one Slurm
job array through submitit; `sbatch` writes a job-array script and task list to submit by hand.
"""

from contactnet.engines.executors.base import Calls, Detached, Executor, Incomplete

EXECUTORS = ("local", "slurm")

__all__ = ["Calls", "Detached", "Executor", "Incomplete", "LocalExecutor", "EXECUTORS"]


def __getattr__(name: str):
    # the worker pool (multiprocessing, sockets) only when asked for: the command line imports
    # this package for Detached on every command
    if name == "LocalExecutor":
        from contactnet.engines.executors.local import LocalExecutor

        return LocalExecutor
    raise AttributeError(f"module 'contactnet.engines.executors' has no attribute {name!r}")
