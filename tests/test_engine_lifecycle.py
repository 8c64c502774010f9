"""The one run life cycle both engines share (engines.lifecycle.execute_run) and the launch
profiles: run.json goes from "running" to a final state on every exit path, with the error kind
the path calls for, and the launch command is built by a swappable profile."""

from __future__ import annotations

import errno
import json
import os
from dataclasses import replace
from pathlib import Path

import pytest

from contactnet.case import load_case
from contactnet.engines.base import Engine, KilledError, Outcome, RunContext
from contactnet.engines.interrupt import Interrupted
from contactnet.engines.launch import ALLOW_ROOT_FLAG, OVERSUBSCRIBE_FLAG, Mpirun, Serial, Srun, default_profile
from contactnet.engines.lifecycle import execute_run
from contactnet.engines.liggghts.runner import LiggghtsEngine, liggghts_command, refuse_full_disk
from contactnet.engines.minidem import MiniDemEngine
from contactnet.errors import ContactnetError, RunError, SetupError
from contactnet.physics.parameters import derive

# these tests send SIGHUP: conftest.hangup_not_ignored un-ignores it (a nohup launch ignores it)
SENDS_SIGHUP = True

ROOT = Path(__file__).resolve().parents[1]
CASE = load_case(ROOT / "cases/smoke/cuboid_in_volume.toml")
PARAMS = derive(CASE)


class ToyEngine(Engine):
    """An engine whose execute step does what the test asks: finish, or fail in one way."""

    name = "minidem"          # a real engine name, so the fingerprint is that of a run
    log_name = "log.toy"

    def __init__(self, fault: BaseException | None = None, status: str = "settled"):
        self.fault, self.status = fault, status
        self.seen_running = None

    def check(self, case, params, np):
        pass

    def describe(self, run: RunContext) -> None:
        run.record.command = ["toy"]
        run.record.engine_version = "toy 1"

    def write_input(self, run: RunContext) -> None:
        (run.folder / "scene.json").write_text("{}")

    def execute(self, run: RunContext) -> None:
        self.seen_running = json.loads((run.folder / "run.json").read_text())["status"]
        run.record.steps = 42
        if self.fault is not None:
            raise self.fault

    def read_results(self, run: RunContext) -> Outcome:
        return Outcome(self.status, f"toy {self.status}")


def _run(tmp_path: Path, engine: Engine):
    return execute_run(engine, CASE, PARAMS, tmp_path / "run", progress=False)


def _record(tmp_path: Path) -> dict:
    return json.loads((tmp_path / "run" / "run.json").read_text())


@pytest.mark.parametrize("status", ["settled", "time_limit"])
def test_a_finished_run_records_its_outcome(tmp_path, status):
    engine = ToyEngine(status=status)
    record = _run(tmp_path, engine)
    data = _record(tmp_path)
    assert engine.seen_running == "running"                 # the record existed while the engine ran
    assert data["status"] == record.status == status and data["message"] == f"toy {status}"
    assert data["steps"] == 42 and data["wall_time"] >= 0 and data["command"] == ["toy"]
    assert data["fingerprint"]["engine_version"] == "toy 1"
    assert not (tmp_path / "run" / ".contactnet.lock").exists()


@pytest.mark.parametrize("fault, kind, status", [
    (RunError("the case blew up", "here", "fix it"), RunError, "failed"),
    (SetupError("no binary", "there", "install it"), SetupError, "failed"),
    (KilledError("killed by SIGKILL", "log", "run again"), KilledError, "interrupted"),
    (OSError(errno.ENOSPC, "No space left on device", "post/atoms_0.dump"), SetupError, "failed"),
    (OSError(errno.EROFS, "Read-only file system", "post/atoms_0.dump"), SetupError, "failed"),
    (ZeroDivisionError("a bug"), ZeroDivisionError, "failed"),
])
def test_every_failure_leaves_a_final_record(tmp_path, fault, kind, status):
    with pytest.raises(kind) as info:
        _run(tmp_path, ToyEngine(fault))
    data = _record(tmp_path)
    assert data["status"] == status and data["steps"] == 42
    if isinstance(info.value, ContactnetError):
        assert data["message"] == info.value.what
    if isinstance(fault, OSError):
        assert "post/atoms_0.dump" in info.value.where
        assert ("disk is full" in info.value.what) == (fault.errno == errno.ENOSPC)
    # studies and reproductions keep a run error as the answer and retry a set-up failure
    expected_kind = {RunError: "run_error", SetupError: "setup_error"}.get(kind)
    if status == "failed" and expected_kind:
        assert data["extra"]["failure_kind"] == expected_kind


@pytest.mark.parametrize("fault, name", [(KeyboardInterrupt(), "Ctrl-C (SIGINT)"),
                                         (Interrupted(15), "SIGTERM"), (Interrupted(1), "SIGHUP")])
def test_an_interruption_is_recorded_and_names_the_folder(tmp_path, fault, name):
    with pytest.raises(Interrupted) as info:
        _run(tmp_path, ToyEngine(fault))
    assert info.value.where == str(tmp_path / "run") and info.value.describe() == f"interrupted by {name}"
    data = _record(tmp_path)
    assert data["status"] == "interrupted" and data["message"].startswith(f"interrupted by {name}")


def test_both_engines_implement_the_protocol():
    for engine in (LiggghtsEngine(), MiniDemEngine()):
        assert isinstance(engine, Engine) and engine.name in ("liggghts", "minidem")
    # an engine missing a step cannot be made
    class Partial(Engine):
        name = "partial"
        log_name = "log"

        def check(self, case, params, np):
            pass
    with pytest.raises(TypeError):
        Partial()


def test_launch_profiles_build_the_command(monkeypatch):
    program = ["liggghts", "-in", "in.deck"]
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr("shutil.which", lambda name: f"/usr/bin/{name}")
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    assert Serial().command(program, 1) == program
    with pytest.raises(SetupError, match="runs one process, not 2"):
        Serial().command(program, 2)
    assert Mpirun().command(program, 2) == ["/usr/bin/mpirun", "-np", "2", *program]
    # more ranks than cores oversubscribe; root needs its flag; extra flags are passed on
    assert Mpirun().command(program, 3) == ["/usr/bin/mpirun", "-np", "3", OVERSUBSCRIBE_FLAG, *program]
    monkeypatch.setattr(os, "geteuid", lambda: 0)
    assert Mpirun(flags=("--bind-to", "core")).command(program, 2) == [
        "/usr/bin/mpirun", "-np", "2", "--bind-to", "core", ALLOW_ROOT_FLAG, *program]
    assert Mpirun(allow_run_as_root=False, oversubscribe=True).command(program, 2) == [
        "/usr/bin/mpirun", "-np", "2", OVERSUBSCRIBE_FLAG, *program]
    assert Srun(flags=("--mpi=pmix",)).command(program, 4) == ["/usr/bin/srun", "-n", "4", "--mpi=pmix", *program]
    assert isinstance(default_profile(1), Serial) and isinstance(default_profile(2), Mpirun)
    # the LIGGGHTS command: the profile wraps LIGGGHTS's own line-buffered command line
    cmd = liggghts_command("/usr/bin/liggghts", 4, profile=Srun())
    assert cmd[:3] == ["/usr/bin/srun", "-n", "4"] and cmd[-7:] == [
        "/usr/bin/liggghts", "-in", "in.deck", "-echo", "screen", "-log", "none"]
    assert cmd[3:6] == ["/usr/bin/stdbuf", "-oL", "-eL"]


def test_a_missing_launcher_is_a_setup_error_before_the_folder(tmp_path, monkeypatch):
    fake = tmp_path / "liggghts"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(fake))
    with pytest.raises(SetupError, match="needs srun-that-is-not-there"):
        execute_run(LiggghtsEngine(Srun(executable="srun-that-is-not-there")), CASE, PARAMS, tmp_path / "run",
                    np=2, progress=False)
    assert not (tmp_path / "run").exists()


def test_a_disk_that_filled_up_under_liggghts_is_refused(tmp_path, monkeypatch):
    real = os.statvfs(tmp_path)

    class Full:
        def __getattr__(self, name):
            return 0 if name in ("f_bfree", "f_bavail") else getattr(real, name)

    monkeypatch.setattr(os, "statvfs", lambda path: Full())
    with pytest.raises(SetupError, match="the disk filled up during the run"):
        refuse_full_disk(tmp_path)
    monkeypatch.setattr(os, "statvfs", lambda path: real)
    refuse_full_disk(tmp_path)


def test_the_mini_dem_runs_through_the_life_cycle(tmp_path):
    case = CASE.with_changes(particles=replace(CASE.particles, count=20))
    record = execute_run(MiniDemEngine(), case, derive(case), tmp_path / "run", progress=False)
    data = _record(tmp_path)
    assert data["status"] == record.status == "settled" and data["engine"] == "minidem"
    assert data["particles_final"] == 20 and data["wall_time"] >= data["engine_time"] > 0


def test_the_cli_takes_another_launcher(tmp_path, monkeypatch, capsys):
    from contactnet import cli

    fake = tmp_path / "liggghts"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(fake))
    monkeypatch.setenv("PATH", str(tmp_path))          # no srun here
    out = tmp_path / "run"
    assert cli.main(["run", str(ROOT / "cases/smoke/cuboid_in_volume.toml"), "-o", str(out), "--engine", "liggghts",
                     "--np", "2", "--launcher", "srun"]) == 2
    err = capsys.readouterr().err
    assert "--np 2 needs srun, which was not found" in err and "Slurm" in err and not out.exists()


def test_signals_become_interrupted_once_per_grace(monkeypatch):
    import signal as sig

    from contactnet.engines import interrupt

    with interrupt.signals_interrupt():
        with pytest.raises(Interrupted) as info:
            os.kill(os.getpid(), sig.SIGTERM)
            for _ in range(1000):       # the handler runs between bytecodes
                pass
        assert info.value.signum == sig.SIGTERM
        os.kill(os.getpid(), sig.SIGHUP)      # within the grace: ignored, the clean-up goes on
        for _ in range(1000):
            pass
        monkeypatch.setattr(interrupt, "CLEANUP_GRACE", 0.0)
        with pytest.raises(Interrupted) as info:
            os.kill(os.getpid(), sig.SIGHUP)
            for _ in range(1000):
                pass
        assert info.value.signum == sig.SIGHUP
    # outside the block the previous handlers are back
    assert sig.getsignal(sig.SIGTERM) == sig.SIG_DFL
