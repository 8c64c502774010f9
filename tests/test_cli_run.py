"""`contactnet run` end to end in LIGGGHTS: settled, time limit, LIGGGHTS errors, short
insertion, mpirun, and the hand-over to the analysis."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import meshio
import pytest

from contactnet import cli
from contactnet.engines import select_engine

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"
TEMPLATES = ROOT / "liggghts_templates"


def _case_file(tmp_path: Path, name: str, old: str, new: str, *more: tuple[str, str]) -> Path:
    text = (SMOKE / f"{name}.toml").read_text()
    for a, b in ((old, new), *more):
        assert a in text
        text = text.replace(a, b, 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _status(run: Path) -> dict:
    return json.loads((run / "run.json").read_text())


def test_auto_engine_falls_back_to_minidem(monkeypatch, tmp_path):
    monkeypatch.delenv("CONTACTNET_LIGGGHTS", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert select_engine("auto") == "minidem"
    assert select_engine("liggghts") == "liggghts"


@pytest.mark.liggghts
def test_run_settles_then_analyses(tmp_path, monkeypatch, capsys):
    import contactnet.analysis.pipeline

    calls = []

    class Result:
        files = {"map": tmp_path / "map.png"}

    monkeypatch.setattr(contactnet.analysis.pipeline, "analyze_run", lambda run_dir, **kw: calls.append(Path(run_dir)) or Result())
    out = tmp_path / "run"
    code = cli.main(["run", str(SMOKE / "cylinder_in_volume.toml"), "-o", str(out), "--no-progress"])
    assert code == 0
    assert calls == [out]                                   # the analysis got the run folder, once
    rec = _status(out)
    assert rec["status"] == "settled" and rec["particles_final"] == 300
    assert "settled after" in capsys.readouterr().out
    # a second run into the same folder needs --force
    assert cli.main(["run", str(SMOKE / "cylinder_in_volume.toml"), "-o", str(out), "--no-analyze"]) == 2
    assert "--force" in capsys.readouterr().err


@pytest.mark.liggghts
def test_time_limit_exits_nonzero_and_says_how_to_fix(tmp_path, capsys):
    # with intermediate frames every 0.01 s and VTK output, to check those on the way
    case = _case_file(tmp_path, "cylinder_in_volume", "max_time = 3", "max_time = 0.03",
                      ('dumps = ["atoms", "pairs"]', 'dumps = ["atoms", "pairs"]\nevery = 0.01\nvtk = true'))
    out = tmp_path / "run"
    assert cli.main(["run", str(case), "-o", str(out), "--no-analyze", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "not settled after 0.03 s" in err and "raise numerics.max_time" in err
    rec = _status(out)
    assert rec["status"] == "time_limit" and rec["max_speed"] > 0.01
    # the unsettled final state is still written, after the intermediate frames
    assert (out / f"post/atoms_{rec['steps']}.dump").is_file()
    every = round(0.01 / rec["parameters"]["timestep"])
    steps = sorted(int(p.stem.split("_")[1]) for p in out.glob("post/atoms_*.dump"))
    assert steps[:3] == [0, every, 2 * every] and steps[-1] == rec["steps"]
    assert sorted(p.name for p in out.glob("post/pairs_*.dump")) == sorted(f"pairs_{s}.dump" for s in steps)
    final_vtk = meshio.read(out / f"post/atoms_{rec['steps']}.vtu")
    assert final_vtk.points.shape == (300, 3)


@pytest.mark.liggghts
def test_short_insertion_is_an_error(tmp_path, capsys):
    # centric at 250 spheres/s for 0.05 s inserts about 12 of 300
    case = _case_file(tmp_path, "cylinder_centric", "max_time = 5", "max_time = 0.05")
    out = tmp_path / "run"
    assert cli.main(["run", str(case), "-o", str(out), "--no-analyze", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "inserted only" in err and "of the 300 particles requested" in err
    rec = _status(out)
    assert rec["status"] == "failed" and 0 < rec["particles_inserted"] < 300
    assert (out / "log.liggghts").is_file() and (out / "in.deck").is_file()      # nothing deleted


@pytest.mark.liggghts
@pytest.mark.parametrize("np", ["1", "2"])       # under mpirun the error arrives as "ERROR on proc 0: ..."
def test_liggghts_error_names_message_and_deck_line(tmp_path, monkeypatch, capsys, np):
    broken = tmp_path / "templates"
    shutil.copytree(TEMPLATES, broken)
    bad = "fix             broken all no/such/style 1.0"
    model = broken / "model_kuwabara_kono.j2"
    model.write_text(model.read_text() + bad + "\n")
    monkeypatch.setenv("CONTACTNET_TEMPLATES", str(broken))
    out = tmp_path / "run"
    assert cli.main(["run", str(SMOKE / "cylinder_in_volume.toml"), "-o", str(out), "--no-analyze",
                     "--no-progress", "--np", np]) == 2
    err = capsys.readouterr().err
    deck = (out / "in.deck").read_text().splitlines()
    line = deck.index(bad) + 1
    assert "LIGGGHTS stopped with an error: Invalid fix style" in err
    assert f"in.deck, line {line}" in err and bad in err and "log.liggghts" in err
    assert _status(out)["status"] == "failed"


@pytest.mark.liggghts
def test_mpirun_two_processes(tmp_path):
    # a short run (0.05 s simulated ends at the time limit) keeps two ranks on shared cores cheap;
    # what is tested is the launch and the parsing of mpirun's output, not the settling
    case = _case_file(tmp_path, "cuboid_in_volume", "max_time = 3", "max_time = 0.05")
    out = tmp_path / "run"
    assert cli.main(["run", str(case), "-o", str(out), "--np", "2", "--no-analyze", "--no-progress"]) == 1
    rec = _status(out)
    assert Path(rec["command"][0]).name == "mpirun" and rec["command"][1:3] == ["-np", "2"]
    assert rec["status"] == "time_limit" and rec["particles_final"] == rec["particles_inserted"] == 300
    assert rec["engine_version"].startswith("LIGGGHTS-PUBLIC 3.8") and rec["engine_time"] > 0
    assert rec["steps"] >= 0.05 / rec["parameters"]["timestep"]
    assert (out / f"post/atoms_{rec['steps']}.dump").is_file() and (out / f"post/pairs_{rec['steps']}.dump").is_file()


@pytest.mark.liggghts
def test_lost_particles_are_an_error(tmp_path, capsys):
    """A particle that leaves the box is lost; the run fails instead of passing for a packing."""
    import numpy as np

    from contactnet.io import AtomFrame, write_atom_dump

    # no gravity, no walls: the second particle flies up out of the box at 5 m/s
    case = _case_file(tmp_path, "cylinder_in_volume", 'enabled = ["gravity", "walls", "friction"]', "enabled = []",
                      ("max_time = 3", "max_time = 0.05"))
    frame = AtomFrame(timestep=0, ids=np.array([1, 2]), positions=np.array([[0.0, 0.0, 0.005], [0.0, 0.0, 0.02]]),
                      radii=np.full(2, 0.001), velocities=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]]),
                      columns={"type": np.ones(2, dtype=int)})
    start = tmp_path / "start.dump"
    write_atom_dump(start, frame, columns=("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"))
    out = tmp_path / "run"
    assert cli.main(["run", str(case), "-o", str(out), "--initial", str(start), "--no-analyze", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1 of 2 particles left the simulation box and were lost" in err
    rec = _status(out)
    assert rec["status"] == "failed" and rec["particles_final"] == 1 and rec["particles_inserted"] == 2


@pytest.mark.parametrize("argv, message", [
    (["run", "case.toml", "-o", "out", "--np", "0"], "argument --np: 0 must be at least 1"),
    (["paper", "--seeds", "three"], "argument --seeds: 'three' is not a whole number"),
    (["study", "case.toml", "-o", "out", "--jobs", "-1"], "argument --jobs: -1 must be at least 1"),
])
def test_bad_counts_are_refused_before_anything_runs(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2 and message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []     # no run folder was made
