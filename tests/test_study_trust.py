"""A study keeps only run outcomes, retries set-up failures, says why it redoes points, fails
with exit 2 naming the failed points, and names what made its results (issue 11)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from contactnet.case import load_case, parse_case
from contactnet.case.fingerprint import case_hash
from contactnet.cli import main as cli_main
from contactnet.errors import ContactnetError, RunError, SetupError
from contactnet.study.grid import build_axes
from contactnet.study.report import write_outputs
from contactnet.study.results import CollisionErrors, PackingSummary, TaskResult
from contactnet.study.runner import load_result, plan_tasks, run_study, run_task

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cuboid_in_volume.toml"


def _raise(exc):
    def run_case(*args, **kwargs):
        raise exc
    return run_case


@pytest.mark.parametrize("exc, kept", [
    (SetupError("LIGGGHTS is not installed", "liggghts", "install it"), False),
    (RunError("particles lost", "run", "lower the time step"), True),
])
def test_only_run_outcomes_are_kept(tmp_path, monkeypatch, exc, kept):
    monkeypatch.setattr("contactnet.engines.run_case", _raise(exc))
    case = load_case(SMOKE)
    task = plan_tasks(case, build_axes(["seed=1"]), tmp_path, "liggghts")[0]
    result = run_task(task, case, "liggghts")
    assert result.failed and result.message == exc.what
    assert result.status == ("failed" if kept else "setup_failed")
    # a kept outcome is loaded as finished; a set-up failure is not, so the next run retries it
    assert (load_result(task) is not None) == kept


def test_cli_exits_2_and_names_failed_points(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("contactnet.engines.run_case", _raise(SetupError("disk full", "run", "free space")))
    monkeypatch.setattr("contactnet.study.collision.measure_collision",
                        _raise(SetupError("disk full", "collision", "free space")))
    code = cli_main(["study", str(SMOKE), "--vary", "seed=1,2", "-o", str(tmp_path / "s"), "--jobs", "1",
                     "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "3 task(s) failed" in err and "packing seed 1: setup_failed: disk full" in err


def test_a_changed_case_is_redone_with_a_line_saying_why(tmp_path, capsys, monkeypatch):
    # the finished points here are bare result.json files: their runs' fingerprints are the
    # subject of test_study_engines (a point made by another LIGGGHTS is run again)
    from contactnet.study import runner
    monkeypatch.setattr(runner, "stale_because", lambda *args: [])
    case = load_case(SMOKE)
    axes = build_axes(["seed=1"])
    out = tmp_path / "s"
    # a finished study of the case as it is: its points are reused
    for task in plan_tasks(case, axes, out, "liggghts"):
        task.folder.mkdir(parents=True)
        (task.folder / "result.json").write_text(json.dumps(TaskResult(task.key, task.kind, task.point).to_json()))
    assert len(run_study(case, axes, out, jobs=1, progress=False)) == 2
    edited = parse_case(SMOKE.read_text().replace("friction = 0.3", "friction = 0.9", 1), SMOKE)
    assert {t.key for t in plan_tasks(edited, axes, out, "liggghts")}.isdisjoint(
        t.key for t in plan_tasks(case, axes, out, "liggghts"))      # nothing of μ = 0.3 is found
    with pytest.raises(ContactnetError, match=r"particles.friction 0.3 → 0.9"):
        run_study(edited, axes, out, jobs=1, progress=False, no_rerun=True)
    capsys.readouterr()
    # renaming is not a change: the fingerprint leaves labels out
    renamed = parse_case(SMOKE.read_text().replace('name = "cuboid_in_volume"', 'name = "my_silo"'), SMOKE)
    assert len(run_study(renamed, axes, out, jobs=1, progress=False, no_rerun=True)) == 2
    assert "not reused" not in capsys.readouterr().err


def test_task_result_round_trips_through_json():
    r = TaskResult("k", "packing", {"timestep": 0.1, "seed": 3}, "dt=0.1 tR, seed 3", True, 1.5, 1e-6, 0.1, 0.4,
                   5.8e-5, 0.67, ["note"], "settled", "", 2.0, 100, 0.01, 300, 1.5e4,
                   PackingSummary(300, 700, 4.67, 0.6, 0.2, 1e-4, "dump"), "analysis/maps.npz",
                   CollisionErrors(0.2, 0.21, 0.05, 1e-5, 1e-5, 0.0, 1e-7),
                   {"engine": "liggghts", "case_hash": "abc"})
    assert TaskResult.from_json(json.loads(json.dumps(r.to_json()))) == r


def test_study_csv_names_engine_case_hash_and_version(tmp_path):
    case = load_case(SMOKE)
    axes = build_axes(["seed=1"])
    made = {"engine": "liggghts", "engine_version": "3.8.0", "case_name": case.name,
            "case_hash": case_hash(case), "contactnet_version": "0.1.0"}
    results = [TaskResult(t.key, t.kind, t.point, "seed 1", status="settled" if t.kind == "packing" else "ok",
                          timestep=1e-6, timestep_rayleigh_fraction=0.1, timestep_limit_fraction=0.4,
                          wall_time=1.0, provenance=made)
               for t in plan_tasks(case, axes, tmp_path, "liggghts")]
    paths = write_outputs(results, axes, tmp_path)
    row = pd.read_csv(paths["csv"]).iloc[0]
    assert (row["engine"], row["engine_version"], row["case"], row["case_hash"], row["contactnet_version"]) == \
        ("liggghts", "3.8.0", case.name, case_hash(case), "0.1.0")
    assert f"engine liggghts 3.8.0; case {case.name} ({case_hash(case)})" in paths["md"].read_text()
