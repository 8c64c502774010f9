"""Progress of many runs at once: runs write their progress to files (RunProgress given a path)
and one ProgressBoard draws an overall bar and a bar per running run (`contactnet paper`)."""

from __future__ import annotations

from pathlib import Path

from contactnet.engines.progress import RunProgress, read_status
from contactnet.engines.progress_board import ProgressBoard
from contactnet.paper.reproduce import PROGRESS_DIR, reproduce
from contactnet.paper.results import PaperOptions

from test_paper import SMOKE, FakeBackends


def test_a_run_writes_its_progress_to_a_file_instead_of_a_bar(tmp_path, capsys):
    path = tmp_path / "run.json"
    bar = RunProgress(1000, 10, "liggghts case", enabled=path)
    assert read_status(path) == {"label": "liggghts case", "step": 0, "planned": 1000, "inserted": 0,
                                 "requested": 10, "done": False}
    bar.update(400, 5)
    bar.close()                                   # the last state is always written, as done
    status = read_status(path)
    assert status["step"] == 400 and status["inserted"] == 5 and status["done"]
    assert capsys.readouterr().err == ""          # no bar of its own


def test_the_board_draws_each_running_run_and_the_whole(tmp_path, capsys):
    with ProgressBoard(tmp_path / "board", total=2, label="paper runs") as board:
        first = RunProgress(1000, 10, "a", enabled=board.status_path("cuboid_seed0"))
        first.update(250, 3)
        first._write_status(force=True)
        board.refresh()
        err = capsys.readouterr().err
        assert "cuboid_seed0" in err and "inserted 3/10" in err and "250/1" in err
        first.close()
        board.refresh()                           # a finished run's bar goes, and so does its file
        assert not list((tmp_path / "board").glob("*.json"))
        board.finished()
        board.finished()
    assert "paper runs: 100%" in capsys.readouterr().err and not (tmp_path / "board").exists()


def test_paper_shows_every_run_and_the_whole(tmp_path, capsys):
    fake = FakeBackends()
    seen: list = []

    def run_case(case, out_dir, **kw):
        seen.append(kw["progress"])
        # as an engine does: its progress goes to the file it was given
        with RunProgress(100, 300, f"fake {case.name}", enabled=kw["progress"]) as bar:
            bar.update(100, 300)
        fake.run_case(case, out_dir, **kw)

    options = PaperOptions(out_dir=tmp_path, cases_dir=SMOKE, seeds=1, modulus_case=None, progress=True,
                           only=("cuboid_centric", "cylinder_centric"))
    reproduce(options, run_case=run_case, analyze_run=fake.analyze_run)
    assert [Path(p).name for p in seen] == ["cuboid_centric_seed0.json", "cylinder_centric_seed0.json"]
    err = capsys.readouterr().err
    assert "paper runs: 100%" in err and "2/2" in err
    assert not (tmp_path / PROGRESS_DIR).exists()


def test_the_step_estimate_counts_a_settlement_step():
    # the bar's total for a silo whose floor is lowered: the lowering (drop / speed) and the second
    # settling are steps of the run, and were left out of it
    from dataclasses import replace

    from contactnet.case import load_case
    from contactnet.engines.progress import SETTLE_ALLOWANCE, estimated_steps
    from contactnet.physics.parameters import derive

    silo = load_case(Path(__file__).resolve().parents[1] / "cases/examples/tall_silo_smoke.toml")
    plain = replace(silo, settlement=None)
    params = derive(silo)
    extra = silo.settlement.drop_time(silo.particles.diameter) + SETTLE_ALLOWANCE
    # int() of each total: the two differ by the extra seconds' steps to within one step
    assert abs(estimated_steps(silo, params) - estimated_steps(plain, derive(plain)) - extra / params.timestep) <= 1
