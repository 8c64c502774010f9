"""A deck from `contactnet generate`, run by hand in LIGGGHTS, is a run folder for `analyze`."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from contactnet import cli
from contactnet.engines.liggghts import find_liggghts
from contactnet.engines.run_folder import is_run_folder, read_record

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases/smoke/cylinder_in_volume.toml"


def test_generate_leaves_a_run_record(tmp_path, capsys):
    out = tmp_path / "deck"
    assert cli.main(["generate", str(CASE), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"contactnet analyze {out}" in printed
    assert is_run_folder(out)
    record = read_record(out)
    assert record.status == "generated" and record.case_text == CASE.read_text()
    assert record.particles_requested == 300 and record.command[:3] == ["liggghts", "-in", "in.deck"]


@pytest.mark.liggghts
def test_a_generated_deck_run_by_hand_is_analysed(tmp_path, capsys):
    out = tmp_path / "deck"
    assert cli.main(["generate", str(CASE), "-o", str(out)]) == 0
    # as a user would run it: in the folder, with the command generate printed
    done = subprocess.run([find_liggghts(), "-in", "in.deck", "-log", "log.liggghts"], cwd=out,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]
    capsys.readouterr()
    assert cli.main(["analyze", str(out), "--no-figures", "--bootstrap", "2"]) == 0
    summary = json.loads((out / "analysis/summary.json").read_text())
    assert summary["n_particles"] == 300 and summary["n_contacts"] > 0
    assert summary["source"] == "pairs"       # the pair dump and its keywords came from run.json
