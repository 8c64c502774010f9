"""The Slurm executor: the calls as one Slurm job array, submitted through submitit.

Each array task runs one call (one point, in its own run folder on the shared file system)
and leaves its result in submitit's folder under `Calls.state_dir`. The submitted tasks are
recorded in jobs.json there, by the points' keys, so that a later invocation of the same
command (after --detach, Ctrl-C, or a task that was killed):
  - collects a task that finished meanwhile, once (its record is then dropped),
  - waits for a task still queued or running instead of submitting it again,
  - reports a task that ended without a result (CANCELLED, TIMEOUT, PREEMPTED, NODE_FAIL, ...)
    by its point's name, Slurm state and log, and submits it again.
Points that finished earlier never reach the executor: the caller's fingerprints reuse them.
"""

from __future__ import annotations

import shlex
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from contactnet.engines.executors.base import WARNING_SIGNAL, Calls, Detached, Incomplete, remote_call
from contactnet.engines.executors.cluster_config import ClusterOptions
from contactnet.engines.executors.job_record import JobRecord, Submitted
from contactnet.engines.executors.slurm_queue import ACTIVE, QUEUED, RUNNING, require_slurm, task_states
from contactnet.engines.interrupt import Interrupted, signals_deferred
from contactnet.engines.pool import RemoteTraceback
from contactnet.errors import ContactnetError, SetupError

# how often the command looks at its tasks while it waits (s): a result file costs a stat, the
# states one squeue call, cheap for slurmctld at this rate
POLL_S = 1.0
# a task Slurm calls COMPLETED may show its result file a little later on a network file system
RESULT_GRACE_S = 30.0
# seconds before its time limit at which a task is warned (submitit's default delay)
WARNING_BEFORE_LIMIT_S = 90
LOGS = "logs"
CLUSTER_EXTRA = "install submitit: pip install 'contactnet[cluster]' (or pip install 'submitit>=1.5')"


def _submitit():
    """submitit, imported only when Slurm is used (it is the optional 'cluster' extra)."""
    try:
        import submitit
    except ImportError:
        raise SetupError("--executor slurm needs the Python package submitit, which is not installed",
                         sys.executable, CLUSTER_EXTRA) from None
    return submitit


def sbatch_parameters(cluster: ClusterOptions, np: int) -> dict[str, Any]:
    """The `#SBATCH` options of every task, as submitit's additional parameters: what the
    cluster options ask plus `ntasks` = np, so that `srun -n np` inside a task finds its ranks."""
    # the warning before the time limit goes to the batch shell ("B:"), which is the call's
    # python (see SlurmExecutor._submit): it stops the run as an interruption, retried next time
    extra: dict[str, Any] = {"signal": f"B:{WARNING_SIGNAL.name.removeprefix('SIG')}@{WARNING_BEFORE_LIMIT_S}"}
    if cluster.mem:
        extra["mem"] = cluster.mem
    if np > 1:
        extra["ntasks"] = np
    for line in cluster.sbatch_lines:
        key, sep, value = line.lstrip("-").partition("=")
        extra[key] = value if sep else True
    return extra


@dataclass
class _Task:
    index: int
    submitted: Submitted
    first_seen_done: float | None = None


@dataclass
class SlurmExecutor:
    """One Slurm job array per invocation (tasks still pending from an earlier one are waited
    for, not resubmitted). `np` ranks per task; `detach` returns once submitted."""

    cluster: ClusterOptions = field(default_factory=ClusterOptions)
    np: int = 1
    detach: bool = False
    progress: bool = True
    job_name: str = "contactnet"
    poll_s: float = POLL_S
    name: str = "slurm"

    def run(self, calls: Calls, *, jobs: int = 1, in_process: bool = False,
            on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        require_slurm()
        record = JobRecord(Path(calls.state_dir))
        results: dict[int, Any] = {}
        failures: list[str] = []
        errors: list[BaseException] = []
        tasks, to_submit = self._reattach(calls, record, results, on_result)
        if to_submit:
            # a Ctrl-C while sbatch runs would leave an array on Slurm that jobs.json does not
            # know (the next invocation would submit it again): it is held back until recorded
            with signals_deferred() as deferred:
                submitted = self._submit(calls, to_submit, record)
            tasks.update((task.index, task) for task in submitted)
        else:
            deferred = None
        try:
            if deferred is not None:
                deferred.raise_pending()
            if self.detach and tasks:
                ids = sorted({t.submitted.array_id for t in tasks.values()})
                raise Detached(f"{calls.what}: {len(tasks)} point(s) on Slurm (job {', '.join(ids)}), "
                               f"{len(results)} collected now\n  where: {calls.state_dir}\n"
                               f"  next:  run the same command again (without --detach to wait) to collect them; "
                               f"squeue -j {','.join(ids)} shows them")
            self._wait(calls, tasks, record, results, failures, errors, on_result)
        except KeyboardInterrupt as exc:
            # from the submission's end to the last poll: the unfinished tasks keep running
            raise self._left_running(calls, tasks, exc) from None
        if len(calls.args) == 1 and errors:
            raise errors[0]
        if failures:
            raise Incomplete(f"{calls.what}: {len(failures)} of {len(calls.args)} point(s) did not finish on Slurm:\n  "
                             + "\n  ".join(failures), calls.where,
                             "run the same command again: the finished points are reused and only these are "
                             "submitted again (give a longer --time-limit if they timed out)")
        return [results[i] for i in range(len(calls.args))]

    # ------------------------------------------------------------------ submitting

    def _reattach(self, calls: Calls, record: JobRecord, results: dict[int, Any],
                  on_result: Callable[[int, Any], None] | None) -> tuple[dict[int, _Task], list[int]]:
        """The tasks of an earlier invocation: one that finished is collected (once), one still
        queued or running is waited for, one that ended without a result (killed, timed out,
        pre-empted) is reported by name, state and log and goes into the calls to submit."""
        known = {i: record.get(key) for i, key in enumerate(calls.keys)}
        states = task_states(s.task_id for s in known.values() if s is not None)
        tasks: dict[int, _Task] = {}
        to_submit: list[int] = []
        for i, submitted in known.items():
            if submitted is None:
                to_submit.append(i)
                continue
            if submitted.result_file.exists():
                problem, _ = self._take(calls, i, submitted, results, on_result)
            elif states.get(submitted.task_id) in ACTIVE:
                tasks[i] = _Task(i, submitted)
                continue
            else:
                problem = f"ended {states.get(submitted.task_id)} without a result; log {submitted.stderr}"
            record.drop(calls.keys[i])
            if problem:
                self._say(f"{calls.labels[i]}: Slurm task {submitted.task_id} of an earlier invocation {problem}; "
                          "submitting it again", always=True)
                to_submit.append(i)
        record.save()
        if tasks:
            self._say(f"{calls.what}: {len(tasks)} point(s) of an earlier invocation are still on Slurm: "
                      "waiting for them, not submitting them again")
        return tasks, to_submit

    def _submit(self, calls: Calls, indices: list[int], record: JobRecord) -> list[_Task]:
        submitit = _submitit()
        folder = Path(calls.state_dir).resolve() / LOGS / "%j"
        # exec: python replaces the batch shell, so that Slurm's warning signal, sent to the batch
        # shell (use_srun=False: no job step runs the call), reaches the call itself
        executor = submitit.SlurmExecutor(folder=folder, python="exec " + shlex.quote(sys.executable))
        params: dict[str, Any] = dict(job_name=self.job_name, time=self.cluster.time_limit_min,
                                      cpus_per_task=self.cluster.cpus_per_task, use_srun=False,
                                      additional_parameters=sbatch_parameters(self.cluster, self.np))
        if self.cluster.partition:
            params["partition"] = self.cluster.partition
        executor.update_parameters(**params)
        try:
            jobs = executor.map_array(remote_call, [calls.fn] * len(indices), [calls.args[i] for i in indices])
        except Exception as exc:       # noqa: BLE001 - sbatch refused: say what it said
            raise SetupError(f"sbatch refused the job array: {str(exc).strip()}", str(folder.parent),
                             "check --partition, --time-limit, --mem and the --sbatch-line options "
                             "(or the [cluster] table) against what the cluster allows (sinfo, scontrol show partition)"
                             ) from None
        tasks = []
        for i, job in zip(indices, jobs):
            submitted = Submitted(job_id=str(job.job_id), folder=str(folder), label=calls.labels[i],
                                  stdout=str(job.paths.stdout), stderr=str(job.paths.stderr),
                                  result=str(job.paths.result_pickle), submitted_at=time.time())
            record.put(calls.keys[i], submitted)
            tasks.append(_Task(i, submitted))
        record.save()
        array = tasks[0].submitted.array_id if tasks else "?"
        self._say(f"{calls.what}: submitted {len(tasks)} point(s) as Slurm job array {array} "
                  f"(logs in {folder.parent})", always=True)     # job ids matter even under --quiet
        return tasks

    # ------------------------------------------------------------------ waiting

    def _wait(self, calls: Calls, tasks: dict[int, _Task], record: JobRecord, results: dict[int, Any],
              failures: list[str], errors: list[BaseException], on_result: Callable[[int, Any], None] | None) -> None:
        from tqdm import tqdm

        bar = tqdm(total=len(calls.args), initial=len(results) + len(failures), unit="point", file=sys.stderr,
                   desc="slurm", disable=not self.progress or not tasks, dynamic_ncols=True)
        try:
            while tasks:
                done_before = len(results) + len(failures)
                states = self._collect(calls, tasks, record, results, failures, errors, on_result)
                bar.set_postfix_str(f"done {len(results)}, running "
                                    f"{sum(s in RUNNING for s in states.values())}, queued "
                                    f"{sum(s in QUEUED for s in states.values())}, failed {len(failures)}",
                                    refresh=False)
                bar.update(len(results) + len(failures) - done_before)
                if tasks:
                    time.sleep(self.poll_s)
        finally:
            bar.close()

    @staticmethod
    def _left_running(calls: Calls, tasks: dict[int, _Task], exc: KeyboardInterrupt) -> Interrupted:
        """The interruption of a wait, naming the tasks left on Slurm and how to collect them."""
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        if not tasks:
            return Interrupted(signum, where=str(calls.state_dir), what=f"{calls.what} stopped; nothing is on Slurm",
                               fix="run the same command again: finished points are reused")
        ids = sorted({t.submitted.array_id for t in tasks.values()})
        return Interrupted(signum, where=str(calls.state_dir),
                           what=f"waiting for {calls.what} stopped; its {len(tasks)} unfinished point(s) keep "
                                f"running on Slurm (job {', '.join(ids)})",
                           details=tuple(f"  on Slurm: {calls.labels[i]} (task {t.submitted.task_id})"
                                         for i, t in sorted(tasks.items())),
                           fix=f"run the same command again to collect them (finished points are reused, "
                               f"running ones are waited for); scancel {' '.join(ids)} stops them")

    def _collect(self, calls: Calls, tasks: dict[int, _Task], record: JobRecord, results: dict[int, Any],
                 failures: list[str], errors: list[BaseException],
                 on_result: Callable[[int, Any], None] | None) -> dict[str, str]:
        """Take the results of the tasks that left one, and give up on those Slurm says ended
        without one. Returns the states of the tasks still waited for."""
        waiting = {i: t for i, t in tasks.items() if not t.submitted.result_file.exists()}
        states = task_states(t.submitted.task_id for t in waiting.values()) if waiting else {}
        now = time.monotonic()
        for i, task in list(tasks.items()):
            submitted = task.submitted
            if submitted.result_file.exists():
                problem, error = self._take(calls, i, submitted, results, on_result)
                if error is not None:
                    errors.append(error)
            elif states.get(submitted.task_id) in ACTIVE:
                continue
            else:
                # ended without a result; a COMPLETED one may be waiting for the file system
                state = states.get(submitted.task_id)
                if state == "COMPLETED" and (task.first_seen_done is None or now - task.first_seen_done < RESULT_GRACE_S):
                    task.first_seen_done = task.first_seen_done or now
                    continue
                problem = f"Slurm state {state}, no result; log {submitted.stderr}"
            # collected or given up: a later invocation submits a failed point again
            del tasks[i]
            record.drop(calls.keys[i])
            if problem:
                failures.append(f"{calls.labels[i]}: {problem}")
                self._say(f"{calls.labels[i]}: FAILED on Slurm: {problem}", always=True)
        record.save()
        return {t.submitted.task_id: states.get(t.submitted.task_id, "") for t in tasks.values()}

    def _take(self, calls: Calls, i: int, submitted: Submitted, results: dict[int, Any],
              on_result: Callable[[int, Any], None] | None) -> tuple[str, BaseException | None]:
        """Read one task's result into `results` (and on_result): ('', None) when there is one,
        else what went wrong and the point's own error (None for a killed task)."""
        job = _submitit().SlurmJob(folder=submitted.folder, job_id=submitted.job_id, tasks=(0,))
        try:
            message = job.result()
        except Exception as exc:       # noqa: BLE001 - submitit's own wrapper failed on the node
            first = str(exc).strip().splitlines()
            return (f"the task failed before the point ran ({first[-1] if first else type(exc).__name__}); "
                    f"log {submitted.stderr}", None)
        if message[0] == "ok":
            results[i] = message[1]
            if on_result is not None:
                on_result(i, message[1])
            return "", None
        exc = message[1]
        if isinstance(exc, KeyboardInterrupt):
            # a task Slurm stopped (scancel, a time limit): the signal reached the run
            state = task_states([submitted.task_id]).get(submitted.task_id)
            why = (" (Slurm's warning before the time limit, or a pre-emption)"
                   if getattr(exc, "signum", None) == WARNING_SIGNAL else "")
            return f"{exc}{why} (Slurm state {state}); log {submitted.stderr}", None
        if not isinstance(exc, ContactnetError):
            exc.__cause__ = RemoteTraceback(message[2])      # a bug: keep where it happened
        what = exc.what if isinstance(exc, ContactnetError) else f"{type(exc).__name__}: {exc}"
        return f"{what}; log {submitted.stderr}", exc

    def _say(self, text: str, always: bool = False) -> None:
        if self.progress or always:
            sys.stderr.write(f"[slurm] {text}\n")
            sys.stderr.flush()
