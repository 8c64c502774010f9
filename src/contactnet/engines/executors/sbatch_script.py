"""`--emit-sbatch DIR`: a plain job-array script and its task list, for sites where users
submit by hand, instead of submitting through submitit.

DIR/contactnet.sbatch   the script: `sbatch DIR/contactnet.sbatch` runs every point
DIR/tasks.tsv           one line per point: array index, call file, point name
DIR/calls/<i>.pkl       the pickled call of point i (the same function and arguments the
                        other executors run), DIR/calls/<i>.result.pkl its outcome
DIR/logs/<job>_<i>.out  each task's log (Slurm does not create the folder: it is made here)

Each task runs one point in its own run folder, so a later invocation of the same command
(without --emit-sbatch) reuses the finished points by their fingerprints and runs the rest.
"""

from __future__ import annotations

import os
import pickle
import shlex
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import contactnet
from contactnet.atomic import write_bytes_atomic, write_text_atomic
from contactnet.engines.executors.base import Calls, Detached
from contactnet.engines.executors.cluster_config import ClusterOptions
from contactnet.engines.executors.slurm import sbatch_parameters

SCRIPT = "contactnet.sbatch"
TASKS = "tasks.tsv"
CALLS = "calls"
LOGS = "logs"
RUNNER = "contactnet.engines.executors.call_file"


def _directives(cluster: ClusterOptions, np: int) -> list[str]:
    lines = cluster.sbatch_directives()
    # ntasks for srun inside a task; memory and extra lines are already in the cluster's lines
    lines += [f"#SBATCH --{k}" if v is True else f"#SBATCH --{k}={v}"
              for k, v in sbatch_parameters(ClusterOptions(), np).items()]
    return lines


def script_text(n_tasks: int, folder: Path, cluster: ClusterOptions, np: int, job_name: str) -> str:
    """The job-array script of n_tasks points whose task list and calls are in `folder`."""
    folder = folder.resolve()
    # the package this command runs from, first on the task's path: the same code runs there
    package_root = Path(contactnet.__file__).resolve().parents[1]
    q = shlex.quote
    return "\n".join([
        "#!/bin/bash",
        f"# written by contactnet: one array task per line of {TASKS}; submit with  sbatch {q(str(folder / SCRIPT))}",
        f"#SBATCH --job-name={job_name}",
        f"#SBATCH --array=0-{n_tasks - 1}",
        f"#SBATCH --output={folder / LOGS}/%A_%a.out",
        f"#SBATCH --chdir={q(os.getcwd())}",
        *_directives(cluster, np),
        "set -euo pipefail",
        f'line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" {q(str(folder / TASKS))})',
        'call=$(printf "%s\\n" "$line" | cut -f2)',
        'echo "contactnet task $SLURM_ARRAY_TASK_ID: $(printf "%s\\n" "$line" | cut -f3)"',
        f'export PYTHONPATH={q(str(package_root))}"${{PYTHONPATH:+:$PYTHONPATH}}"',
        f'exec {q(sys.executable)} -m {RUNNER} "$call"',
        ""])


@dataclass
class SbatchScriptExecutor:
    """Writes the calls as a job-array script and task list in `folder`, then stops (Detached)."""

    folder: Path
    cluster: ClusterOptions = field(default_factory=ClusterOptions)
    np: int = 1
    job_name: str = "contactnet"
    name: str = "sbatch"

    def run(self, calls: Calls, *, jobs: int = 1, in_process: bool = False,
            on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        folder = Path(self.folder).resolve()
        (folder / CALLS).mkdir(parents=True, exist_ok=True)
        (folder / LOGS).mkdir(parents=True, exist_ok=True)
        lines = []
        for i, (args, label) in enumerate(zip(calls.args, calls.labels)):
            call = folder / CALLS / f"{i:05d}.pkl"
            write_bytes_atomic(call, pickle.dumps((calls.fn, args)))
            # the name is the last field: a tab in it would shift nothing the script reads
            lines.append(f"{i}\t{call}\t{' '.join(label.split())}")
        write_text_atomic(folder / TASKS, "\n".join(lines) + "\n")
        script = folder / SCRIPT
        write_text_atomic(script, script_text(len(lines), folder, self.cluster, self.np, self.job_name))
        script.chmod(0o755)
        raise Detached(f"{calls.what}: wrote a job array of {len(lines)} point(s) instead of submitting it\n"
                       f"  script: {script}\n  tasks:  {folder / TASKS}\n"
                       f"  next:   sbatch {script}   (from any login node that sees these folders); then run "
                       "the same command again without --emit-sbatch to collect the finished points")
