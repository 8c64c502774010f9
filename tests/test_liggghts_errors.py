"""Every ERROR LIGGGHTS prints reaches the user, also when it ends in an MPI abort (which used to
die in the block-buffered pipe), and a run that loses every particle is reported as the loss,
not as LIGGGHTS's next error ("Atom types must start from 1")."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from contactnet import cli
from contactnet.engines.liggghts.log_scan import LogScan

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"
TEMPLATES = ROOT / "liggghts_templates"


def _broken_templates(tmp_path: Path, monkeypatch, command: str) -> None:
    broken = tmp_path / "templates"
    shutil.copytree(TEMPLATES, broken)
    model = broken / "model_kuwabara_kono.j2"
    model.write_text(model.read_text() + command + "\n")
    monkeypatch.setenv("CONTACTNET_TEMPLATES", str(broken))


# Both errors are raised by one rank (Error::one) and end in MPI_Abort / exit without a flush:
# with a block-buffered pipe their line was lost (checked by hand with LIGGGHTS 3.8.0).
# (command added to the deck, its error, the deck command LIGGGHTS is running when it fails)
ABORTING_ERRORS = [
    # bins of 1e-5 m in a box of about 17 x 17 x 24 mm: ~7e9 bins, more than LIGGGHTS's int allows;
    # the bins are made when the first run sets up
    ("atom_modify     sort 1 1e-5", "Too many atom sorting bins", "run             "),
    ('print           "${no_such_variable}"', "Substitution for illegal variable", 'print           "${no'),
]


@pytest.mark.liggghts
@pytest.mark.parametrize("np_", ["1", "2"])
@pytest.mark.parametrize("command, error, failing", ABORTING_ERRORS)
def test_an_aborting_error_reaches_the_message(tmp_path, monkeypatch, capsys, command, error, failing, np_):
    _broken_templates(tmp_path, monkeypatch, command)
    out = tmp_path / "run"
    code = cli.main(["run", str(SMOKE / "cylinder_in_volume.toml"), "-o", str(out), "--no-analyze",
                     "--no-progress", "--np", np_])
    err = capsys.readouterr().err
    assert code == 2
    assert f"LIGGGHTS stopped with an error: {error}" in err
    deck = (out / "in.deck").read_text().splitlines()
    line = next(i for i, text in enumerate(deck, start=1) if text.startswith(failing))
    assert f"in.deck, line {line}" in err and "may have been killed" not in err
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed" and error in record["message"]


@pytest.mark.liggghts
def test_losing_every_particle_is_reported_as_the_loss(tmp_path, capsys):
    from contactnet.io import AtomFrame, write_atom_dump

    # no gravity, no walls: both spheres fly up out of the box at 5 m/s, and LIGGGHTS, left with
    # no atom, stops with "Atom types must start from 1" before its next thermo output
    text = (SMOKE / "cylinder_in_volume.toml").read_text()
    text = text.replace('enabled = ["gravity", "walls", "friction"]', "enabled = []").replace("max_time = 3", "max_time = 0.05")
    case = tmp_path / "case.toml"
    case.write_text(text)
    frame = AtomFrame(timestep=0, ids=np.array([1, 2]), positions=np.array([[0.0, 0.0, 0.005], [0.0, 0.0, 0.02]]),
                      radii=np.full(2, 0.001), velocities=np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 5.0]]),
                      columns={"type": np.ones(2, dtype=int)})
    start = tmp_path / "start.dump"
    write_atom_dump(start, frame, columns=("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"))
    out = tmp_path / "run"
    assert cli.main(["run", str(case), "-o", str(out), "--initial", str(start), "--engine", "liggghts",
                     "--no-analyze", "--no-progress"]) == 2
    err = capsys.readouterr().err
    headline = err.splitlines()[0]
    assert "2 of 2 particles left the simulation box and were lost" in headline
    assert "Atom types must start from 1" in err          # LIGGGHTS's own last word is kept as a detail
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "failed" and record["particles_final"] == 0 and record["particles_inserted"] == 2


def test_every_error_line_is_kept_once_in_order():
    scan = LogScan({"run 10": 7})
    for line in ["run 10", "ERROR on proc 1: Too many atom sorting bins (./src/atom.cpp:1472)",
                 "ERROR on proc 0: Too many atom sorting bins (./src/atom.cpp:1472)",
                 "ERROR on proc 0: Another problem (./src/x.cpp:1)"]:
        scan.feed(line)
    assert scan.errors == ["Too many atom sorting bins", "Another problem"]
    assert scan.error_command == (7, "run 10")


def test_a_rank_killed_by_a_signal_is_read_from_mpirun():
    scan = LogScan({})
    scan.feed("mpirun noticed that process rank 0 with PID 0 on node vm exited on signal 9 (Killed).")
    assert scan.rank_signal == 9


def test_the_loss_is_read_from_thermo_rows_when_no_marker_came():
    scan = LogScan({})
    for line in ["    Step    Atoms         KinEng           vmax ", "       0        5  0.0001  5 ",
                 "     100        3  0.0001  5 ", "ERROR: Atom types must start from 1 for granular simulations (./src/properties.cpp:120)"]:
        scan.feed(line)
    assert scan.particles_lost(requested=9) == (5, 0)
    # without any count seen, all requested particles were lost
    bare = LogScan({})
    bare.feed("ERROR: Atom types must start from 1 for granular simulations (./src/properties.cpp:120)")
    assert bare.particles_lost(requested=9) == (9, 0)
    # a lost-atoms warning between markers counts as well
    warned = LogScan({})
    warned.feed("WARNING: Lost atoms: original 300 current 291 (../thermo.cpp:440)")
    assert warned.particles_lost() == (300, 291)


def test_the_failing_command_is_read_beside_rank_0s_error():
    """Under mpirun another rank's ERROR can arrive before rank 0 has echoed the failing command:
    the deck line is the one rank 0's ERROR follows."""
    scan = LogScan({"run 10": 7, 'print "${x}"': 9})
    for line in ["run 10", "ERROR on proc 1: Substitution for illegal variable (./src/input.cpp:505)",
                 'print "${x}"', "ERROR on proc 0: Substitution for illegal variable (./src/input.cpp:505)"]:
        scan.feed(line)
    assert scan.errors == ["Substitution for illegal variable"] and scan.error_command == (9, 'print "${x}"')
