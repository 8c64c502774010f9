"""Study outputs and resume logic on synthetic results (no engine): the free/changes rule on
settings built to be within or beyond the noise, the Pareto front, and reuse of finished points."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from contactnet.case import load_case
from contactnet.engines.run_folder import write_json_atomic
from contactnet.study.runner import RESULT_JSON, RESULT_VERSION, TaskResult, load_result, plan_tasks, run_study
from contactnet.study.grid import build_axes, point_label
from contactnet.study.report import pareto_front, write_outputs

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cuboid_in_volume.toml"
SEEDS = (1, 2, 3)


def _sampled_map(rng, equator_weight: float, n: int = 8000) -> np.ndarray:
    """A P map of n random normals, a fraction `equator_weight` of them on the equator."""
    from contactnet.analysis.projection import project
    v = rng.normal(size=(n, 3))
    k = int(equator_weight * n)
    v[:k, 2] = 0.0
    v /= np.linalg.norm(v, axis=1)[:, None]
    return project(v).probability


def _fake_results(study_dir: Path, case, axes, shift: dict[float, float], equator: dict[float, float]) -> list[TaskResult]:
    """Results of a timestep study written as a finished study would leave them: packing
    fraction mean 0.6 + shift[dt] with seed scatter 0.005, maps with equator weight equator[dt]."""
    rng = np.random.default_rng(11)
    out = []
    for task in plan_tasks(case, axes, study_dir, "liggghts"):
        dt = task.point["timestep"]
        r = {"version": RESULT_VERSION, "key": task.key, "kind": task.kind, "point": task.point,
             "label": point_label(task.point), "above_limit": dt > 0.3, "notes": [], "damping_factor": 1.0,
             "timestep": dt * 5.8e-5, "timestep_rayleigh_fraction": dt, "timestep_limit_fraction": 0.41,
             "rayleigh_time": 5.8e-5, "impact_speed": 0.67, "status": "ok" if task.kind == "collision" else "settled",
             "wall_time": 10.0 * 0.02 / dt}
        task.folder.mkdir(parents=True)
        if task.kind == "packing":
            seed_offset = {1: -0.005, 2: 0.0, 3: 0.005}[task.point["seed"]]
            np.savez(task.folder / "maps.npz", P=_sampled_map(rng, equator[dt]))
            r.update(steps=int(1000 / dt), n_particles=300, atom_steps_per_s=300 * 1000 / dt / r["wall_time"],
                     maps="maps.npz",
                     summary={"packing_fraction_core": 0.6 + shift[dt] + seed_offset,
                              "coordination_number": 4.8 + seed_offset * 10, "mean_force": 1e-4,
                              "n_contacts": 700})
        else:
            r["collision"] = {"restitution": 0.2 * (1 + dt), "exact_restitution": 0.2,
                              "restitution_error": dt, "peak_overlap": 1e-5, "exact_peak_overlap": 1e-5,
                              "peak_overlap_error": 0.0, "energy_error": dt ** 2}
        write_json_atomic(task.folder / RESULT_JSON, r)
        out.append(TaskResult.from_json(r))
    return out


@pytest.fixture()
def finished_study(tmp_path):
    case = load_case(SMOKE)
    axes = build_axes(["timestep=0.02,0.1,0.35", f"seed={','.join(map(str, SEEDS))}"])
    # 0.1: within noise; 0.35: packing fraction shifted by 10 seed-sigmas, equator-heavy maps
    results = _fake_results(tmp_path, case, axes, {0.02: 0.0, 0.1: 0.001, 0.35: 0.05},
                            {0.02: 0.0, 0.1: 0.0, 0.35: 0.5})
    return case, axes, tmp_path, results


def test_verdicts_follow_the_two_noise_rule(finished_study):
    case, axes, study_dir, results = finished_study
    paths = write_outputs(results, axes, study_dir)
    settings = pd.read_csv(paths["settings_csv"]).set_index("setting")
    assert settings.loc["dt=0.02 tR", "verdict"] == "reference"
    assert settings.loc["dt=0.1 tR", "verdict"] == "free"
    verdict = settings.loc["dt=0.35 tR", "verdict"]
    assert verdict.startswith("changes") and "packing_fraction_core" in verdict and "theta_profile_rms" in verdict
    # pooled seed std of the packing fraction is exactly 0.005 by construction
    noise = json.loads(paths["noise"].read_text())
    assert noise["packing_fraction_core"] == pytest.approx(0.005, rel=1e-9)
    assert settings.loc["dt=0.35 tR", "packing_fraction_core_in_noise"] == pytest.approx(10.0, rel=1e-6)
    # cost: wall time falls as 1/dt in the fake results, so the speed-up of 0.35 is 17.5
    assert settings.loc["dt=0.35 tR", "speedup_vs_ref"] == pytest.approx(17.5)


def test_outputs_exist_and_flag_above_limit(finished_study):
    case, axes, study_dir, results = finished_study
    paths = write_outputs(results, axes, study_dir)
    points = pd.read_csv(paths["csv"])
    assert len(points) == 9 and points["above_limit"].sum() == 3
    assert {"wall_time_s", "steps", "atom_steps_per_s", "restitution_error", "energy_error",
            "theta_profile_rms", "map_l1"} <= set(points.columns)
    # a point compared with itself (the reference, same seed) has distance 0
    ref = points[points["timestep"] == 0.02]
    assert (ref["map_l1"] == 0).all()
    md = paths["md"].read_text()
    assert "above limit" in md and "free" in md and "2×" in md and "pareto.png" in md
    assert paths["figure"].stat().st_size < 300_000


def test_finished_points_are_reused_not_recomputed(finished_study, monkeypatch):
    case, axes, study_dir, results = finished_study
    # every task has a complete result.json: the study returns them without starting a pool
    # (their bare result.json files have no runs, whose fingerprints test_study_engines checks)
    from contactnet.study import runner
    monkeypatch.setattr(runner, "stale_because", lambda *args: [])
    monkeypatch.setattr(runner, "run_task", lambda *args: pytest.fail("a finished task was computed again"))
    again = run_study(case, axes, study_dir, engine="liggghts", jobs=1, progress=False)
    assert [r.key for r in again] == [r.key for r in results]


def test_incomplete_or_foreign_result_is_not_reused(tmp_path):
    case = load_case(SMOKE)
    task = plan_tasks(case, build_axes(["seed=1"]), tmp_path, "liggghts")[0]
    assert load_result(task) is None
    task.folder.mkdir(parents=True)
    (task.folder / RESULT_JSON).write_text('{"key": "')            # interrupted write
    assert load_result(task) is None
    (task.folder / RESULT_JSON).write_text(json.dumps({"key": "other", "version": RESULT_VERSION}))
    assert load_result(task) is None
    (task.folder / RESULT_JSON).write_text(json.dumps({"key": task.key, "version": RESULT_VERSION}))
    assert load_result(task) is not None


def test_pareto_front():
    cost = [1.0, 2.0, 3.0, 4.0]
    error = [0.5, 0.6, 0.1, 0.05]
    assert pareto_front(cost, error) == [0, 2, 3]
