"""The executor layer without a cluster: the [cluster] options and their located errors, the
sbatch options a job array asks for, the emitted job-array script and its call files (run here
as a Slurm task would run them), the launch profiles inside an allocation and with a hostfile,
and the faults a user meets first (no Slurm, a bad [cluster] key, --detach without Slurm)."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from contactnet.engines.executors import Calls, Detached, LocalExecutor
from contactnet.engines.executors.call_file import result_path
from contactnet.engines.executors.cluster_config import cluster_options, parse_time_limit, read_cluster_config
from contactnet.engines.executors.sbatch_script import SCRIPT, TASKS, SbatchScriptExecutor
from contactnet.engines.executors.slurm import sbatch_parameters
from contactnet.engines.launch import Mpirun, Serial, Srun, default_profile
from contactnet.errors import ContactnetError, SetupError

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases" / "smoke" / "cuboid_in_volume.toml"


def _calls(fn, args, state_dir: Path) -> Calls:
    return Calls(fn, args, [f"point {i}" for i in range(len(args))], [f"key{i}" for i in range(len(args))],
                 what="test", where=str(state_dir), fix="again", state_dir=state_dir)


@pytest.mark.parametrize("text, minutes", [("90", 90), ("1:30:00", 90), ("2-00:00:00", 2880), ("5:30", 6),
                                           ("1-2", 1560), ("0:0:59", 1)])
def test_slurm_time_formats_in_minutes(text, minutes):
    # sbatch --time's forms: M, M:S, H:M:S, D-H, D-H:M:S; seconds round up to a whole minute
    assert parse_time_limit(text, "--time-limit") == minutes


def test_cluster_table_read_and_command_line_wins(tmp_path):
    config = tmp_path / "cluster.toml"
    config.write_text('[cluster]\npartition = "long"\ntime_limit = "2:00:00"\ncpus_per_task = 2\n'
                      'mem = "4G"\nsbatch_lines = ["--qos=high"]\n')
    options = cluster_options(config, partition="debug", sbatch_lines=["#SBATCH --account=dem"])
    assert options.partition == "debug" and options.time_limit_min == 120 and options.cpus_per_task == 2
    assert options.mem == "4G" and options.sbatch_lines == ("--qos=high", "--account=dem")
    lines = options.sbatch_directives()
    assert "#SBATCH --time=120" in lines and "#SBATCH --partition=debug" in lines and "#SBATCH --qos=high" in lines


@pytest.mark.parametrize("body, key, line", [
    ('[cluster]\npartition = "a"\npartitoin = "b"\n', "cluster.partitoin", 3),
    ('[cluster]\ntime_limit = "ninety"\n', "cluster.time_limit", 2),
    ('[cluster]\n\ncpus_per_task = 0\n', "cluster.cpus_per_task", 3),
    ('[cluster]\nmem = "4 gigs"\n', "cluster.mem", 2),
    ('[cluster]\nsbatch_lines = ["qos=high"]\n', "cluster.sbatch_lines", 2),
])
def test_bad_cluster_key_names_file_line_and_key(tmp_path, body, key, line):
    config = tmp_path / "cluster.toml"
    config.write_text(body)
    with pytest.raises(ContactnetError) as info:
        read_cluster_config(config)
    assert info.value.where == f"{config}, line {line}, key '{key}'"
    assert info.value.fix


def test_cluster_config_without_table_or_file(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('partition = "a"\n')
    with pytest.raises(ContactnetError, match=r"no \[cluster\] table"):
        read_cluster_config(config)
    with pytest.raises(ContactnetError, match="cannot read the cluster config"):
        read_cluster_config(tmp_path / "missing.toml")


def test_sbatch_parameters_ask_np_tasks_and_pass_extra_lines():
    options = cluster_options(mem="2G", sbatch_lines=["--qos=high", "--exclusive"])
    assert sbatch_parameters(options, 4) == {"signal": "B:USR2@90", "mem": "2G", "ntasks": 4, "qos": "high",
                                             "exclusive": True}
    assert "ntasks" not in sbatch_parameters(options, 1)


def _square(x: int) -> int:
    return x * x


def _fail(x: int) -> int:
    raise ContactnetError(f"point {x} cannot run", "here", "fix it")


def test_emitted_script_and_call_files_run_as_a_task_would(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    folder = tmp_path / "array"
    executor = SbatchScriptExecutor(folder, cluster_options(partition="debug", time_limit="10"), np=2)
    with pytest.raises(Detached, match="sbatch .*contactnet.sbatch"):
        executor.run(_calls(_square, [(2,), (3,), (5,)], tmp_path))
    script = (folder / SCRIPT).read_text()
    for line in ("#SBATCH --array=0-2", "#SBATCH --partition=debug", "#SBATCH --time=10", "#SBATCH --ntasks=2",
                 f"#SBATCH --output={folder.resolve()}/logs/%A_%a.out"):
        assert line in script.splitlines()
    rows = [line.split("\t") for line in (folder / TASKS).read_text().splitlines()]
    assert [r[0] for r in rows] == ["0", "1", "2"] and [r[2] for r in rows] == ["point 0", "point 1", "point 2"]
    # the script's own lines for task 1, with what Slurm would set: the call runs, its outcome is kept
    body = [line for line in script.splitlines() if not line.startswith("#")]
    env = {**os.environ, "SLURM_ARRAY_TASK_ID": "1",
           "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(ROOT / "src")])}
    done = subprocess.run(["bash", "-c", "\n".join(body)], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "contactnet task 1: point 1" in done.stdout
    assert pickle.loads(result_path(Path(rows[1][1])).read_bytes()) == ("ok", 9)


def test_emitted_call_that_fails_exits_1_and_keeps_its_error(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    with pytest.raises(Detached):
        SbatchScriptExecutor(tmp_path / "a").run(_calls(_fail, [(7,)], tmp_path))
    call = next((tmp_path / "a" / "calls").glob("*.pkl"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(ROOT / "src")])}
    done = subprocess.run([sys.executable, "-m", "contactnet.engines.executors.call_file", str(call)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "point 7 cannot run" in done.stderr
    kind, exc, _ = pickle.loads(result_path(call).read_bytes())
    assert kind == "error" and isinstance(exc, ContactnetError)


def test_local_executor_is_the_pool(tmp_path):
    seen = []
    results = LocalExecutor().run(_calls(_square, [(i,) for i in range(5)], tmp_path), jobs=2,
                                  on_result=lambda i, r: seen.append((i, r)))
    assert results == [0, 1, 4, 9, 16] and sorted(seen) == [(i, i * i) for i in range(5)]


def test_keys_of_calls_must_be_unique(tmp_path):
    with pytest.raises(ValueError):
        Calls(_square, [(1,), (2,)], ["a", "b"], ["k", "k"], "w", "w", "f", tmp_path)


def test_srun_inside_an_allocation(monkeypatch):
    for name in ("SLURM_JOB_ID", "SLURM_NTASKS", "SLURM_NPROCS"):
        monkeypatch.delenv(name, raising=False)
    assert isinstance(default_profile(2), Mpirun) and isinstance(default_profile(1), Serial)
    monkeypatch.setenv("SLURM_JOB_ID", "42")
    monkeypatch.setenv("SLURM_NTASKS", "4")
    # inside a Slurm task mpirun still starts the ranks: it takes the allocation's slots itself
    assert isinstance(default_profile(2), Mpirun)
    monkeypatch.setattr("shutil.which", lambda name: f"/usr/bin/{name}")
    Srun().check(4)                 # exactly the allocation's tasks: fine
    with pytest.raises(SetupError, match="more ranks than this Slurm allocation's 4 task"):
        Srun().check(5)


def test_mpirun_hostfile_checked_and_passed(tmp_path, monkeypatch):
    monkeypatch.setattr("shutil.which", lambda name: f"/usr/bin/{name}")
    hosts = tmp_path / "hosts"
    with pytest.raises(SetupError, match="does not exist") as info:
        Mpirun(hostfile=hosts).check(2)
    assert info.value.where == f"--hostfile {hosts}"
    hosts.mkdir()
    with pytest.raises(SetupError, match="is not a readable file"):
        Mpirun(hostfile=hosts).command(["liggghts"], 2)
    hosts.rmdir()
    hosts.write_text("localhost slots=2\n")
    command = Mpirun(hostfile=hosts, allow_run_as_root=False, oversubscribe=False).command(["liggghts"], 2)
    assert command == ["/usr/bin/mpirun", "-np", "2", "--hostfile", str(hosts.resolve()), "liggghts"]


# ---------------------------------------------------------------- faults through the CLI

def _cli(*args: str, env: dict | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    base = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, "-m", "contactnet.cli", *args], capture_output=True, text=True,
                          env={**base, **(env or {})}, cwd=cwd, timeout=120)


@pytest.mark.reliability
def test_no_slurm_is_a_located_setup_error(tmp_path):
    # a PATH without sbatch: what a workstation without Slurm's client commands looks like
    done = _cli("study", str(SMOKE), "--vary", "seed=1,2", "--engine", "minidem", "-o", str(tmp_path / "s"),
                "--executor", "slurm", env={"PATH": str(tmp_path)})
    assert done.returncode == 2
    assert "needs Slurm's sbatch, which was not found" in done.stderr
    assert f"where: PATH={tmp_path}" in done.stderr and "fix:" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.reliability
def test_bad_cluster_key_through_the_cli(tmp_path):
    config = tmp_path / "cluster.toml"
    config.write_text('[cluster]\npartition = "debug"\ntime = 10\n')
    done = _cli("study", str(SMOKE), "--vary", "seed=1,2", "--engine", "minidem", "-o", str(tmp_path / "s"),
                "--executor", "slurm", "--cluster-config", str(config))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "unknown key 'time' in [cluster]" in done.stderr and f"{config}, line 3, key 'cluster.time'" in done.stderr


@pytest.mark.reliability
def test_detach_without_slurm_and_missing_hostfile(tmp_path):
    done = _cli("study", str(SMOKE), "--vary", "seed=1,2", "--engine", "minidem", "-o", str(tmp_path / "s"),
                "--detach")
    assert done.returncode == 2 and "--detach needs --executor slurm" in done.stderr
    done = _cli("run", str(SMOKE), "-o", str(tmp_path / "r"), "--np", "2", "--hostfile", str(tmp_path / "nohosts"))
    assert done.returncode == 2 and "the MPI hostfile" in done.stderr and "does not exist" in done.stderr
    assert not (tmp_path / "r").exists()        # refused before anything was written


def _fake_submission(monkeypatch, tmp_path, during_submit):
    """A SlurmExecutor whose sbatch is replaced by `during_submit` and a record of two tasks:
    the window between starting a submission and waiting, without a cluster."""
    import time as time_module

    from contactnet.engines.executors import slurm as slurm_module
    from contactnet.engines.executors.job_record import Submitted

    def submit(self, calls, indices, record):
        during_submit()
        tasks = []
        for i in indices:
            submitted = Submitted(job_id=f"77_{i}", folder=str(tmp_path), label=calls.labels[i], stdout="o",
                                  stderr=f"e{i}", result=str(tmp_path / f"r{i}"), submitted_at=time_module.time())
            record.put(calls.keys[i], submitted)
            tasks.append(slurm_module._Task(i, submitted))
        record.save()
        return tasks

    monkeypatch.setattr(slurm_module, "require_slurm", lambda: None)
    monkeypatch.setattr(slurm_module.SlurmExecutor, "_submit", submit)
    # the two tasks stay queued: only an interruption ends the wait
    monkeypatch.setattr(slurm_module, "task_states", lambda ids: {i: "PENDING" for i in ids})
    calls = Calls(pow, [(2, 1), (2, 2)], ["p1", "p2"], ["k1", "k2"], what="two points", where=str(tmp_path),
                  fix="again", state_dir=tmp_path)
    return slurm_module.SlurmExecutor(progress=False, poll_s=0.01), calls


def test_ctrl_c_during_the_submission_is_held_until_the_array_is_recorded(tmp_path, monkeypatch):
    # seen in CI: a Ctrl-C just after sbatch left a bare KeyboardInterrupt that named no task
    import signal as signal_module

    from contactnet.engines.interrupt import Interrupted

    executor, calls = _fake_submission(monkeypatch, tmp_path, lambda: os.kill(os.getpid(), signal_module.SIGINT))
    # a bare KeyboardInterrupt (the bug) must fail this test, not stop the session
    with pytest.raises(KeyboardInterrupt) as caught:
        executor.run(calls)
    assert isinstance(caught.value, Interrupted)
    report = caught.value.report()
    # both tasks were recorded and are named, with the way to collect them or stop them
    assert "2 unfinished point(s) keep running on Slurm (job 77)" in report, report
    assert "p1 (task 77_0)" in report and "p2 (task 77_1)" in report and "scancel 77" in report
    assert "k1" in (tmp_path / "jobs.json").read_text() and "k2" in (tmp_path / "jobs.json").read_text()


def test_a_second_ctrl_c_during_the_submission_raises_at_once(tmp_path, monkeypatch):
    import signal as signal_module

    from contactnet.engines.interrupt import Interrupted

    reached = []

    def hung_sbatch():
        os.kill(os.getpid(), signal_module.SIGINT)      # held back
        os.kill(os.getpid(), signal_module.SIGINT)      # the user insists
        reached.append(True)

    executor, calls = _fake_submission(monkeypatch, tmp_path, hung_sbatch)
    with pytest.raises(Interrupted):
        executor.run(calls)
    assert not reached and not (tmp_path / "jobs.json").exists()


def test_ctrl_c_while_waiting_names_the_tasks_left_on_slurm(tmp_path, monkeypatch):
    import signal as signal_module
    import threading

    from contactnet.engines.interrupt import Interrupted

    executor, calls = _fake_submission(monkeypatch, tmp_path, lambda: None)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal_module.SIGINT))
    timer.start()
    # a bare KeyboardInterrupt (the bug) must fail this test, not stop the session
    with pytest.raises(KeyboardInterrupt) as caught:
        executor.run(calls)
    timer.join()
    assert isinstance(caught.value, Interrupted)
    assert "keep running on Slurm (job 77)" in caught.value.report()
