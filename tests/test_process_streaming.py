"""engines.process.run_streaming: a signal whose Interrupted was swallowed (raised by the handler
inside a finaliser, so Python only printed it) still stops the streamed command and its tree."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from contactnet.engines import interrupt
from contactnet.engines.interrupt import Interrupted
from contactnet.engines.process import run_streaming


def test_a_swallowed_signal_stops_the_stream_at_the_next_line(tmp_path: Path):
    # the command prints a line every 0.1 s for 30 s and writes its pid first
    script = ("import os, time\nopen('pid', 'w').write(str(os.getpid()))\n"
              "for i in range(300):\n    print(i, flush=True)\n    time.sleep(0.1)\n")
    seen: list[str] = []

    def on_line(line: str) -> None:
        seen.append(line)
        if len(seen) == 3:
            interrupt._pending = signal.SIGTERM     # what the handler leaves when its raise is swallowed

    t0 = time.monotonic()
    with pytest.raises(Interrupted) as info:
        run_streaming([sys.executable, "-c", script], tmp_path, on_line, "the test command")
    assert info.value.signum == signal.SIGTERM
    assert len(seen) == 3 and time.monotonic() - t0 < 10       # at the next line, not after 30 s
    pid = int((tmp_path / "pid").read_text())
    assert not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1][:3]
    assert interrupt._pending is None


def test_without_a_signal_the_stream_runs_to_its_end(tmp_path: Path):
    seen: list[str] = []
    status = run_streaming([sys.executable, "-c", "print('a'); print('b')"], tmp_path, seen.append, "the test command")
    assert status == 0 and [s.strip() for s in seen] == ["a", "b"]
