"""A signal that arrives while Python runs inside a ctypes callback (numba compiles through one)
cannot raise there: Python reports it to sys.unraisablehook ("Exception ignored", a traceback on
stderr) and goes on. The fresh CI clone met it: a SIGTERM during the mini DEM's first, compiling
step was lost and the run went on to max_time. check_interrupt() raises it at the next check of
the time loop, and the block's hook keeps that one traceback off the user's screen."""

from __future__ import annotations

import ctypes
import os
import signal
import sys

import pytest

from contactnet.engines.interrupt import Interrupted, check_interrupt, signals_interrupt


@ctypes.CFUNCTYPE(None)
def _sigterm_in_callback():
    os.kill(os.getpid(), signal.SIGTERM)     # the handler raises here, and ctypes swallows it


@ctypes.CFUNCTYPE(None)
def _bug_in_callback():
    raise ValueError("a real bug in a callback")


def test_a_signal_swallowed_by_a_ctypes_callback_is_raised_by_check_interrupt(monkeypatch):
    reported = []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)
    with signals_interrupt():
        _sigterm_in_callback()   # returns normally: the Interrupted raised inside was swallowed
        with pytest.raises(Interrupted) as info:
            check_interrupt()
        assert info.value.signum == signal.SIGTERM
        _bug_in_callback()       # any other swallowed exception is still reported
    assert [type(r.exc_value) for r in reported] == [ValueError]
    check_interrupt()            # raised once: nothing is pending any more


def test_a_delivered_signal_leaves_nothing_pending():
    with pytest.raises(Interrupted):
        with signals_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            signal.pause()
    check_interrupt()            # the exception reached its handler: no second raise
