"""The cost of the Slurm path: the smoke study of tests/test_slurm.py (four 60-sphere LIGGGHTS
packing points and one collision probe) run with `--executor local --jobs 2` and with
`--executor slurm`, interleaved, each in a fresh folder; wall time from the command's start to
its last result. For the Slurm runs, each array task's SubmitTime, StartTime and EndTime
(scontrol, 1 s resolution) split the overhead into the scheduler's queue wait and the rest
(python start-up and unpickling in each task, our poll interval).

    PYTHONPATH=src python benchmarks/bench_slurm_overhead.py [repeats]

Needs a Slurm cluster that answers (.ci/slurm-up) with at least 2 CPUs, and LIGGGHTS.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_study_engines import SMALL_CASE  # noqa: E402

SEEDS = "15485863,32452843,49979687,67867967"


def study(case: Path, out: Path, *extra: str) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "study", str(case), "--vary", f"seed={SEEDS}",
                           "--engine", "liggghts", "-o", str(out), "--quiet", *extra],
                          capture_output=True, text=True, env=env, cwd=case.parent)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(done.stderr[-3000:])
    return wall


def task_times(out: Path) -> list[dict[str, float]]:
    """Queue wait (start - submit) and run time (end - start) of every array task of the study."""
    logs = out / "slurm" / "logs"
    times = []
    # one folder per array task ('72_3'); the array's own ('72') and submitit's hidden files aside
    for folder in sorted(p for p in logs.iterdir() if "_" in p.name and not p.name.startswith(".")):
        text = subprocess.run(["scontrol", "show", "job", folder.name], capture_output=True, text=True).stdout
        fields = dict(item.split("=", 1) for item in text.split() if "=" in item)
        if not all(k in fields for k in ("SubmitTime", "StartTime", "EndTime")):
            print(f"no times for {folder.name}: {text.strip()[:200]!r}", file=sys.stderr)
            continue
        stamp = {k: datetime.fromisoformat(fields[k]).timestamp() for k in ("SubmitTime", "StartTime", "EndTime")}
        times.append({"queued_s": stamp["StartTime"] - stamp["SubmitTime"], "ran_s": stamp["EndTime"] - stamp["StartTime"],
                      "start": stamp["StartTime"], "end": stamp["EndTime"]})
    # a task that waited for a CPU: how long after the last task that ended before it did it start
    # (the scheduler's reaction to a freed CPU; 1 s resolution)
    for t in times:
        ended = [o["end"] for o in times if o is not t and o["end"] <= t["start"]]
        t["after_free_s"] = t["start"] - max(ended) if ended and t["queued_s"] > 0 else None
    return times


def main(repeats: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "cuboid_in_volume.toml"
        case.write_text(SMALL_CASE)
        walls: dict[str, list[float]] = {"local": [], "slurm": []}
        tasks: list[dict[str, float]] = []
        for r in range(repeats):
            walls["local"].append(study(case, Path(tmp) / f"local{r}", "--jobs", "2"))
            walls["slurm"].append(study(case, Path(tmp) / f"slurm{r}", "--executor", "slurm"))
            tasks += task_times(Path(tmp) / f"slurm{r}")
        local, slurm = statistics.median(walls["local"]), statistics.median(walls["slurm"])
        print(json.dumps({"repeats": repeats, "local_s": walls["local"], "slurm_s": walls["slurm"],
                          "median_local_s": local, "median_slurm_s": slurm, "overhead_s": slurm - local,
                          "ratio": slurm / local,
                          "task_queue_wait_s": statistics.median(t["queued_s"] for t in tasks),
                          "task_queue_wait_max_s": max(t["queued_s"] for t in tasks),
                          "task_run_s_median": statistics.median(t["ran_s"] for t in tasks),
                          "first_tasks_start_after_submit_s": min(t["queued_s"] for t in tasks),
                          "start_after_a_cpu_freed_s": [t["after_free_s"] for t in tasks if t["after_free_s"] is not None],
                          "python_imports_s": import_time()}, indent=2))


def import_time() -> float:
    """What each Slurm task pays before its point runs and a forked local worker does not:
    a fresh interpreter importing the study's runner and the analysis (median of 3)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import contactnet.study.runner, contactnet.analysis.pipeline, submitit"],
                       env=env, check=True)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
