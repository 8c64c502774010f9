"""Signals that end a run: Ctrl-C (SIGINT), SIGTERM and SIGHUP all become one exception,
`Interrupted`, so that every exit path records the run as interrupted and stops its engine.

`Interrupted` is a KeyboardInterrupt, so code that stops on Ctrl-C (a study's loop, a worker
pool) stops on SIGTERM and SIGHUP in the same way instead of treating them as a failed point.
"""

from __future__ import annotations

import contextlib
import signal
import sys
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


# The signal whose Interrupted was swallowed. Python cannot raise out of a ctypes callback (numba
# compiles through one), a __del__ or a weakref callback: a handler's exception raised while one
# runs is handed to sys.unraisablehook and the code goes on. The block's hook notes the signal
# here, and long loops (the mini DEM's steps, the pool's wait, an engine's output) call
# check_interrupt() to raise it after all. Only a swallowed exception is noted: one that reached
# an except clause (the run's own clean-up, a test's pytest.raises) must not be raised again.
_pending: int | None = None
# how many signals_interrupt blocks are open in the main thread (a run's inside a command's)
_depth = 0


def check_interrupt() -> None:
    """Raise Interrupted if a handled signal arrived whose exception was swallowed on the way
    (see _pending); a no-op otherwise. Cheap enough for every step of a time loop."""
    global _pending
    if _pending is not None:
        signum, _pending = _pending, None
        raise Interrupted(signum)


def _delivered() -> None:
    """The handler's exception reached Python code that handles it: nothing is pending."""
    global _pending
    _pending = None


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
    previous_hook = sys.unraisablehook

    def quiet_hook(unraisable):
        # an Interrupted swallowed in a ctypes callback or a finaliser is noted for check_interrupt()
        # to raise; its "Exception ignored" traceback would only alarm the user
        global _pending
        if isinstance(unraisable.exc_value, Interrupted):
            _pending = unraisable.exc_value.signum
        else:
            previous_hook(unraisable)

    global _depth
    sys.unraisablehook = quiet_hook
    if _depth == 0:
        _delivered()
    _depth += 1
    try:
        yield
    except KeyboardInterrupt:
        _delivered()
        raise
    finally:
        _depth -= 1
        # a signal still pending when the outermost block ends is not raised after it (nothing
        # outside asked for Interrupted): no later check_interrupt() may see a stale one; an
        # inner block (a run inside a command's) leaves it for the outer block's loop
        if _depth == 0:
            _delivered()
        sys.unraisablehook = previous_hook
        for s, h in previous.items():
            signal.signal(s, h)


class _Deferred:
    """The first signal that arrived within a signals_deferred() block, if any."""

    signum: int | None = None

    def raise_pending(self) -> None:
        """Raise Interrupted for the signal held back in the block; a no-op if none came."""
        if self.signum is not None:
            signum, self.signum = self.signum, None
            raise Interrupted(signum)


@contextlib.contextmanager
def signals_deferred() -> Iterator[_Deferred]:
    """Within the block, SIGINT, SIGTERM and SIGHUP are held back, not raised: a step that must
    finish once begun (submitting a job array and recording its ids: cut short, the array would
    run unrecorded and be submitted again) runs to its end. The first signal is kept on the
    yielded object; its raise_pending() raises it where the caller can report it. A second
    signal raises at once: the user insists (a hung sbatch must not hold the terminal). A
    signal ignored on purpose stays ignored; outside the main thread the block runs unchanged."""
    deferred = _Deferred()
    if threading.current_thread() is not threading.main_thread():
        yield deferred
        return

    def handler(signum, frame):
        if deferred.signum is not None:
            raise Interrupted(signum)
        deferred.signum = signum

    previous = {s: signal.signal(s, handler) for s in HANDLED_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield deferred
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
