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


def test_an_interrupted_caught_inside_the_block_is_not_raised_again():
    """An Interrupted that reached an except clause (the run's clean-up, a test's pytest.raises)
    was delivered: a later check_interrupt(), in the block or after it, must not raise it again.
    (A pending signal left by one test once stopped the whole CI run at the next test's check.)"""
    with signals_interrupt():
        with pytest.raises(Interrupted):
            os.kill(os.getpid(), signal.SIGHUP)
            signal.pause()
        check_interrupt()
    check_interrupt()


def test_a_swallowed_signal_in_an_inner_block_is_left_for_the_outer_one():
    """A run's block inside a command's: a signal swallowed at the end of the run is raised by the
    command's loop; once the outermost block ends, nothing is pending."""
    with signals_interrupt():
        with signals_interrupt():
            _sigterm_in_callback()
        with pytest.raises(Interrupted) as info:
            check_interrupt()
        assert info.value.signum == signal.SIGTERM
    check_interrupt()


def test_a_signal_swallowed_when_the_block_ends_goes_nowhere():
    from contactnet.engines import interrupt
    with signals_interrupt():
        _sigterm_in_callback()      # swallowed, and the block ends without a check
    assert interrupt._pending is None
    check_interrupt()
