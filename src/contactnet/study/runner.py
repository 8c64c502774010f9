"""What accuracy costs in time: run a case over a grid of numerical settings, in parallel and
resumable, and measure each point's cost and its error against the most accurate point.

Layout of a study folder:
    study.json                 the plan: case, its hash and normalised content, axes, engine, reference
    points/<key>/result.json   one finished packing point (run/ and analysis/ beside it)
    collisions/<key>/result.json  one finished collision probe (per setting, seeds aside)
    study.csv, study.md, pareto.png   the tables and the figure (study_report)

A key hashes the case's fingerprint (case_hash: its content, not its name or spelling), the
varied values, the engine and the task kind, so a rerun reuses every folder whose result.json
is complete and only computes what is missing. When the case changed since the last run in the
folder, one line says what (`particles.friction 0.3 → 0.9`) and its points are redone, or the
study is refused with `no_rerun`. Only run outcomes are kept (settled, time limit, a failed
run); a set-up failure (SetupError: no LIGGGHTS, disk full) writes no result.json and is
retried by the next run.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from contactnet.analysis.provenance import of_run
from contactnet.case import Case
from contactnet.case.fingerprint import case_hash, differences, normalised_case
from contactnet.errors import ContactnetError, SetupError
from contactnet.engines.executors import Calls, Executor, LocalExecutor
from contactnet.engines.pool import RESUME
from contactnet.engines.run_folder import write_json_atomic
from contactnet.study.grid import (Axis, Point, apply_point, expand_grid, point_key, point_label, reference_setting,
                                  setting_of)
from contactnet.study.results import (FAILED, RESULT_VERSION, SETUP_FAILED, CollisionErrors, PackingSummary,
                                     TaskResult)
from contactnet.study.staleness import stale_because

RESULT_JSON = "result.json"
STUDY_JSON = "study.json"
# where an executor other than the local pool keeps what it submitted (Slurm job ids, logs)
EXECUTOR_DIR = "slurm"
# Bootstrap resamples of the analysis: its map noise is not used by the study (seeds are).
ANALYSIS_BOOTSTRAP = 10

__all__ = ["RESULT_JSON", "RESULT_VERSION", "STUDY_JSON", "Task", "TaskResult", "plan_tasks", "load_result",
           "run_task", "run_study", "changed_since_last_run", "failed_tasks"]


@dataclass(frozen=True)
class Task:
    """One unit of work: a packing run of a grid point, or a collision probe of a setting."""

    kind: str             # "packing" | "collision"
    point: Point
    key: str
    folder: Path


def plan_tasks(case: Case, axes: list[Axis], out_dir: Path, engine: str) -> list[Task]:
    """Every packing point of the grid, plus one collision probe per setting (seeds share it)."""
    fingerprint = case_hash(case)
    tasks: list[Task] = []
    settings: list[Point] = []
    for point in expand_grid(axes):
        key = point_key(fingerprint, point, engine, "packing")
        tasks.append(Task("packing", point, key, out_dir / "points" / key))
        s = setting_of(point)
        if s not in settings:
            settings.append(s)
    for s in settings:
        key = point_key(fingerprint, s, engine, "collision")
        tasks.append(Task("collision", s, key, out_dir / "collisions" / key))
    return tasks


def load_result(task: Task) -> TaskResult | None:
    """The finished result of a task, or None when its folder holds no complete one (or one
    of another fingerprint, or a set-up failure, which is retried)."""
    path = task.folder / RESULT_JSON
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or data.get("key") != task.key or data.get("version") != RESULT_VERSION:
        return None
    if data.get("status") == SETUP_FAILED:
        return None
    try:
        return TaskResult.from_json(data)
    except TypeError:           # a result.json without the fields of a finished task
        return None


def _base_result(task: Task, case: Case) -> tuple[TaskResult, Any]:
    pc = apply_point(case, task.point)
    params = pc.params
    result = TaskResult(key=task.key, kind=task.kind, point=task.point, label=point_label(task.point),
                        above_limit=pc.above_limit, notes=list(pc.notes), damping_factor=pc.damping_factor,
                        timestep=params.timestep, timestep_rayleigh_fraction=params.timestep_rayleigh_fraction,
                        timestep_limit_fraction=params.timestep_limit.limit / params.rayleigh_time,
                        rayleigh_time=params.rayleigh_time, impact_speed=params.impact_speed)
    return result, pc


def _failure(result: TaskResult, exc: ContactnetError, t0: float) -> TaskResult:
    """A failed task: a set-up failure (retried next time) or a run outcome (kept)."""
    result.status = SETUP_FAILED if isinstance(exc, SetupError) else FAILED
    result.message = exc.what
    result.wall_time = time.perf_counter() - t0
    return result


def _run_packing(task: Task, case: Case, engine: str) -> TaskResult:
    from contactnet.analysis.pipeline import analyze_run
    from contactnet.engines import run_case

    result, pc = _base_result(task, case)
    run_dir, analysis_dir = task.folder / "run", task.folder / "analysis"
    t0 = time.perf_counter()
    try:
        record = run_case(pc.case, run_dir, engine=engine, np=1, force=True, progress=False,
                          check_timestep=False)
    except ContactnetError as exc:
        # a deterministic failure (an unstable step blowing up) is a result too: keep it;
        # a set-up failure is not (the next run retries it)
        return _failure(result, exc, t0)
    wall = record.wall_time if record.wall_time is not None else time.perf_counter() - t0
    n = record.particles_final or 0
    steps = record.steps or 0
    result.status, result.message, result.wall_time, result.steps = record.status, record.message, wall, steps
    result.simulated_time, result.n_particles = record.simulated_time, n
    result.atom_steps_per_s = n * steps / wall if wall > 0 else None
    made_by = of_run(run_dir, record)
    # the hash of what this point ran (its scaled material, its seed), not of the case file
    result.provenance = {**made_by.to_json(), "case_hash": case_hash(pc.case), "case_hash_from": "point case"}
    # The run records the case file's text, not this point's scaled material: hand the
    # analysis the law the point ran with. Figures and a large bootstrap are not needed here.
    analysis = analyze_run(run_dir, out_dir=analysis_dir, law=pc.params.pair,
                           material=pc.case.particles.material, figures=False, bootstrap=ANALYSIS_BOOTSTRAP,
                           progress=lambda _msg: None)
    summary = analysis.summary
    forces = np.asarray(analysis.contacts.normal_force, float)
    result.summary = PackingSummary(
        n_particles=summary.get("n_particles"), n_contacts=summary.get("n_contacts"),
        coordination_number=summary.get("coordination_number"),
        packing_fraction_core=summary.get("packing_fraction_core"), equator_fraction=summary.get("equator_fraction"),
        mean_force=float(np.nanmean(forces)) if np.isfinite(forces).any() else None,
        force_source=analysis.contacts.force_source)
    result.maps = str((analysis_dir / "maps.npz").relative_to(task.folder))
    return result


def _run_collision(task: Task, case: Case, engine: str) -> TaskResult:
    from contactnet import __version__
    from contactnet.study.collision import measure_collision

    result, pc = _base_result(task, case)
    t0 = time.perf_counter()
    try:
        m = measure_collision(pc.case, task.folder, engine)
    except ContactnetError as exc:
        return _failure(result, exc, t0)
    result.status, result.wall_time = "ok", m.wall_time
    result.collision = CollisionErrors.from_json(m.to_dict())
    result.provenance = {"source": str(task.folder), "engine": engine, "case_name": pc.case.name,
                         "case_hash": case_hash(pc.case), "case_hash_from": "point case",
                         "contactnet_version": __version__}
    return result


def run_task(task: Task, case: Case, engine: str) -> TaskResult:
    """Compute one task and write its result.json atomically (the resume marker). A set-up
    failure writes it too, marked setup_failed, which load_result never takes as finished."""
    task.folder.mkdir(parents=True, exist_ok=True)
    result = (_run_packing if task.kind == "packing" else _run_collision)(task, case, engine)
    write_json_atomic(task.folder / RESULT_JSON, result.to_json())
    return result


def _plan_record(case: Case, axes: list[Axis], engine: str, tasks: list[Task]) -> dict[str, Any]:
    return {"case": case.name, "case_file": str(case.source) if case.source else None, "engine": engine,
            "case_hash": case_hash(case), "case_content": normalised_case(case),
            "axes": {a.name: list(a.values) for a in axes}, "reference": reference_setting(axes),
            "tasks": [{"kind": t.kind, "point": t.point, "key": t.key} for t in tasks]}


def changed_since_last_run(out_dir: Path, case: Case, engine: str) -> list[str]:
    """What differs between this study's case and engine and those of the last run in the
    folder (from its study.json), one line each; [] for a new folder or the same fingerprint."""
    try:
        last = json.loads((Path(out_dir) / STUDY_JSON).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return []
    if not isinstance(last, dict):
        return []
    lines: list[str] = []
    if last.get("case_hash") != case_hash(case):
        old = last.get("case_content")
        lines = differences(old, normalised_case(case)) if isinstance(old, dict) else []
        lines = lines or [f"case hash {last.get('case_hash') or '(not recorded)'} → {case_hash(case)}"]
    if last.get("engine") != engine:
        lines.append(f"engine {last.get('engine')} → {engine}")
    return lines


def failed_tasks(results: list[TaskResult]) -> list[str]:
    """'kind label: message' of every task that failed (a run outcome or a set-up failure)."""
    return [f"{r.kind} {r.label}: {r.status}: {r.message}" for r in results if r.failed]


def default_jobs(engine: str) -> int:
    """One engine process per core."""
    return max(1, os.cpu_count() or 1)


def run_study(case: Case, axes: list[Axis], out_dir: Path, *, engine: str = "liggghts",
              jobs: int | None = None, progress: bool = True, no_rerun: bool = False,
              executor: Executor | None = None) -> list[TaskResult]:
    """Run (or resume) a study and return every task's result, packing points first.

    Finished tasks of the same fingerprint are loaded, the others run in a pool of `jobs`
    processes (one engine each), or wherever `executor` sends them (a Slurm job array); the
    tables and the figure are then written by study_report.
    When the case or engine changed since the last run in the folder, a line says what and the
    points are redone, or, with no_rerun, the study is refused before anything runs.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = plan_tasks(case, axes, out_dir, engine)
    changed = changed_since_last_run(out_dir, case, engine)
    if changed and no_rerun:
        raise ContactnetError("--no-rerun: the study in this folder was run with another case or engine ("
                              + "; ".join(changed) + ")", str(out_dir / STUDY_JSON),
                              "drop --no-rerun to redo its points, or give another -o folder")
    if changed:
        print(f"study {case.name}: the points of the last run in {out_dir} are not reused: "
              + "; ".join(changed), file=sys.stderr)
    write_json_atomic(out_dir / STUDY_JSON, _plan_record(case, axes, engine, tasks))
    results: dict[str, TaskResult] = {}
    todo = []
    stale: list[str] = []
    for t in tasks:
        done = load_result(t)
        reasons = stale_because(t.kind, t.point, t.folder, case, engine) if done is not None else []
        if done is None or reasons:
            todo.append(t)
            stale += [f"{t.kind} {point_label(t.point)}: " + "; ".join(reasons)] if reasons else []
        else:
            results[t.key] = done
    if stale:
        # always said: a user must know why finished points cost time again
        print(f"study {case.name}: {len(stale)} finished task(s) are run again, made by another code or "
              f"engine than would make them now:\n  " + "\n  ".join(stale[:5])
              + (f"\n  ... and {len(stale) - 5} more" if len(stale) > 5 else ""), file=sys.stderr)
    executor = executor or LocalExecutor()
    if progress:
        where = f"{jobs or default_jobs(engine)} jobs" if executor.name == "local" else f"executor {executor.name}"
        print(f"study {case.name}: {len(tasks)} tasks, {len(tasks) - len(todo)} reused, "
              f"{len(todo)} to run with {where}", file=sys.stderr)
    # collision probes are short: run them last so the long packing runs start first
    todo.sort(key=lambda t: t.kind != "packing")
    if not todo:
        return [results[t.key] for t in tasks]
    finished = 0

    def show(index: int, result: TaskResult) -> None:
        nonlocal finished
        finished += 1
        results[result.key] = result
        if progress:
            t = todo[index]
            print(f"  [{finished}/{len(todo)}] {t.kind} {point_label(t.point)}: {result.status} "
                  f"in {result.wall_time or 0:.1f} s", file=sys.stderr)

    # Ctrl-C, SIGTERM or SIGHUP stop every point at once; result.json is written only by a
    # finished point, so the next run resumes from the others
    calls = Calls(run_task, [(t, case, engine) for t in todo], [f"{t.kind} {point_label(t.point)}" for t in todo],
                  [t.key for t in todo], what=f"study {case.name}", where=str(out_dir), fix=RESUME,
                  state_dir=out_dir / EXECUTOR_DIR)
    executor.run(calls, jobs=jobs or default_jobs(engine), on_result=show)
    return [results[t.key] for t in tasks]


def results_of_kind(results: list[TaskResult], kind: str) -> list[TaskResult]:
    return [r for r in results if r.kind == kind]


def find_setting(results: list[TaskResult], setting: Point) -> TaskResult | None:
    """The collision result of a setting (its point equals the setting)."""
    for r in results_of_kind(results, "collision"):
        if r.point == setting:
            return r
    return None
