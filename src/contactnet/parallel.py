"""Chunks of compiled work on both cores, with signals kept on the main thread and a prompt stop.

numba's own `parallel=True` threads outlive the call and may take a SIGTERM meant for the main
thread (engines.interrupt relies on the main thread getting it). Here each call starts plain
Python threads, joined before it returns, that run `nogil` kernels on chunks taken from one
counter, while the main thread waits. The threads start with SIGINT, SIGTERM and SIGHUP blocked,
so the kernel delivers those to the main thread, whose wait they interrupt; Python runs the
handler there, and its exception sets the shared stop flag: the threads take no further chunk
(a chunk is milliseconds of work) and are joined before the exception goes on, so no thread
keeps computing after the command was stopped.
Taking chunks from a counter also keeps both cores busy when another job slows one of them.
"""

from __future__ import annotations

import itertools
import os
import signal
import threading
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

# the signals engines.interrupt turns into Interrupted (not imported: this module sits below it)
_MAIN_THREAD_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def thread_count() -> int:
    """The cores this process may run on (its affinity mask, as taskset or Slurm set it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                      # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def run_chunks(work: Callable[[int], T], chunks: int, threads: int | None = None) -> list[T]:
    """[work(0), ..., work(chunks - 1)] in chunk order, on up to `threads` threads (default:
    thread_count()) that take the chunks from one counter. `work` should spend its time in
    nogil kernels, and a chunk should be milliseconds of work: after a signal, the threads end
    the chunk they are in. The calling thread only waits (a numba call in the main thread can
    turn a signal's exception into a SystemError), so the signal's exception is raised there
    cleanly, from the wait."""
    threads = thread_count() if threads is None else max(1, int(threads))
    results: list = [None] * chunks
    counter = itertools.count()                 # next() on it is atomic: each chunk is taken once
    stop = [False]                              # set when a thread failed or a signal came
    errors: list[BaseException] = []

    def take_chunks(done: threading.Event) -> None:
        try:
            while not stop[0] and (k := next(counter)) < chunks:
                results[k] = work(k)
        except BaseException as exc:            # handed to the calling thread, which raises it
            errors.append(exc)
            stop[0] = True
        finally:
            done.set()

    helpers: list[threading.Thread] = []
    finished: list[threading.Event] = []
    try:
        # threads inherit the mask of the thread that starts them: block the signals around the
        # start (a signal that came meanwhile is handled when the mask is restored: inside this try)
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _MAIN_THREAD_SIGNALS)
        try:
            for i in range(max(1, min(threads, chunks))):
                done = threading.Event()
                thread = threading.Thread(target=take_chunks, args=(done,), name=f"contactnet-chunk-{i}",
                                          daemon=True)
                thread.start()                  # listed once started: a thread that failed to start sets no event
                helpers.append(thread)
                finished.append(done)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        for done in finished:
            done.wait()                         # a signal interrupts the wait: its handler raises here
    except BaseException:
        stop[0] = True
        # Event.wait, not Thread.join: a join cut short by an exception marks a running thread
        # as stopped (CPython 3.11, bpo-45274), and a second join then returns at once
        for done in finished:
            done.wait()
        raise
    finally:
        for thread in helpers:                  # past done.set(): these return at once
            thread.join()
    if errors:
        raise errors[0]
    return results
