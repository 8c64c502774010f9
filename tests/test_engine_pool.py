"""engines.pool.run_calls: results in order, one interruption that names every call, no new
call after it, workers stopped with their process trees (also one that ignores the signal)."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from contactnet.engines import pool
from contactnet.engines.interrupt import Interrupted, signals_interrupt
from contactnet.engines.pool import RESUME, run_calls
from contactnet.errors import SetupError

# these tests send SIGHUP: conftest.hangup_not_ignored un-ignores it (a nohup launch ignores it)
SENDS_SIGHUP = True


def _square(x: int) -> int:
    return x * x


def _fails_on(x: int, bad: int) -> int:
    if x == bad:
        raise ValueError(f"call {x} failed")
    return x


def _dies(x: int) -> int:
    """A worker killed from outside, as by the OOM killer (for x == 1)."""
    if x == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def _waits(marker: Path) -> str:
    """Say it started, then wait for a signal (the pool's Interrupted) for much longer than any test."""
    marker.write_text(str(os.getpid()))
    time.sleep(60)
    return "slept"


def _stubborn(marker: Path) -> str:
    """A worker that ignores SIGTERM and leaves a child of its own (like an engine would)."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    child = subprocess.Popen(["sleep", "60"], start_new_session=True)
    marker.write_text(f"{os.getpid()} {child.pid}")
    time.sleep(60)
    return "slept"


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _signal_when(markers: list[Path], signum: int, timeout: float = 120.0) -> threading.Thread:
    """Send signum to this process once every marker exists (the calls are running)."""
    def watch() -> None:
        deadline = time.monotonic() + timeout
        while not all(m.exists() for m in markers) and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(os.getpid(), signum)
    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


def _labels(n: int) -> list[str]:
    return [f"point {i}" for i in range(n)]


@pytest.mark.parametrize("in_process", [False, True])
def test_results_come_in_the_order_of_the_calls(in_process):
    seen: list[int] = []
    calls = [(x,) for x in range(6)]
    results = run_calls(_square, calls, _labels(6), 2, what="w", where="here", fix=RESUME,
                        on_result=lambda i, r: seen.append(i), in_process=in_process)
    assert results == [x * x for x in range(6)]
    assert sorted(seen) == list(range(6))           # once each


def test_an_error_of_one_call_goes_on_unchanged():
    with pytest.raises(ValueError, match="call 3 failed"):
        run_calls(_fails_on, [(x, 3) for x in range(5)], _labels(5), 2, what="w", where="here", fix=RESUME)


def test_the_error_of_a_bug_keeps_the_workers_traceback():
    with pytest.raises(ValueError) as info:
        run_calls(_fails_on, [(3, 3)], _labels(1), 2, what="w", where="here", fix=RESUME)
    assert isinstance(info.value.__cause__, pool.RemoteTraceback) and "_fails_on" in str(info.value.__cause__)


def test_a_worker_killed_from_outside_is_a_setup_error_naming_its_call():
    with pytest.raises(SetupError) as info:
        run_calls(_dies, [(0,), (1,), (2,)], _labels(3), 1, what="w", where="here", fix=RESUME)
    assert info.value.what == "the worker process of point 1 ended by signal 9 without a result"
    assert "fewer --jobs" in info.value.fix


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_stops_the_running_calls_and_starts_no_other(tmp_path, signum):
    markers = [tmp_path / f"started{i}" for i in range(4)]
    _signal_when(markers[:2], signum)
    t0 = time.monotonic()
    with signals_interrupt(), pytest.raises(Interrupted) as info:
        run_calls(_waits, [(m,) for m in markers], _labels(4), 2, what="study x", where=str(tmp_path), fix=RESUME)
    # stopped at once, not after the 60 s sleeps (the workers get the signal within _POLL)
    assert time.monotonic() - t0 < 30
    assert [m.exists() for m in markers] == [True, True, False, False]      # no new call started
    stopped = info.value
    assert stopped.signum == signum and stopped.where == str(tmp_path) and stopped.fix == RESUME
    assert stopped.what == "study x stopped (0 finished, 2 interrupted, 2 not started)"
    assert any("interrupted:" in line and "point 0, point 1" in line for line in stopped.details)
    assert any("not started:" in line and "point 2, point 3" in line for line in stopped.details)
    for marker in markers[:2]:
        assert not _alive(int(marker.read_text()))


def test_a_signal_swallowed_in_a_finaliser_still_stops_the_calls(tmp_path):
    """A handler's Interrupted raised while the main thread runs a __del__ is swallowed by Python
    ("Exception ignored in ...") and only noted as pending (interrupt.check_interrupt); the pool
    must raise it within its wake-up interval. Seen once in CI under load as a SIGTERM that did
    not stop the calls ("DID NOT RAISE"). Simulated here by setting what the handler sets."""
    from contactnet.engines import interrupt
    markers = [tmp_path / f"started{i}" for i in range(3)]

    def swallow_when_started() -> None:
        deadline = time.monotonic() + 120
        while not all(m.exists() for m in markers[:2]) and time.monotonic() < deadline:
            time.sleep(0.02)
        interrupt._pending = signal.SIGTERM      # the handler ran; its exception went nowhere

    threading.Thread(target=swallow_when_started, daemon=True).start()
    t0 = time.monotonic()
    with signals_interrupt(), pytest.raises(Interrupted) as info:
        run_calls(_waits, [(m,) for m in markers], _labels(3), 2, what="paper", where=str(tmp_path), fix=RESUME)
    assert time.monotonic() - t0 < 30                   # not after the 60 s sleeps
    assert info.value.signum == signal.SIGTERM
    assert info.value.what == "paper stopped (0 finished, 2 interrupted, 1 not started)"
    assert [m.exists() for m in markers] == [True, True, False]
    for marker in markers[:2]:
        assert not _alive(int(marker.read_text()))


def test_calls_that_finished_before_the_signal_are_named(tmp_path):
    markers = [tmp_path / f"started{i}" for i in range(2)]
    _signal_when(markers[1:], signal.SIGTERM)
    # the first call is in process and returns at once; the second waits for the signal
    calls = [(markers[0],), (markers[1],)]
    with signals_interrupt(), pytest.raises(Interrupted) as info:
        run_calls(_first_returns, calls, ["a", "b"], 1, what="paper", where="runs", fix=RESUME, in_process=True)
    assert info.value.what == "paper stopped (1 finished, 1 interrupted, 0 not started)"
    assert info.value.details[0].split() == ["finished:", "a"]


def _first_returns(marker: Path) -> str:
    if marker.name == "started0":
        marker.write_text("done")
        return "done"
    return _waits(marker)


def test_a_worker_that_ignores_the_signal_is_killed_with_its_tree(tmp_path, monkeypatch):
    # a short grace: the stubborn worker will not stop by itself however long it is given
    monkeypatch.setattr(pool, "STOP_GRACE", 1.0)
    markers = [tmp_path / "started0", tmp_path / "started1"]
    _signal_when(markers, signal.SIGTERM)
    t0 = time.monotonic()
    with signals_interrupt(), pytest.raises(Interrupted) as info:
        run_calls(_stubborn, [(m,) for m in markers], _labels(2), 2, what="w", where="here", fix=RESUME)
    # killed after the 1 s grace, not left to end its 60 s sleep (20 s: the workers' start on
    # 2 shared cores takes well under that)
    assert time.monotonic() - t0 < 20
    pids = [int(p) for m in markers for p in m.read_text().split()]     # both workers and their children
    deadline = time.monotonic() + 5          # SIGKILL takes effect within milliseconds
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in pids if _alive(p)]
    assert "2 interrupted" in info.value.what


def test_interrupted_keeps_every_field_through_pickle():
    # a worker's Interrupted reaches the pool's process by pickle
    stopped = Interrupted(signal.SIGHUP, where="/runs/a", what="study s stopped", details=("  finished: a",),
                          fix="again")
    back = pickle.loads(pickle.dumps(stopped))
    assert (back.signum, back.where, back.what, back.details, back.fix) == (
        signal.SIGHUP, "/runs/a", "study s stopped", ("  finished: a",), "again")
    assert back.report() == stopped.report()


def test_report_of_a_single_run_and_of_many():
    assert Interrupted(signal.SIGTERM, where="/r").report().splitlines() == [
        "interrupted by SIGTERM", "  where: /r (run.json says interrupted)",
        "  fix:   run the command again (with --force to replace the interrupted run)"]
    many = Interrupted(signal.SIGINT, where="/s", what="study x stopped", details=("  finished: a",), fix=RESUME)
    assert many.report().splitlines() == ["interrupted by Ctrl-C (SIGINT): study x stopped", "  finished: a",
                                          "  where: /s", f"  fix:   {RESUME}"]
