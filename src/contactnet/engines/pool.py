"""Many runs side by side in worker processes, stopped as one: the pool of `contactnet study`
and `contactnet paper --jobs N`.

On Ctrl-C, SIGTERM or SIGHUP to the command (or an error of a worker) no queued call starts,
and every worker still running one is sent the same signal (SIGTERM after an error), which its
run's life cycle turns into Interrupted: it kills the engine's process tree and records
run.json "interrupted" by that signal. A worker that has not stopped after STOP_GRACE seconds
is killed, with every process below it. The interruption then leaves as one Interrupted that
names the calls that finished, were interrupted, or never started.

A terminal sends Ctrl-C and a hang-up to its whole foreground process group, so a worker may
get the signal twice (from the terminal and from the pool): its handler ignores the second.
Between two calls a worker has no handler, and the signal simply ends it. The engines run in
sessions of their own and get nothing from the terminal.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Callable, Sequence

from contactnet.engines.interrupt import HANDLED_SIGNALS, Interrupted, signals_ignored, signals_interrupt
from contactnet.engines.process import descendants

# seconds the workers get to stop: killing an engine's tree takes milliseconds and writing
# run.json less, and the mini DEM sees the signal between two of its short numba calls; a
# worker still running after that is killed with its tree (run.json then reads as interrupted)
STOP_GRACE = 10.0
# how to resume a study or reproduction that was interrupted
RESUME = ("run the same command again: the finished points are reused (by their fingerprint) "
          "and only the others are run")
# how often the pool looks for workers that started a call while it is stopping them (s)
_POLL = 0.05
# the signal is sent again to a worker still running after this many seconds: an exception raised
# by a signal handler while C code calls back into Python (numba compiling, a __del__) is
# "ignored" by Python, so one signal may not stop the run (the worker's handler itself lets
# CLEANUP_GRACE pass before it raises again)
_RESEND = 1.0


class _NotStarted:
    """What a worker returns for a call it was handed after the pool began to stop."""


_worker: dict[str, Any] = {}


def _init_worker(started: Any, stop: Any) -> None:
    # a forked worker inherits the command's handlers; between calls a signal must end it
    # quietly, not raise in its queue reader (a signal ignored on purpose, nohup's, stays so)
    for signum in HANDLED_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, signal.SIG_DFL)
    sys.unraisablehook = _quiet_about_interruptions(sys.unraisablehook)
    _worker.update(started=started, stop=stop)


def _quiet_about_interruptions(hook: Callable[[Any], None]) -> Callable[[Any], None]:
    """An unraisablehook that says nothing of an Interrupted swallowed by a C callback (the pool
    signals the worker again, see _RESEND) and passes everything else to `hook`."""
    def quiet(unraisable: Any) -> None:
        if not isinstance(unraisable.exc_value, Interrupted):
            hook(unraisable)
    return quiet


def _call(index: int, fn: Callable[..., Any], args: tuple) -> Any:
    """In a worker: call fn(*args) unless the pool is stopping, after telling the pool that
    call `index` runs in this process (so that it can be stopped)."""
    if _worker["stop"].is_set():
        return _NotStarted()
    _worker["started"].put((index, os.getpid()))
    # a signal outside a run (in the analysis) also ends the call as Interrupted
    with signals_interrupt():
        return fn(*args)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _kill(pids: Sequence[int]) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGKILL)


class _Pool:
    """A ProcessPoolExecutor whose calls report where they run, and which can stop them."""

    def __init__(self, jobs: int):
        context = multiprocessing.get_context()
        self.started_queue, self.stop_event = context.SimpleQueue(), context.Event()
        self.executor = ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker,
                                            initargs=(self.started_queue, self.stop_event))
        self.futures: dict[Future, int] = {}
        self.started: dict[int, int] = {}          # call index -> pid of its worker

    def submit(self, fn: Callable[..., Any], calls: Sequence[tuple]) -> None:
        for i, args in enumerate(calls):
            self.futures[self.executor.submit(_call, i, fn, args)] = i

    def _learn_started(self) -> None:
        while not self.started_queue.empty():
            index, pid = self.started_queue.get()
            self.started[index] = pid

    def _running_pids(self) -> set[int]:
        done = {i for f, i in self.futures.items() if f.done()}
        return {pid for i, pid in self.started.items() if i not in done}

    def stop(self, signum: int) -> None:
        """Start no further call, send signum to the workers running one, wait up to
        STOP_GRACE for them to record their runs, then kill what is left of them and of their
        trees."""
        self.stop_event.set()
        for future in self.futures:
            future.cancel()
        trees: dict[int, set[int]] = {}            # signalled worker -> processes seen below it
        signalled: dict[int, float] = {}           # worker -> when it was last sent signum
        deadline = time.monotonic() + STOP_GRACE
        while True:
            self._learn_started()
            for pid in self._running_pids():
                # the tree is read before the signal and kept: once a worker is gone, an engine
                # it left hangs below init and can no longer be told from any other process
                trees.setdefault(pid, set()).update(descendants(pid))
                if time.monotonic() - signalled.get(pid, -_RESEND) >= _RESEND:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signum)
                    signalled[pid] = time.monotonic()
            pending = [f for f in self.futures if not f.done()]
            if not pending or time.monotonic() > deadline:
                break
            wait(pending, timeout=_POLL, return_when=FIRST_COMPLETED)
        for pid, tree in trees.items():
            if _alive(pid):
                _kill(sorted(tree | set(descendants(pid))) + [pid])

    def shutdown(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)


def _outcome(future: Future) -> tuple[bool, Any]:
    """(True, result) of a call that finished; (False, None) otherwise."""
    if not future.done() or future.cancelled() or future.exception() is not None:
        return False, None
    value = future.result()
    return (False, None) if isinstance(value, _NotStarted) else (True, value)


def run_calls(fn: Callable[..., Any], calls: Sequence[tuple], labels: Sequence[str], jobs: int, *,
              what: str, where: str, fix: str, on_result: Callable[[int, Any], None] | None = None,
              in_process: bool = False) -> list[Any]:
    """fn(*args) for every args of `calls`, `jobs` at once in worker processes (one after
    another in this process with in_process), and their results in the order of `calls`.
    on_result(index, result) is called here once as each one finishes.

    fn must be picklable and stop on Interrupted (the run life cycle does). An interruption
    raises Interrupted whose message says `what` was stopped, which calls (by `labels`)
    finished, were interrupted or never started, `where`, and the `fix` (how to resume).
    Any other error of a call stops the others the same way and goes on unchanged.
    """
    results: dict[int, Any] = {}
    started: set[int] = set()

    def finished(index: int, value: Any) -> None:
        if index in results:
            return
        results[index] = value
        if on_result is not None:
            on_result(index, value)

    try:
        if in_process:
            for i, args in enumerate(calls):
                started.add(i)
                finished(i, fn(*args))
        else:
            _run_pooled(fn, calls, jobs, finished, started)
    except KeyboardInterrupt as exc:
        raise _summary(_signal_of(exc), labels, results, started, what, where, fix) from None
    return [results[i] for i in range(len(calls))]


def _run_pooled(fn: Callable[..., Any], calls: Sequence[tuple], jobs: int,
                finished: Callable[[int, Any], None], started: set[int]) -> None:
    pool = _Pool(jobs)
    try:
        pool.submit(fn, calls)
        pending = set(pool.futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                value = future.result()         # a call's error or Interrupted goes on from here
                if not isinstance(value, _NotStarted):
                    finished(pool.futures[future], value)
    except BaseException as exc:
        with signals_ignored():
            pool.stop(_signal_of(exc))
            # calls that finished while the others were being stopped count as finished
            for future, i in pool.futures.items():
                ok, value = _outcome(future)
                if ok:
                    finished(i, value)
            started.update(pool.started)
            pool.shutdown()
        raise
    pool.shutdown()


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
