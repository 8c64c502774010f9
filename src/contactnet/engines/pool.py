"""Many runs side by side in worker processes, stopped as one: the pool of `contactnet study`
and `contactnet paper --jobs N`.

Each call runs in a process of its own, which sends its result back through a pipe of its own
and ends: no lock or queue is shared between workers, so killing one can never leave another
waiting for ever (a ProcessPoolExecutor's workers share the locks of its queues, and one
killed while it holds one stalls the others).

On Ctrl-C, SIGTERM or SIGHUP to the command (or an error of a call) no further call starts,
and every worker still running one is sent the same signal (SIGTERM after an error), which its
run's life cycle turns into Interrupted: it kills the engine's process tree and records
run.json "interrupted" by that signal. A worker that has not stopped after STOP_GRACE seconds
is killed, with every process below it. The interruption then leaves as one Interrupted that
names the calls that finished, were interrupted, or never started.

A terminal sends Ctrl-C and a hang-up to its whole foreground process group, so a worker may
get the signal twice (from the terminal and from the pool): its handler ignores the second.
The engines run in sessions of their own and get nothing from the terminal.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import time
import traceback
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any, Callable, Sequence

from contactnet.engines.interrupt import (HANDLED_SIGNALS, Interrupted, check_interrupt, signals_ignored,
                                         signals_interrupt)
from contactnet.engines.process import descendants
from contactnet.errors import ContactnetError, SetupError

# seconds the workers get to stop: killing an engine's tree takes milliseconds and writing
# run.json less, and the mini DEM sees the signal between two of its short numba calls; a
# worker still running after that is killed with its tree (run.json then reads as interrupted)
STOP_GRACE = 10.0
# how to resume a study or reproduction that was interrupted
RESUME = ("run the same command again: the finished points are reused (by their fingerprint) "
          "and only the others are run")
# what to do about a worker that died without a result (study and paper: their --jobs)
DIED_FIX = "run the same command again; if the machine ran out of memory (the OOM killer), give fewer --jobs"
# how often the pool looks at its workers while it is stopping them (s)
_POLL = 0.05
# the longest the pool's process sleeps between two looks at its workers (s): a signal that
# the kernel delivers to another thread of it (the main thread blocks them while it forks a
# worker) does not interrupt the main thread's wait, which sees it only once awake
_WAKE = 0.5
# the signal is sent again to a worker still running after this many seconds: an exception raised
# by a signal handler while C code calls back into Python (numba compiling, a __del__) is
# "ignored" by Python, so one signal may not stop the run (the worker's handler itself lets
# CLEANUP_GRACE pass before it raises again)
_RESEND = 1.0


class RemoteTraceback(Exception):
    """The traceback of an error in a worker, as text: the cause of the error raised here."""

    def __str__(self) -> str:
        return str(self.args[0])


def _quiet_about_interruptions(hook: Callable[[Any], None]) -> Callable[[Any], None]:
    """An unraisablehook that says nothing of an Interrupted swallowed by a C callback (the pool
    signals the worker again, see _RESEND) and passes everything else to `hook`."""
    def quiet(unraisable: Any) -> None:
        if not isinstance(unraisable.exc_value, Interrupted):
            hook(unraisable)
    return quiet


def _worker(conn: Connection, fn: Callable[..., Any], args: tuple) -> None:
    """In the worker: fn(*args), its result or its error sent back through conn."""
    # a forked worker inherits the command's handlers, and the signals blocked while it was
    # forked: outside the call a signal ends it quietly (one ignored on purpose, nohup's,
    # stays ignored); within it, the run's life cycle turns it into Interrupted
    for signum in HANDLED_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, signal.SIG_DFL)
    sys.unraisablehook = _quiet_about_interruptions(sys.unraisablehook)
    try:
        with signals_interrupt():
            signal.pthread_sigmask(signal.SIG_UNBLOCK, HANDLED_SIGNALS)
            message: tuple = ("ok", fn(*args))
    except BaseException as exc:       # noqa: BLE001 - every error goes back to the pool's process
        message = ("error", exc, traceback.format_exc())
    try:
        conn.send(message)
    except Exception as exc:           # noqa: BLE001 - an unpicklable result or error
        conn.send(("error", RuntimeError(f"cannot send the result back: {exc}"), traceback.format_exc()))
    conn.close()


def _identity(pid: int) -> tuple[int, str] | None:
    """(pid, start time) of a live process, None once it is gone: a pid alone may have been
    reused by an unrelated process by the time the pool kills what it saw."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()
    return None if fields[0] == "Z" else (pid, fields[19])       # state, starttime (field 22)


def _tree(pid: int) -> set[tuple[int, str]]:
    """The identities of pid and of every live process below it."""
    return {ident for p in [pid, *descendants(pid)] if (ident := _identity(p)) is not None}


def _kill(seen: set[tuple[int, str]]) -> None:
    """SIGKILL every process of `seen` that is still the one that was seen."""
    for pid, started in seen:
        if _identity(pid) == (pid, started):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, signal.SIGKILL)


class _Worker:
    """One call running in a process of its own."""

    def __init__(self, index: int, fn: Callable[..., Any], args: tuple):
        self.index = index
        context = multiprocessing.get_context()
        self.conn, child_end = context.Pipe(duplex=False)
        self.process = context.Process(target=_worker, args=(child_end, fn, args), daemon=True)
        # blocked while forking, so that a signal cannot reach the worker before it has reset
        # the handlers it inherits (it unblocks them itself); pending ones arrive here after
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
        try:
            self.process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        child_end.close()           # so that a worker that dies shows as the end of its pipe
        self.tree: set[tuple[int, str]] = set()
        self.signalled_at: float | None = None

    def receive(self) -> tuple:
        """The worker's message, ("died", exit status) when it ended without one."""
        try:
            message = self.conn.recv()
        except (EOFError, OSError):
            self.process.join()
            return ("died", self.process.exitcode)
        self.process.join()
        return message

    def signal(self, signum: int) -> None:
        """Send signum, after noting the worker's tree: once the worker is gone, an engine it
        left hangs below init and can no longer be told from any other process."""
        self.tree |= _tree(self.process.pid)
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.process.pid, signum)
        self.signalled_at = time.monotonic()

    def kill(self) -> None:
        """Kill the worker and every process seen below it (now or when it was signalled)."""
        pid = self.process.pid
        if self.process.exitcode is None:
            # still running (or a zombie not yet reaped, whose pid nobody else can take)
            _kill(self.tree | _tree(pid))
        else:
            # reaped: its pid may belong to another process by now; only what was seen counts
            _kill({ident for ident in self.tree if ident[0] != pid})
        self.process.join()
        self.conn.close()


def run_calls(fn: Callable[..., Any], calls: Sequence[tuple], labels: Sequence[str], jobs: int, *,
              what: str, where: str, fix: str, on_result: Callable[[int, Any], None] | None = None,
              in_process: bool = False, died_fix: str = DIED_FIX) -> list[Any]:
    """fn(*args) for every args of `calls`, `jobs` at once in worker processes (one after
    another in this process with in_process), and their results in the order of `calls`.
    on_result(index, result) is called here once as each one finishes.

    fn and its results must be picklable, and fn must stop on Interrupted (the run life cycle
    does). An interruption raises Interrupted whose message says `what` was stopped, which
    calls (by `labels`) finished, were interrupted or never started, `where`, and the `fix`
    (how to resume). Any other error of a call stops the others the same way and goes on; a
    worker that died without a result (the OOM killer) is a SetupError whose fix is `died_fix`.
    """
    results: dict[int, Any] = {}
    started: set[int] = set()

    def finished(index: int, value: Any) -> None:
        results[index] = value
        if on_result is not None:
            on_result(index, value)

    try:
        if in_process:
            for i, args in enumerate(calls):
                check_interrupt()       # one swallowed during the last call must not start the next
                started.add(i)
                finished(i, fn(*args))
        else:
            _run_in_workers(fn, calls, labels, jobs, finished, started, died_fix)
    except KeyboardInterrupt as exc:
        raise _summary(_signal_of(exc), labels, results, started, what, where, fix) from None
    return [results[i] for i in range(len(calls))]


def _run_in_workers(fn: Callable[..., Any], calls: Sequence[tuple], labels: Sequence[str], jobs: int,
                    finished: Callable[[int, Any], None], started: set[int], died_fix: str = DIED_FIX) -> None:
    queued = list(range(len(calls)))
    running: dict[Connection, _Worker] = {}
    try:
        while queued or running:
            while queued and len(running) < max(1, jobs):
                worker = _Worker(queued[0], fn, calls[queued[0]])
                started.add(queued.pop(0))
                running[worker.conn] = worker
            for conn in wait(list(running), timeout=_WAKE):
                worker = running.pop(conn)
                _take(worker.receive(), worker.index, labels, finished, died_fix)
            # a signal whose Interrupted the handler raised inside a finaliser (a __del__, a
            # weakref callback running at that moment) was swallowed as "unraisable": raise it
            # here, else the calls would run to their end with the user's Ctrl-C lost
            check_interrupt()
    except BaseException as exc:
        with signals_ignored():
            _stop(running, _signal_of(exc), finished)
        raise


def _take(message: tuple, index: int, labels: Sequence[str], finished: Callable[[int, Any], None],
          died_fix: str = DIED_FIX) -> None:
    """Hand a worker's result to `finished`, or raise its error here."""
    kind, value = message[0], message[1]
    if kind == "ok":
        finished(index, value)
        return
    if kind == "died":
        how = f"by signal {-value}" if value is not None and value < 0 else f"with exit status {value}"
        raise SetupError(f"the worker process of {labels[index]} ended {how} without a result", labels[index],
                         died_fix)
    if not isinstance(value, (ContactnetError, KeyboardInterrupt)):
        value.__cause__ = RemoteTraceback(message[2])     # a bug: keep where it happened
    raise value


def _stop(running: dict[Connection, _Worker], signum: int, finished: Callable[[int, Any], None]) -> None:
    """Send signum to every running worker (again every _RESEND s), take the results of those
    that still finish, wait up to STOP_GRACE for the others to record their runs, then kill
    what is left of them and of their trees."""
    deadline = time.monotonic() + STOP_GRACE
    ended: list[_Worker] = []
    while running and time.monotonic() < deadline:
        for worker in running.values():
            if worker.signalled_at is None or time.monotonic() - worker.signalled_at >= _RESEND:
                worker.signal(signum)
        for conn in wait(list(running), timeout=_POLL):
            worker = running.pop(conn)
            ended.append(worker)
            message = worker.receive()
            if message[0] == "ok":          # it finished while the others were being stopped
                finished(worker.index, message[1])
    for worker in [*running.values(), *ended]:
        # what an ended worker left of its engine, and a worker still running with its tree
        worker.kill()


def _signal_of(exc: BaseException) -> int:
    """The signal that stops the workers: the command's own, SIGTERM after an error."""
    if isinstance(exc, Interrupted):
        return exc.signum
    return signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM


def _summary(signum: int, labels: Sequence[str], results: dict[int, Any], started: set[int], what: str,
             where: str, fix: str) -> Interrupted:
    done = [labels[i] for i in range(len(labels)) if i in results]
    stopped = [labels[i] for i in range(len(labels)) if i in started and i not in results]
    never = [labels[i] for i in range(len(labels)) if i not in started and i not in results]
    details = tuple(f"  {name + ':':<13}{', '.join(items)}{note}" for name, items, note in (
        ("finished", done, ""), ("interrupted", stopped, " (not kept: the next run redoes them)"),
        ("not started", never, "")) if items)
    counts = f"{len(done)} finished, {len(stopped)} interrupted, {len(never)} not started"
    return Interrupted(signum, where=where, what=f"{what} stopped ({counts})", details=details, fix=fix)
