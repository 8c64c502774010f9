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
