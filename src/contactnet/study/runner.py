"""What accuracy costs in time: run a case over a grid of numerical settings, in parallel and
resumable, and measure each point's cost and its error against the most accurate point.

Layout of a study folder:
    study.json                 the plan: case, axes, engine, reference setting
    points/<key>/result.json   one finished packing point (run/ and analysis/ beside it)
    collisions/<key>/result.json  one finished collision probe (per setting, seeds aside)
    study.csv, study.md, pareto.png   the tables and the figure (study_report)

A key hashes the case text, the varied values, the engine and the task kind, so a rerun
reuses every folder whose result.json is complete and only computes what is missing.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from contactnet.case import Case
from contactnet.errors import ContactnetError
from contactnet.engines.run_folder import write_json_atomic
from contactnet.study.grid import (Axis, Point, apply_point, expand_grid, point_key, point_label, reference_setting,
                         setting_of)

RESULT_JSON = "result.json"
STUDY_JSON = "study.json"
RESULT_VERSION = 1
# Bootstrap resamples of the analysis: its map noise is not used by the study (seeds are).
ANALYSIS_BOOTSTRAP = 10


@dataclass(frozen=True)
class Task:
    """One unit of work: a packing run of a grid point, or a collision probe of a setting."""

    kind: str             # "packing" | "collision"
    point: Point
    key: str
    folder: Path


def plan_tasks(case: Case, axes: list[Axis], out_dir: Path, engine: str) -> list[Task]:
    """Every packing point of the grid, plus one collision probe per setting (seeds share it)."""
    text = case.text or repr(case)
    tasks: list[Task] = []
    settings: list[Point] = []
    for point in expand_grid(axes):
        key = point_key(text, point, engine, "packing")
        tasks.append(Task("packing", point, key, out_dir / "points" / key))
        s = setting_of(point)
        if s not in settings:
            settings.append(s)
    for s in settings:
        key = point_key(text, s, engine, "collision")
        tasks.append(Task("collision", s, key, out_dir / "collisions" / key))
    return tasks


def load_result(task: Task) -> dict | None:
    """The finished result of a task, or None when its folder holds no complete one."""
    path = task.folder / RESULT_JSON
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if data.get("key") != task.key or data.get("version") != RESULT_VERSION:
        return None
    return data


def _base_result(task: Task, case: Case) -> dict:
    pc = apply_point(case, task.point)
    params = pc.params
    return {"version": RESULT_VERSION, "key": task.key, "kind": task.kind, "point": task.point,
            "label": point_label(task.point), "above_limit": pc.above_limit, "notes": list(pc.notes),
            "damping_factor": pc.damping_factor, "timestep": params.timestep,
            "timestep_rayleigh_fraction": params.timestep_rayleigh_fraction,
            "timestep_limit_fraction": params.timestep_limit.limit / params.rayleigh_time,
            "rayleigh_time": params.rayleigh_time, "impact_speed": params.impact_speed}, pc


def _run_packing(task: Task, case: Case, engine: str) -> dict:
    from contactnet.analysis.pipeline import analyze_run
    from contactnet.engines import run_case

    result, pc = _base_result(task, case)
    run_dir, analysis_dir = task.folder / "run", task.folder / "analysis"
    t0 = time.perf_counter()
    try:
        record = run_case(pc.case, run_dir, engine=engine, np=1, force=True, progress=False,
                          check_timestep=False)
    except ContactnetError as exc:
        # a deterministic failure (an unstable step blowing up) is a result too: keep it
        result.update(status="failed", message=exc.what, wall_time=time.perf_counter() - t0)
        return result
    wall = record.wall_time if record.wall_time is not None else time.perf_counter() - t0
    n = record.particles_final or 0
    steps = record.steps or 0
    result.update(status=record.status, message=record.message, wall_time=wall, steps=steps,
                  simulated_time=record.simulated_time, n_particles=n,
                  atom_steps_per_s=n * steps / wall if wall > 0 else None)
    # The run records the case file's text, not this point's scaled material: hand the
    # analysis the law the point ran with. Figures and a large bootstrap are not needed here.
    analysis = analyze_run(run_dir, out_dir=analysis_dir, law=pc.params.pair,
                           material=pc.case.particles.material, figures=False, bootstrap=ANALYSIS_BOOTSTRAP,
                           progress=lambda _msg: None)
    summary = analysis.summary
    forces = np.asarray(analysis.contacts.normal_force, float)
    result["summary"] = {k: summary.get(k) for k in ("n_particles", "n_contacts", "coordination_number",
                                                     "packing_fraction_core", "equator_fraction")}
    result["summary"]["mean_force"] = float(np.nanmean(forces)) if np.isfinite(forces).any() else None
    result["summary"]["force_source"] = analysis.contacts.force_source
    result["maps"] = str((analysis_dir / "maps.npz").relative_to(task.folder))
    return result


def _run_collision(task: Task, case: Case, engine: str) -> dict:
    from contactnet.study.collision import measure_collision

    result, pc = _base_result(task, case)
    t0 = time.perf_counter()
    try:
        m = measure_collision(pc.case, task.folder, engine)
    except ContactnetError as exc:
        result.update(status="failed", message=exc.what, wall_time=time.perf_counter() - t0)
        return result
    result.update(status="ok", wall_time=m.wall_time, collision=m.to_dict())
    return result


def run_task(task: Task, case: Case, engine: str) -> dict:
    """Compute one task and write its result.json atomically (the resume marker)."""
    task.folder.mkdir(parents=True, exist_ok=True)
    result = (_run_packing if task.kind == "packing" else _run_collision)(task, case, engine)
    write_json_atomic(task.folder / RESULT_JSON, result)
    return result


def default_jobs(engine: str) -> int:
    """One engine process per core."""
    return max(1, os.cpu_count() or 1)


def run_study(case: Case, axes: list[Axis], out_dir: Path, *, engine: str = "liggghts",
              jobs: int | None = None, progress: bool = True) -> list[dict]:
    """Run (or resume) a study and return every task's result, packing points first.

    Finished tasks are loaded, the others run in a pool of `jobs` processes (one engine
    each); the tables and the figure are then written by study_report.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = plan_tasks(case, axes, out_dir, engine)
    write_json_atomic(out_dir / STUDY_JSON, {
        "case": case.name, "case_file": str(case.source) if case.source else None, "engine": engine,
        "axes": {a.name: list(a.values) for a in axes}, "reference": reference_setting(axes),
        "tasks": [{"kind": t.kind, "point": t.point, "key": t.key} for t in tasks]})
    results: dict[str, dict] = {}
    todo = []
    for t in tasks:
        done = load_result(t)
        if done is None:
            todo.append(t)
        else:
            results[t.key] = done
    if progress:
        print(f"study {case.name}: {len(tasks)} tasks, {len(tasks) - len(todo)} reused, "
              f"{len(todo)} to run with {jobs or default_jobs(engine)} jobs", file=sys.stderr)
    # collision probes are short: run them last so the long packing runs start first
    todo.sort(key=lambda t: t.kind != "packing")
    if not todo:
        return [results[t.key] for t in tasks]
    with ProcessPoolExecutor(max_workers=jobs or default_jobs(engine)) as pool:
        futures = {pool.submit(run_task, t, case, engine): t for t in todo}
        for i, fut in enumerate(as_completed(futures), 1):
            t = futures[fut]
            results[t.key] = fut.result()
            if progress:
                r = results[t.key]
                print(f"  [{i}/{len(todo)}] {t.kind} {point_label(t.point)}: {r.get('status')} "
                      f"in {r.get('wall_time', 0):.1f} s", file=sys.stderr)
    return [results[t.key] for t in tasks]


def results_of_kind(results: list[dict], kind: str) -> list[dict]:
    return [r for r in results if r.get("kind") == kind]


def find_setting(results: list[dict], setting: Point) -> dict | None:
    """The collision result of a setting (its point equals the setting)."""
    for r in results_of_kind(results, "collision"):
        if r["point"] == setting:
            return r
    return None


def point_value(result: dict, *path: str) -> Any:
    """A nested value of a result dict, or None when any part is missing."""
    value: Any = result
    for p in path:
        if not isinstance(value, dict) or value.get(p) is None:
            return None
        value = value[p]
    return value
