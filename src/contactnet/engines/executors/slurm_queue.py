"""What Slurm says of a job array's tasks: their states, asked of squeue (which also knows the
tasks that ended less than MinJobAge ago) and, for older ones, of sacct where accounting runs.

A state is Slurm's own word (PENDING, RUNNING, COMPLETED, CANCELLED, TIMEOUT, PREEMPTED,
NODE_FAIL, OUT_OF_MEMORY, ...), reported to the user as it is.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from typing import Iterable

from contactnet.errors import SetupError

# states of a task that will still run or is running (a requeued task is pending again)
QUEUED = frozenset({"PENDING", "CONFIGURING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "RESV_DEL_HOLD",
                    "SUSPENDED"})
RUNNING = frozenset({"RUNNING", "COMPLETING", "STAGE_OUT", "SIGNALING", "RESIZING"})
ACTIVE = QUEUED | RUNNING
# the word for a task Slurm no longer knows: an array task cancelled before it started leaves
# no record of its own, and without accounting (sacct) an ended task is forgotten after MinJobAge
UNKNOWN = "UNKNOWN (no longer known to Slurm: cancelled before it started, or purged)"
INSTALL_HINT = ("run on a machine that can submit to Slurm (a login node), or install Slurm's client commands "
                "(Debian: apt-get install -y slurm-client; a test cluster: .ci/slurm-up); "
                "or drop --executor slurm to run here")
_TIMEOUT_S = 30


def require_slurm() -> None:
    """Raise SetupError when sbatch or squeue cannot be found: nothing can be submitted."""
    for command in ("sbatch", "squeue", "scancel"):
        if shutil.which(command) is None:
            raise SetupError(f"--executor slurm needs Slurm's {command}, which was not found",
                             f"PATH={os.environ.get('PATH', '')}", INSTALL_HINT)


def _ask(command: list[str]) -> str | None:
    """A Slurm command's output, None when it fails (no accounting, a purged job id)."""
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout if done.returncode == 0 else None


def _parse(text: str | None) -> dict[str, str]:
    states: dict[str, str] = {}
    for line in (text or "").splitlines():
        job_id, sep, state = line.strip().partition("|")
        if sep and job_id:
            # sacct writes "CANCELLED by 0": the state is the first word
            states[job_id] = state.split()[0] if state.split() else UNKNOWN
    return states


def _squeue(jobs: list[str]) -> list[str]:
    # -r: one line per array task; -t all: also the tasks that ended (for MinJobAge)
    return ["squeue", "-h", "-r", "-t", "all", "-o", "%i|%T", "-j", ",".join(jobs)]


def task_states(task_ids: Iterable[str]) -> dict[str, str]:
    """Slurm state of every task id ('123_4'; a plain job '123'), UNKNOWN where Slurm has none."""
    wanted = sorted(set(task_ids))
    if not wanted:
        return {}
    jobs = sorted({t.split("_")[0] for t in wanted})
    text = _ask(_squeue(jobs))
    if text is None:
        # squeue refuses the whole list when one job id is no longer known: ask one by one
        text = "\n".join(t for t in (_ask(_squeue([j])) for j in jobs) if t)
    states = _parse(text)
    missing = [t for t in wanted if t not in states]
    if missing and shutil.which("sacct"):
        states.update({k: v for k, v in _parse(_ask(["sacct", "-n", "-P", "-X", "-o", "JobID,State", "-j",
                                                     ",".join(sorted({t.split('_')[0] for t in missing}))])).items()
                       if k in missing})
    return {t: states.get(t, UNKNOWN) for t in wanted}
