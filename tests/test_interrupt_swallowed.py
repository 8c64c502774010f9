"""A signal that arrives while Python runs inside a ctypes callback (numba compiles through one)
cannot raise there: Python prints "Exception ignored" and goes on. The fresh CI clone met it: a
SIGTERM during the mini DEM's first, compiling step was lost and the run went on to max_time.
check_interrupt() raises it at the next check of the time loop."""

from __future__ import annotations

import ctypes
import os
import signal

import pytest

from contactnet.engines.interrupt import Interrupted, check_interrupt, signals_interrupt


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_signal_swallowed_by_a_ctypes_callback_is_raised_by_check_interrupt():
    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signal.SIGTERM)     # the handler raises here, and ctypes swallows it

    with signals_interrupt():
        callback()               # returns normally: the Interrupted raised inside was swallowed
        with pytest.raises(Interrupted) as info:
            check_interrupt()
        assert info.value.signum == signal.SIGTERM
    check_interrupt()        # raised once: nothing is pending any more


def test_a_delivered_signal_leaves_nothing_pending():
    with pytest.raises(Interrupted):
        with signals_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            signal.pause() if hasattr(signal, "pause") else None
    check_interrupt()        # the exception reached its handler: no second raise
