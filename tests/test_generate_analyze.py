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


def _generate_run_by_hand_and_analyse(case: Path, out: Path, capsys) -> None:
    assert cli.main(["generate", str(case), "-o", str(out)]) == 0
    # as a user would run it: in the folder, with the command generate printed
    done = subprocess.run([find_liggghts(), "-in", "in.deck", "-log", "log.liggghts"], cwd=out,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]
    capsys.readouterr()
    assert cli.main(["analyze", str(out), "--no-figures", "--bootstrap", "2"]) == 0


@pytest.mark.liggghts
def test_a_generated_deck_run_by_hand_is_analysed(tmp_path, capsys):
    out = tmp_path / "deck"
    _generate_run_by_hand_and_analyse(CASE, out, capsys)
    summary = json.loads((out / "analysis/summary.json").read_text())
    assert summary["n_particles"] == 300 and summary["n_contacts"] > 0
    assert summary["source"] == "pairs"       # the pair dump and its keywords came from run.json


@pytest.mark.liggghts
def test_a_generated_mesh_wall_deck_run_by_hand_gives_its_wall_loads(tmp_path, capsys):
    # run.json of generate names the wall-contact dumps as a run's does: without them the
    # analysis of the hand-run deck said "wall loads need mesh walls" of a mesh-wall run
    case = tmp_path / "mesh_cylinder.toml"
    text = CASE.read_text()
    assert "[container]\n" in text
    case.write_text(text.replace("[container]\n", '[container]\nwalls = "mesh"\n'))
    out = tmp_path / "deck"
    _generate_run_by_hand_and_analyse(case, out, capsys)
    walls = json.loads((out / "analysis/summary.json").read_text())["walls"]
    assert walls["available"], walls
    # a settled bed of 300 spheres in a cylinder: its outer ring touches the side wall, its
    # bottom layer the floor (tens of contacts at least, out of ~100 outer particles)
    assert walls["n_wall_contacts"] > 30 and walls["particles_touching_walls"] > 30
