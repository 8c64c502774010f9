"""The executor protocol: how a study, a reproduction or one run has its independent calls
(one per point) computed, here in worker processes or elsewhere as a Slurm job array.

A caller hands an executor `Calls`: a picklable function, one argument tuple per point, the
points' names (labels, for messages) and keys (the points' fingerprints: a later invocation
with the same key is the same point). The executor returns the results in the order of the
calls and calls `on_result` as each one arrives. Which points still need computing is not the
executor's business: the caller's run folders and fingerprints decide that before it asks.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Protocol, Sequence

from contactnet.engines.interrupt import Interrupted, signals_interrupt
from contactnet.errors import ContactnetError


@dataclass(frozen=True)
class Calls:
    """fn(*args) for every args of `args`, with one label (a point's name) and one key (its
    fingerprint, unique within the calls) each. `what`, `where` and `fix` word the message of
    an interruption: what was stopped, the folder, how to resume. `state_dir` is the folder
    (under the command's output, so on the shared file system) where an executor keeps what it
    must find again in a later invocation (Slurm job ids, logs)."""

    fn: Callable[..., Any]
    args: Sequence[tuple]
    labels: Sequence[str]
    keys: Sequence[str]
    what: str
    where: str
    fix: str
    state_dir: Path

    def __post_init__(self) -> None:
        if not len(self.args) == len(self.labels) == len(self.keys):
            raise ValueError("Calls needs one label and one key per argument tuple")
        if len(set(self.keys)) != len(self.keys):
            raise ValueError("the keys of Calls must be unique")


class Executor(Protocol):
    """Computes Calls and returns their results in order."""

    name: str

    def run(self, calls: Calls, *, jobs: int = 1, in_process: bool = False,
            on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        """Every call's result, in the order of calls.args; on_result(index, result) as each
        arrives. `jobs` and `in_process` are the caller's wishes for a local pool (others ignore them)."""
        ...


class Detached(Exception):
    """The calls were handed to a scheduler (or written as a script) and the command returns
    without their results: `message` says what was submitted and how to collect it. Not an
    error: the CLI prints the message and exits 0."""

    def __init__(self, message: str):
        self.message = message
        super().__init__(message)


class Incomplete(ContactnetError):
    """Some calls ended on the cluster without a result (killed, pre-empted, timed out): each
    is named in `what` with its scheduler state and log. The next invocation retries them."""


# the signal Slurm sends a task some time before its time limit (submitit asks for it with
# --signal=USR2@90), and on pre-emption where the site configures it so
WARNING_SIGNAL = signal.SIGUSR2


@contextlib.contextmanager
def _warning_interrupts() -> Iterator[None]:
    """Within the block, WARNING_SIGNAL raises Interrupted like SIGTERM: the run records itself
    as interrupted (retried by the next invocation) and stops its engine, instead of being cut
    off at the limit. It replaces submitit's handler, which requeues only checkpointable calls."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted(signum)

    previous = signal.signal(WARNING_SIGNAL, handler)
    try:
        yield
    finally:
        signal.signal(WARNING_SIGNAL, previous)


def remote_call(fn: Callable[..., Any], args: tuple) -> tuple:
    """fn(*args) where a scheduler runs it, as the message the local pool's workers send:
    ("ok", result) or ("error", exception, traceback text). Signals become Interrupted inside,
    so a task that Slurm stops (scancel, a time limit, its warning before one) records its run
    as interrupted."""
    try:
        with signals_interrupt(), _warning_interrupts():
            return ("ok", fn(*args))
    except BaseException as exc:       # noqa: BLE001 - every error goes back to the command
        return ("error", exc, traceback.format_exc())
