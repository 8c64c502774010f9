"""A LIGGGHTS process that dies without an ERROR line (killed, crashed, out of memory) must not
pass for a finished run: the runner says so, keeps the log, and run.json says 'failed'."""

from __future__ import annotations

import json
import stat

import pytest

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.errors import ContactnetError


@pytest.mark.parametrize("exit_code", [0, 137])
def test_a_run_that_stops_early_is_reported_with_its_log(tmp_path, monkeypatch, exit_code):
    # A stand-in binary that prints the start of a LIGGGHTS log, then stops with no end marker.
    fake = tmp_path / "fake_liggghts"
    fake.write_text("#!/bin/sh\necho 'LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2020)'\n"
                    "echo 'Setting up run ...'\n"
                    f"exit {exit_code}\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(fake))
    out = tmp_path / "run"
    with pytest.raises(ContactnetError) as info:
        run_case(load_case("cases/smoke/cylinder_in_volume.toml"), out, engine="liggghts", progress=False)
    message = info.value.message
    assert "before the settled state was written" in message and "log.liggghts" in message
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed"
    assert (out / "log.liggghts").read_text().startswith("LIGGGHTS (Version")


@pytest.mark.liggghts
@pytest.mark.parametrize("np_", ["1", "2"])
def test_a_liggghts_killed_with_sigkill_is_reported_as_killed(tmp_path, np_):
    """The real LIGGGHTS (serial, or one of two MPI ranks) killed with kill -9, as the OOM killer
    does: contactnet says it was killed and by which signal, exit status 2, and run.json says
    'interrupted' (nothing is wrong with the case: a study retries it)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "cases/smoke/cuboid_in_volume.toml").read_text().replace("settle_max_speed = 0.01",
                                                                              "settle_max_speed = 1e-12")
    case = tmp_path / "case.toml"
    case.write_text(text)                 # never settles: runs until it is killed
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "contactnet.cli", "run", str(case), "-o", str(out), "--engine",
                             "liggghts", "--np", np_, "--no-progress", "--no-analyze"],
                            env={**os.environ, "PYTHONPATH": str(root / "src")}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)

    def ranks() -> list[int]:
        found = []
        for entry in filter(str.isdigit, os.listdir("/proc")):
            try:
                if (os.readlink(f"/proc/{entry}/cwd") == str(out)
                        and Path(f"/proc/{entry}/comm").read_text().strip() == "liggghts"):
                    found.append(int(entry))
            except OSError:
                pass
        return found

    deadline = time.monotonic() + 60
    while not ((out / "log.liggghts").is_file() and "CONTACTNET_PROGRESS" in (out / "log.liggghts").read_text()):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else "timeout"
        time.sleep(0.05)
    started = ranks()
    assert len(started) == int(np_)
    os.kill(started[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "Traceback" not in err
    assert "LIGGGHTS was killed by SIGKILL (signal 9)" in err and "run it again" in err
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "interrupted" and "SIGKILL" in record["message"]
    time.sleep(0.5)
    assert ranks() == []                  # the other rank did not outlive the run
