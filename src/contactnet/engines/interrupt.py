"""Signals that end a run: Ctrl-C (SIGINT), SIGTERM and SIGHUP all become one exception,
`Interrupted`, so that every exit path records the run as interrupted and stops its engine.

`Interrupted` is a KeyboardInterrupt, so code that stops on Ctrl-C (a study's loop, a worker
pool) stops on SIGTERM and SIGHUP in the same way instead of treating them as a failed point.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from typing import Iterator

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# seconds after an interruption in which further signals are ignored: the run is being stopped
# and recorded (killing the engine's tree takes milliseconds, writing run.json less)
CLEANUP_GRACE = 3.0


def signal_name(signum: int) -> str:
    """'SIGTERM' for 15; 'signal N' for a number Python does not name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


# how to go on after one run was interrupted
RUN_AGAIN = "run the command again (with --force to replace the interrupted run)"


class Interrupted(KeyboardInterrupt):
    """The process was asked to stop by a signal (`signum`); `where` is the run folder whose
    run was stopped, once known. A command that ran many runs adds `what` it stopped (one
    line), `details` (lines: which runs finished, which were stopped) and its own `fix`."""

    def __init__(self, signum: int = signal.SIGINT, where: str | None = None, what: str = "",
                 details: tuple[str, ...] = (), fix: str = RUN_AGAIN):
        self.signum = signum
        self.where = where
        self.what = what
        self.details = tuple(details)
        self.fix = fix
        super().__init__(self.describe())

    def __reduce__(self):
        # a worker process sends it back to the pool's process by pickle: keep every field
        return (type(self), (self.signum, self.where, self.what, self.details, self.fix))

    def describe(self) -> str:
        label = "Ctrl-C (SIGINT)" if self.signum == signal.SIGINT else signal_name(self.signum)
        return f"interrupted by {label}"

    def report(self) -> str:
        """The message for the user: what was interrupted, where, and how to go on."""
        lines = [self.describe() + (f": {self.what}" if self.what else ""), *self.details]
        if self.where:
            lines.append(f"  where: {self.where}" + ("" if self.details else " (run.json says interrupted)"))
        lines.append(f"  fix:   {self.fix}")
        return "\n".join(lines)


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise Interrupted in the main thread.
    Signals within CLEANUP_GRACE seconds of the last one raised are ignored: they arrive while
    the run is being stopped and recorded, and must not cut that short (the engine's process
    tree would be left running); a later one raises again. Outside the main thread (where
    Python cannot install handlers) the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    last: float | None = None

    def handler(signum, frame):
        nonlocal last
        now = time.monotonic()
        if last is not None and now - last < CLEANUP_GRACE:
            return
        last = now
        raise Interrupted(signum)

    # a signal ignored on purpose (nohup's SIGHUP) stays ignored
    previous = {s: signal.signal(s, handler) for s in HANDLED_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def signals_ignored() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP are ignored (in the main thread): a command
    that is stopping its workers and recording their runs must not be cut short by a second
    Ctrl-C. The previous handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in HANDLED_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
