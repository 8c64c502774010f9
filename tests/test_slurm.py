"""On a real Slurm (the one-node cluster of .ci/slurm-up): a smoke study and a one-case smoke
reproduction submitted as job arrays give what the local pool gives; a task killed with
scancel is the only point the next invocation runs again; --detach returns and a later
invocation collects; Ctrl-C while waiting leaves the tasks running, and they are collected
later; an --emit-sbatch script submitted by hand with sbatch does the work.
About 100 s on two idle cores, most of it the LIGGGHTS runs; the Slurm overhead per array is a
few seconds (README, "On a cluster").

Cases are the 60-sphere smoke cuboid of test_study_engines (seconds per point on LIGGGHTS).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from test_study_engines import SMALL_CASE

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.slurm, pytest.mark.liggghts, pytest.mark.slow, pytest.mark.usefixtures("slurm_cluster")]

SEEDS = "15485863,32452843,49979687,67867967"
# study.csv columns measured in wall-clock time: they differ between any two runs
TIMING = ["wall_time_s", "atom_steps_per_s", "collision_wall_time_s"]


def cli(*args: str, cwd: Path, wait: bool = True):
    """The CLI in a subprocess of this checkout: its CompletedProcess, or the running Popen."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    command = [sys.executable, "-m", "contactnet.cli", *args]
    if not wait:
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd, env=env)
    return subprocess.run(command, capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def study_args(case: Path, out: Path, *extra: str, quiet: bool = True) -> list[str]:
    # four packing points (seeds) and the one collision probe of their setting
    return ["study", str(case), "--vary", f"seed={SEEDS}", "--engine", "liggghts", "-o", str(out),
            *(["--quiet"] if quiet else []), *extra]


def comparable(study_csv: Path) -> pd.DataFrame:
    """study.csv without its timings, by point key (the fingerprint of the point)."""
    return pd.read_csv(study_csv).drop(columns=TIMING).set_index("key").sort_index()


def jobs_of(state_dir: Path) -> dict:
    return json.loads((state_dir / "jobs.json").read_text())["tasks"]


def running_task(tasks: dict, timeout: float = 60.0) -> dict:
    """The first of `tasks` (jobs.json entries) that Slurm shows RUNNING."""
    by_id = {t["job_id"]: t for t in tasks.values()}
    array = next(iter(by_id)).split("_")[0]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        out = subprocess.run(["squeue", "-h", "-r", "-j", array, "-o", "%i %T"], capture_output=True, text=True).stdout
        running = [job for job, state in (line.split() for line in out.splitlines()) if state == "RUNNING"]
        if running and running[0] in by_id:
            return by_id[running[0]]
        time.sleep(0.2)
    raise AssertionError(f"no task of job {array} started within {timeout} s")


@pytest.fixture(scope="module")
def small_case(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("slurm_case")
    path = folder / "cuboid_in_volume.toml"
    path.write_text(SMALL_CASE)
    return path


@pytest.fixture(scope="module")
def local_study(small_case) -> pd.DataFrame:
    out = small_case.parent / "local"
    done = cli(*study_args(small_case, out, "--jobs", "2"), cwd=small_case.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    return comparable(out / "study.csv")


def test_study_detached_one_task_cancelled_then_collected_equals_local(small_case, request):
    out = small_case.parent / "slurm_study"
    args = study_args(small_case, out, "--executor", "slurm")
    first = cli(*args, "--detach", cwd=small_case.parent)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "run the same command again" in first.stderr
    tasks = jobs_of(out / "slurm")
    assert len(tasks) == 5          # 4 packing points + 1 collision probe, one array
    assert len({t["job_id"].split("_")[0] for t in tasks.values()}) == 1
    # kill a running task, as a user's scancel or a pre-emption would
    victim = running_task(tasks)
    subprocess.run(["scancel", victim["job_id"]], check=True)
    # the local reference runs while the detached array works on (it returned at once)
    local_study = request.getfixturevalue("local_study")
    second = cli(*args, cwd=small_case.parent)
    assert second.returncode == 0, second.stderr[-3000:]
    # the cancelled point is named with its Slurm state and log, and it alone is submitted again
    line = next(line for line in second.stderr.splitlines()
                if f"{victim['label']}: Slurm task {victim['job_id']} of an earlier invocation" in line)
    assert "CANCELLED" in line and victim["stderr"] in line and line.endswith("submitting it again")
    assert "submitted 1 point(s)" in second.stderr
    pd.testing.assert_frame_equal(comparable(out / "study.csv"), local_study)
    # a third invocation finds every point finished: nothing is submitted
    third = cli(*study_args(small_case, out, "--executor", "slurm", quiet=False), cwd=small_case.parent)
    assert third.returncode == 0 and "submitted" not in third.stderr
    assert "5 tasks, 5 reused, 0 to run" in third.stderr


CTRL_C_SCRIPT = """
import sys, time
from pathlib import Path
from contactnet.engines.executors import Calls
from contactnet.engines.executors.slurm import SlurmExecutor
calls = Calls(time.sleep, [(4,), (4,)], ["nap 1", "nap 2"], ["k1", "k2"], what="two naps", where=sys.argv[1],
              fix="run again", state_dir=Path(sys.argv[1]))
try:
    print(SlurmExecutor(progress=False, poll_s=0.2).run(calls))
except KeyboardInterrupt as exc:      # as the CLI prints it
    print(exc.report(), file=sys.stderr)
    sys.exit(2)
"""


def test_ctrl_c_while_waiting_leaves_the_tasks_running_and_they_are_collected(tmp_path):
    # two calls of a few seconds each: the point is the executor's wait, not a DEM run
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    command = [sys.executable, "-c", CTRL_C_SCRIPT, str(tmp_path)]
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "jobs.json").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "keep running on Slurm" in err and "run the same command again to collect them" in err, err[-3000:]
    assert "nap 1" in err and "scancel" in err
    # not cancelled: squeue still knows the tasks, and the next invocation waits for them
    ids = [t["job_id"] for t in jobs_of(tmp_path).values()]
    states = subprocess.run(["squeue", "-h", "-r", "-t", "all", "-o", "%T", "-j", ids[0].split("_")[0]],
                            capture_output=True, text=True).stdout.split()
    assert len(states) == 2 and "CANCELLED" not in states
    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stdout.strip() == "[None, None]" and "submitted" not in again.stderr


def test_emitted_sbatch_script_submitted_by_hand_does_the_work(small_case, local_study):
    out = small_case.parent / "emitted"
    script_dir = small_case.parent / "script"
    # one seed: its packing point and the collision probe have the keys they have in local_study
    args = ["study", str(small_case), "--vary", f"seed={SEEDS.split(',')[0]}", "--engine", "liggghts",
            "-o", str(out)]
    emitted = cli(*args, "--emit-sbatch", str(script_dir), cwd=small_case.parent)
    assert emitted.returncode == 0, emitted.stderr[-3000:]
    lines = (script_dir / "tasks.tsv").read_text().splitlines()
    assert [line.split("\t")[0] for line in lines] == ["0", "1"]
    assert not list(out.glob("*/*/result.json"))        # nothing ran: the script was only written
    # as a user would: sbatch (--wait blocks until the whole array has ended)
    done = subprocess.run(["sbatch", "--wait", str(script_dir / "contactnet.sbatch")], capture_output=True,
                          text=True, cwd=small_case.parent, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr + "".join(
        p.read_text() for p in (script_dir / "logs").glob("*.out"))
    collected = cli(*args, cwd=small_case.parent)
    assert collected.returncode == 0, collected.stderr[-3000:]
    # every point was done by the hand-submitted array: nothing runs here
    assert "2 tasks, 2 reused, 0 to run" in collected.stderr
    rows = comparable(out / "study.csv")
    pd.testing.assert_frame_equal(rows, local_study.loc[rows.index], check_like=True)


def test_one_case_paper_on_slurm_equals_local(small_case):
    def paper(out: Path, *extra: str) -> subprocess.Popen:
        return cli("paper", "--cases", str(small_case.parent), "--seeds", "1", "--modulus-case", "none",
                   "--engine", "liggghts", "-o", str(out), "--quiet", *extra, cwd=small_case.parent, wait=False)

    def claims(proc: subprocess.Popen, out: Path) -> tuple[dict, str]:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-3000:]
        return json.loads((out / "claims.json").read_text()), err

    # side by side: the report and figures of each take longer than its one 60-sphere run
    runs = {name: (paper(small_case.parent / name, *extra), small_case.parent / name)
            for name, extra in (("paper_local", ()), ("paper_slurm", ("--executor", "slurm")))}
    (local, _), (slurm, err) = (claims(*runs[name]) for name in ("paper_local", "paper_slurm"))
    assert "submitted 1 point(s) as Slurm job array" in err          # the seed did run on Slurm
    assert slurm["report_cases"] == local["report_cases"]        # same cases, same fingerprints
    assert slurm["claims"] == local["claims"]
    for a, b in zip(local["runs"], slurm["runs"], strict=True):
        for sa, sb in zip(a["runs"], b["runs"], strict=True):
            assert sa["status"] == sb["status"] == "settled"
            for key in ("seed", "measures", "bootstrap_sigma", "n_contacts", "run_measures"):
                assert sa[key] == sb[key], key
            assert sa["provenance"]["case_hash"] == sb["provenance"]["case_hash"]


def test_one_run_on_slurm_prints_what_a_local_run_prints(small_case):
    out = small_case.parent / "one_run"
    done = cli("run", str(small_case), "-o", str(out), "--engine", "liggghts", "--no-analyze", "--executor", "slurm",
               cwd=small_case.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "settled after" in done.stdout and str(out) in done.stdout
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "settled" and record["engine"] == "liggghts"
    assert (out.parent / "one_run.slurm" / "jobs.json").exists()


def test_a_point_that_fails_on_slurm_is_named_and_the_others_are_kept(tmp_path):
    import operator

    from contactnet.engines.executors import Calls, Incomplete
    from contactnet.engines.executors.slurm import SlurmExecutor

    # 6 / 3 returns, 1 / 0 raises in its task: a bug of one point, not of the array
    calls = Calls(operator.truediv, [(6, 3), (1, 0)], ["good point", "bad point"], ["g", "b"], what="two divisions",
                  where=str(tmp_path), fix="again", state_dir=tmp_path / "state")
    seen = {}
    with pytest.raises(Incomplete) as info:
        SlurmExecutor(progress=False, poll_s=0.2).run(calls, on_result=lambda i, r: seen.update({i: r}))
    assert seen == {0: 2.0}
    assert "1 of 2 point(s) did not finish on Slurm" in info.value.what
    assert "bad point: ZeroDivisionError: division by zero; log " in info.value.what
    assert "good point" not in info.value.what
    # one call alone: its own error, with the task's traceback as the cause
    one = Calls(operator.truediv, [(1, 0)], ["bad point"], ["b"], what="one division", where=str(tmp_path), fix="again",
                state_dir=tmp_path / "one")
    with pytest.raises(ZeroDivisionError) as info:
        SlurmExecutor(progress=False, poll_s=0.2).run(one)
    cause = str(info.value.__cause__)
    assert cause.startswith("Traceback") and "ZeroDivisionError: division by zero" in cause


def test_time_limit_warning_interrupts_the_point_and_it_is_reported(tmp_path):
    from contactnet.engines.executors import Calls, Incomplete
    from contactnet.engines.executors.slurm import SlurmExecutor

    # Slurm's warning before a time limit is SIGUSR2 (submitit's --signal=USR2@90); sent by hand here
    calls = Calls(time.sleep, [(30,)], ["long point"], ["long"], what="a long nap", where=str(tmp_path), fix="again",
                  state_dir=tmp_path)
    executor = SlurmExecutor(progress=False, poll_s=0.2)

    def warn() -> None:
        task = running_task_when_recorded(tmp_path)
        # as Slurm sends it (--signal=B:USR2@90): to the batch shell, which the call's python replaced
        subprocess.run(["scancel", "--batch", "--signal=USR2", task], check=True)

    thread = threading.Thread(target=warn)
    thread.start()
    with pytest.raises(Incomplete) as info:
        executor.run(calls)
    thread.join()
    assert "long point: interrupted by SIGUSR2 (Slurm's warning before the time limit, or a pre-emption)" \
        in info.value.what


def running_task_when_recorded(state_dir: Path, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while not (state_dir / "jobs.json").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    task = running_task(jobs_of(state_dir))
    # the call starts a moment after Slurm calls the task running (the interpreter's imports)
    time.sleep(8.0)
    return task["job_id"]


def test_np_2_inside_a_slurm_task_runs_liggghts_on_the_allocation(small_case):
    out = small_case.parent / "np2"
    done = cli("run", str(small_case), "-o", str(out), "--engine", "liggghts", "--np", "2", "--no-analyze",
               "--executor", "slurm", cwd=small_case.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "settled" and record["extra"]["np"] == 2 and record["extra"]["launch"] == "mpirun"
    assert record["command"][1:3] == ["-np", "2"] and record["command"][0].endswith("mpirun")
    # the job asked the allocation for the two ranks
    script = next((out.parent / "np2.slurm" / "logs").glob("*/*_submission.sh")).read_text()
    assert "#SBATCH --ntasks=2" in script.splitlines()
