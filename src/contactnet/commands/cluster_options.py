"""The options that choose where a command's runs are computed (--executor local|slurm) and
what a Slurm job array asks for; one argparse group, shared by `run`, `study` and `paper`."""

from __future__ import annotations

import argparse
from pathlib import Path

from contactnet.commands import at_least
from contactnet.engines.executors import EXECUTORS, Executor, LocalExecutor
from contactnet.engines.executors.cluster_config import DEFAULT_TIME_LIMIT_MIN, TABLE, cluster_options
from contactnet.errors import ContactnetError


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the 'where the runs go' group: --executor, the cluster options, --detach, --emit-sbatch."""
    group = parser.add_argument_group("where the runs go (Slurm)")
    group.add_argument("--executor", choices=EXECUTORS, default="local",
                       help="local: worker processes on this machine (default); slurm: one Slurm job array "
                            "through submitit (the output folder must be on a file system the nodes share)")
    group.add_argument("--partition", default=None, help="Slurm partition of the tasks (default: the cluster's)")
    group.add_argument("--time-limit", default=None, metavar="TIME",
                       help=f"time limit of each task, minutes or H:M:S or D-H:M:S (default {DEFAULT_TIME_LIMIT_MIN} min)")
    group.add_argument("--cpus-per-task", type=at_least(1), default=None, metavar="N",
                       help="CPUs of each task (default 1)")
    group.add_argument("--mem", default=None, metavar="SIZE", help="memory of each task, such as 4G (default: the cluster's)")
    group.add_argument("--sbatch-line", action="append", default=[], metavar="OPTION",
                       help="one more sbatch option for every task, such as --qos=high (repeatable)")
    group.add_argument("--cluster-config", type=Path, default=None, metavar="FILE",
                       help=f"a TOML file whose [{TABLE}] table sets partition, time_limit, cpus_per_task, mem, "
                            "sbatch_lines (the options above win over it)")
    group.add_argument("--detach", action="store_true",
                       help="with --executor slurm: submit and return at once; the same command run again "
                            "collects the finished points")
    group.add_argument("--emit-sbatch", type=Path, default=None, metavar="DIR",
                       help="write a job-array script and task list to DIR instead of running or submitting "
                            "(submit it with sbatch; the same command run again collects the finished points)")


def executor_from_args(args: argparse.Namespace, *, np: int = 1, progress: bool = True) -> Executor:
    """The executor the options ask for; `np` LIGGGHTS ranks per run (a Slurm task's ntasks)."""
    local = args.executor == "local" and args.emit_sbatch is None
    if args.detach and args.executor != "slurm":
        raise ContactnetError("--detach needs --executor slurm", "--detach",
                              "add --executor slurm, or drop --detach to run here")
    if local:
        return LocalExecutor()
    cluster = cluster_options(args.cluster_config, partition=args.partition, time_limit=args.time_limit,
                              cpus_per_task=args.cpus_per_task, mem=args.mem, sbatch_lines=args.sbatch_line)
    if args.emit_sbatch is not None:
        from contactnet.engines.executors.sbatch_script import SbatchScriptExecutor
        return SbatchScriptExecutor(args.emit_sbatch, cluster, np=np, job_name=f"contactnet-{args.command}")
    from contactnet.engines.executors.slurm import SlurmExecutor
    return SlurmExecutor(cluster, np=np, detach=args.detach, progress=progress, job_name=f"contactnet-{args.command}")
