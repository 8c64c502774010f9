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
import queue
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import TypeVar

T = TypeVar("T")

# the signals engines.interrupt turns into Interrupted (not imported: this module sits below it)
_MAIN_THREAD_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# how often a read-ahead helper waiting to hand over an item looks whether the consumer stopped [s]
_HAND_OVER_POLL = 0.05


def thread_count() -> int:
    """The cores this process may run on (its affinity mask, as taskset or Slurm set it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                      # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def balanced_groups(seconds: Sequence[float], groups: int, setup: float = 0.0,
                    needs_setup: Sequence[bool] | None = None) -> list[list[int]]:
    """The indices of tasks taking `seconds` each, split into at most `groups` non-empty groups
    of about equal time: longest first, each to the group that would end soonest with it
    (Graham's LPT rule; without setup, within 4/3 of the best split). A group pays `setup` once
    if it holds a task of `needs_setup` (an import that each process does once). Within a group
    the tasks keep their order."""
    needs = list(needs_setup) if needs_setup is not None else [False] * len(seconds)
    count = max(1, min(int(groups), len(seconds)))
    members: list[list[int]] = [[] for _ in range(count)]
    load = [0.0] * count
    has_setup = [False] * count
    for k in sorted(range(len(seconds)), key=lambda k: -seconds[k]):
        def end(g: int) -> float:
            return load[g] + seconds[k] + (setup if needs[k] and not has_setup[g] else 0.0)
        g = min(range(count), key=end)
        load[g] = end(g)
        has_setup[g] = has_setup[g] or needs[k]
        members[g].append(k)
    return [sorted(group) for group in members if group]


_helper = threading.local()     # in a run_chunks thread: .stop, that call's stop flag


def stopping() -> bool:
    """In a thread of run_chunks: has its call been stopped (a signal, or another chunk failed)?
    A chunk of more than milliseconds polls it between its parts and returns early, so that a
    Ctrl-C is not kept waiting for the chunk; its result is never used."""
    stop = getattr(_helper, "stop", None)
    return bool(stop and stop[0])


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
        _helper.stop = stop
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


_END = object()


def read_ahead(items: Iterator[T], depth: int = 1) -> Iterator[T]:
    """The items of `items`, in order, produced on a helper thread up to `depth` ahead of the
    consumer: a reader's scan of the next frame (file reads, newline counts) runs while the
    current one is parsed. An exception of `items` is raised here, after the items before it.
    The helper blocks the stop signals (they stay with the main thread, whose wait for the next
    item they interrupt); when the consumer stops, so does the helper, after its current item."""
    ready: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = threading.Event()

    def hand_over(entry) -> bool:
        while not stop.is_set():
            try:
                ready.put(entry, timeout=_HAND_OVER_POLL)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for item in items:
                if not hand_over((item, None)):
                    return
            hand_over((_END, None))
        except BaseException as exc:            # raised in the consumer, in its place
            hand_over((_END, exc))
        finally:
            close = getattr(items, "close", None)
            if close is not None:
                close()                         # its files, in the thread that used them
            done.set()

    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _MAIN_THREAD_SIGNALS)
    try:
        helper = threading.Thread(target=produce, name="contactnet-read-ahead", daemon=True)
        helper.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
    try:
        while True:
            item, exc = ready.get()             # a signal interrupts the wait: its handler raises here
            if exc is not None:
                raise exc
            if item is _END:
                return
            yield item
    finally:
        stop.set()
        done.wait()                             # not Thread.join (see run_chunks)
