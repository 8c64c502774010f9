"""Reliability suite, faults: each scenario drives the real CLI (`python -m contactnet.cli` in a
subprocess) into a fault and asserts what issue 12 asks of every one of them:

- exit status 2;
- one message on stderr that says what went wrong, where and how to fix it, and no traceback;
- no orphaned process (nothing left running in the run folder, read from /proc);
- run.json, where the run got far enough to write one, in a final state (never "running").

Faults of the machine (a full disk, a read-only folder) are real: the CLI runs in a private
mount namespace (`unshare --mount`) where the output folder is a tiny or read-only tmpfs, so
they need root and unshare (skipped otherwise). Faults of the binary use small stand-in
scripts; the signal scenarios also run against the real LIGGGHTS under mpirun where installed.
"""

from __future__ import annotations

import errno
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

# these tests send SIGHUP: conftest.hangup_not_ignored un-ignores it (a nohup launch ignores it)
SENDS_SIGHUP = True

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"
FINAL_STATES = {"settled", "time_limit", "failed", "interrupted"}
BANNER = "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2020)"
# a LIGGGHTS stand-in that starts, then runs on for longer than any test waits (with a child of
# its own, `sleep`, which a kill of the stand-in alone would orphan)
SLOW_FAKE = f"#!/bin/sh\necho '{BANNER}'\nsleep 60\necho done\n"
# how long a scenario may take to show its first sign of life (python, numpy and numba imports
# on 2 shared cores take 2-4 s here); generous, since a timeout only fails the test
START_TIMEOUT = 30.0

pytestmark = pytest.mark.reliability


# --------------------------------------------------------------------------- helpers


def _env(**extra: str) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), **extra}
    return env


def _cli_argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "contactnet.cli", *args]


def _fake_binary(tmp_path: Path, body: str, name: str = "fake_liggghts", mode: int = 0o755) -> Path:
    fake = tmp_path / name
    fake.write_text(body)
    fake.chmod(mode)
    return fake


def _small_case(tmp_path: Path, count: int = 40, **changes: str) -> Path:
    text = (SMOKE / "cuboid_in_volume.toml").read_text().replace("count = 300", f"count = {count}")
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def _processes_in(folder: Path) -> list[str]:
    """Processes whose working folder is `folder` or below it, or whose command line names it:
    an engine left running there, or a worker of a study or reproduction writing into it."""
    found = []
    target = str(folder.resolve())
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            cwd = os.readlink(f"/proc/{entry}/cwd")
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and (cwd == target or cwd.startswith(target + "/") or target in cmdline):
            found.append(f"{entry}: {cmdline}")
    return found


def _no_orphans(folder: Path, wait: float = 5.0) -> None:
    # a process group killed with SIGKILL is gone within milliseconds; allow a little time anyway
    deadline = time.monotonic() + wait
    while (left := _processes_in(folder)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not left, f"processes left running in {folder}: {left}"


def assert_clean_failure(result: subprocess.CompletedProcess, run_dir: Path | None, *what: str,
                         record: Path | None = None) -> dict | None:
    """The checks every scenario shares; returns run.json (or None when none was written)."""
    err = result.stderr
    assert result.returncode == 2, f"exit status {result.returncode}\n{err}"
    assert "Traceback" not in err, err
    # one message: one headline naming the command, one where, one fix
    headlines = [line for line in err.splitlines() if line.startswith("contactnet ")]
    assert len(headlines) == 1 and err.count("  where: ") == 1 and err.count("  fix:   ") == 1, err
    for text in what:
        assert text in err, f"{text!r} not in\n{err}"
    if run_dir is not None:
        _no_orphans(run_dir)
    path = record or (run_dir / "run.json" if run_dir is not None else None)
    if path is None or not path.is_file():
        return None
    data = json.loads(path.read_text())
    assert data["status"] in FINAL_STATES, data["status"]
    return data


def run_cli(*args: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(_cli_argv(*args), env=env or _env(), capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def _wait_for(predicate, what: str, proc: subprocess.Popen, timeout: float = START_TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if proc.poll() is not None:
            raise AssertionError(f"the CLI ended (status {proc.returncode}) before {what}: {proc.stderr.read()}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _log_has(path: Path, text: str):
    return lambda: path.is_file() and text in path.read_text(errors="replace")


def _finish(proc: subprocess.Popen, timeout: float = 60) -> subprocess.CompletedProcess:
    out, err = proc.communicate(timeout=timeout)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _can_unshare() -> bool:
    try:
        return subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c",
                               "mount -t tmpfs -o size=4k tmpfs /mnt"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


needs_mounts = pytest.mark.skipif(not _can_unshare(), reason="needs root and unshare --mount (a private tmpfs)")


def run_cli_on_tmpfs(mount_point: Path, options: str, copy_to: Path, *args: str,
                     prepare: str = "") -> subprocess.CompletedProcess:
    """Run the CLI with a tmpfs (mount options `options`, e.g. "size=64k" or "ro") mounted on
    mount_point in a private mount namespace; afterwards the folder's files are copied to
    copy_to (the mount vanishes with the namespace). `prepare` runs in the namespace first."""
    mount_point.mkdir(exist_ok=True)
    copy_to.mkdir(exist_ok=True)
    cli = " ".join(shlex.quote(a) for a in _cli_argv(*args))
    script = (f"mount -t tmpfs -o {options} tmpfs {shlex.quote(str(mount_point))} || exit 99\n{prepare}\n"
              f"{cli}\nrc=$?\ncp -r {shlex.quote(str(mount_point))}/. {shlex.quote(str(copy_to))}/ 2>/dev/null\n"
              "exit $rc\n")
    return subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c", script], env=_env(),
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)


# --------------------------------------------------------------------------- the binary


def test_missing_binary(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts",
                     env=_env(CONTACTNET_LIGGGHTS=str(tmp_path / "no-such-liggghts")))
    assert_clean_failure(result, None, "LIGGGHTS binary was not found", "CONTACTNET_LIGGGHTS=", "apt-get install")
    assert not out.exists()


def test_binary_without_execute_permission(tmp_path):
    fake = _fake_binary(tmp_path, SLOW_FAKE, mode=0o644)
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake)))
    assert_clean_failure(result, None, f"the LIGGGHTS binary {fake} is not executable", f"chmod +x {fake}")
    assert not out.exists()


def test_binary_that_is_not_a_program(tmp_path):
    # executable bit set, but no interpreter line and binary junk: exec fails (ENOEXEC)
    fake = tmp_path / "fake_liggghts"
    fake.write_bytes(b"\x7fELF\x02\x01\x01garbage")
    fake.chmod(0o755)
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts", "--no-analyze",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake)))
    data = assert_clean_failure(result, out, "LIGGGHTS binary could not be started")
    assert data["status"] == "failed"


def test_mpirun_missing_for_several_processes(tmp_path):
    fake = _fake_binary(tmp_path, SLOW_FAKE)
    bin_dir = tmp_path / "bin"                  # a PATH with sh, sleep and stdbuf, without mpirun
    bin_dir.mkdir()
    for tool in ("sh", "sleep", "stdbuf"):
        target = subprocess.run(["sh", "-c", f"command -v {tool}"], capture_output=True, text=True).stdout.strip()
        if target:
            (bin_dir / tool).symlink_to(target)
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts", "--np", "2",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake), PATH=str(bin_dir)))
    assert_clean_failure(result, None, "--np 2 needs mpirun, which was not found", "openmpi-bin")
    assert not out.exists()


# --------------------------------------------------------------------------- the output folder


def test_output_path_is_a_file(tmp_path):
    out = tmp_path / "run"
    out.write_text("not a folder")
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "minidem")
    assert_clean_failure(result, None, f"the output path {out} exists and is not a folder", "another -o folder")
    assert out.read_text() == "not a folder"


def test_used_folder_without_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text(json.dumps({"status": "settled"}))
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "minidem")
    assert_clean_failure(result, out, "is not empty", "--force")
    assert json.loads((out / "run.json").read_text()) == {"status": "settled"}      # untouched


def test_concurrent_run_into_the_same_folder_is_refused(tmp_path):
    fake = _fake_binary(tmp_path, SLOW_FAKE)
    out = tmp_path / "run"
    case = str(_small_case(tmp_path))
    env = _env(CONTACTNET_LIGGGHTS=str(fake))
    first = subprocess.Popen(_cli_argv("run", case, "-o", str(out), "--engine", "liggghts", "--no-progress"),
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(_log_has(out / "log.liggghts", BANNER), "the first run's LIGGGHTS started", first)
        deck = (out / "in.deck").read_text()
        second = run_cli("run", case, "-o", str(out), "--engine", "liggghts", "--force", env=env)
        assert_clean_failure(second, None, f"in use by another contactnet run (pid {first.pid})",
                             f"wait for process {first.pid}")
        # the second run deleted nothing of the first one
        assert (out / "in.deck").read_text() == deck and json.loads((out / "run.json").read_text())["status"] == "running"
    finally:
        first.send_signal(signal.SIGTERM)
    data = assert_clean_failure(_finish(first), out, "interrupted by SIGTERM")
    assert data["status"] == "interrupted"


def test_read_only_folder(tmp_path):
    if not _can_unshare():
        pytest.skip("needs root and unshare --mount (a private tmpfs)")
    out = tmp_path / "ro"
    result = run_cli_on_tmpfs(out, "ro", tmp_path / "copy", "run", str(_small_case(tmp_path)), "-o", str(out),
                              "--engine", "minidem")
    assert_clean_failure(result, None, "cannot lock the run folder: Read-only file system", str(out), "writable")


@needs_mounts
def test_read_only_folder_for_generate(tmp_path):
    out = tmp_path / "ro"
    result = run_cli_on_tmpfs(out, "ro", tmp_path / "copy", "generate", str(_small_case(tmp_path)), "-o", str(out))
    assert_clean_failure(result, None, "Read-only file system", "writable")


@needs_mounts
def test_read_only_previous_run_with_force(tmp_path):
    # a finished run, whose folder has become read-only: --force cannot clear it, and says so
    out = tmp_path / "ro"
    case = str(_small_case(tmp_path))
    prepare = (f"mkdir -p {out}/post && echo '{{\"status\": \"settled\"}}' > {out}/run.json && "
               f"echo frame > {out}/post/atoms_5.dump && mount -o remount,ro {out}")
    result = run_cli_on_tmpfs(out, "size=1m", tmp_path / "copy", "run", case, "-o", str(out), "--engine", "minidem",
                              "--force", prepare=prepare)
    data = assert_clean_failure(result, None, "Read-only file system", record=tmp_path / "copy" / "run.json")
    assert data == {"status": "settled"}          # the previous run's record, unharmed


@needs_mounts
def test_full_disk_during_a_run(tmp_path):
    # 64 KiB hold the lock, run.json, scene.json and the log, not the first 300-sphere frames
    # (~80 kB of atoms, written at step 0 with output.every set)
    out = tmp_path / "full"
    case = str(_small_case(tmp_path, count=300, **{'dumps = ["atoms", "pairs"]': 'dumps = ["atoms", "pairs"]\nevery = 0.05'}))
    result = run_cli_on_tmpfs(out, "size=64k", tmp_path / "copy", "run", case, "-o", str(out), "--engine", "minidem",
                              "--no-progress")
    data = assert_clean_failure(result, None, "the disk is full", "free space", record=tmp_path / "copy" / "run.json")
    assert data["status"] == "failed" and "disk is full" in data["message"]
    assert not list((tmp_path / "copy").rglob(".*tmp*"))       # no half-written file is left


@needs_mounts
def test_full_disk_during_the_analysis_of_a_run_keeps_the_run_and_says_how_to_analyse_it(tmp_path):
    # 400 KiB hold a settled 120-sphere run (~110 kB: record, log, final atoms and pairs) but not
    # its analysis (the maps alone are ~520 kB): the run is kept, and the message says so
    out = tmp_path / "full"
    result = run_cli_on_tmpfs(out, "size=400k", tmp_path / "copy", "run", str(_small_case(tmp_path, count=120)),
                              "-o", str(out), "--engine", "minidem", "--no-progress")
    data = assert_clean_failure(result, None, "the run settled and is kept in", "the disk is full",
                                f"contactnet analyze {out}", record=tmp_path / "copy" / "run.json")
    assert data["status"] == "settled"
    # where: the file that did not fit, not '?' (a write through an open file names none itself)
    where = next(line for line in result.stderr.splitlines() if line.startswith("  where: "))
    assert where.startswith(f"  where: {out / 'analysis'}/"), where
    assert not list((tmp_path / "copy").rglob(".*tmp*"))       # no half-written file is left


@needs_mounts
def test_full_disk_for_generate(tmp_path):
    # one 4 KiB page: the lock file takes it, the deck finds no room
    out = tmp_path / "full"
    result = run_cli_on_tmpfs(out, "size=4k", tmp_path / "copy", "generate", str(_small_case(tmp_path)), "-o", str(out))
    assert_clean_failure(result, None, "the disk is full", "free space")
    assert not (tmp_path / "copy" / "in.deck").exists()


@needs_mounts
def test_read_only_folder_for_analyze(tmp_path):
    # a finished mini DEM run, analysed where nothing can be written
    from contactnet.case import load_case
    from contactnet.engines import run_case

    case = load_case(SMOKE / "cuboid_in_volume.toml")
    run_dir = tmp_path / "run"
    run_case(case.with_changes(particles=replace(case.particles, count=120)), run_dir, engine="minidem", progress=False)
    out = tmp_path / "ro"
    result = run_cli_on_tmpfs(out, "ro", tmp_path / "copy", "analyze", str(run_dir), "-o", str(out / "analysis"))
    assert_clean_failure(result, None, "Read-only file system")


# --------------------------------------------------------------------------- the engine stops


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_to_contactnet_ends_the_liggghts_tree(tmp_path, signum):
    fake = _fake_binary(tmp_path, SLOW_FAKE)
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli_argv("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts",
                                      "--no-progress"), env=_env(CONTACTNET_LIGGGHTS=str(fake)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(_log_has(out / "log.liggghts", BANNER), "LIGGGHTS started", proc)
    assert _processes_in(out), "the stand-in and its sleep should be running in the run folder"
    proc.send_signal(signum)
    name = "Ctrl-C (SIGINT)" if signum == signal.SIGINT else signal.Signals(signum).name
    data = assert_clean_failure(_finish(proc), out, f"interrupted by {name}", str(out), "run the command again")
    assert data["status"] == "interrupted" and name in data["message"] and data["wall_time"] > 0


def test_sigkill_to_contactnet_leaves_no_engine_behind(tmp_path):
    """contactnet itself killed with SIGKILL can stop nothing: the engine gets SIGTERM from the
    kernel (PR_SET_PDEATHSIG) and the record, left 'running', reads as interrupted. This one
    exits -9, not 2: nothing of contactnet is left to print or choose a status."""
    from contactnet.engines.run_folder import read_record

    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho '{BANNER}'\nexec sleep 60\n")
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli_argv("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts",
                                      "--no-progress"), env=_env(CONTACTNET_LIGGGHTS=str(fake)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(_log_has(out / "log.liggghts", BANNER), "LIGGGHTS started", proc)
    assert _processes_in(out)
    proc.kill()
    assert _finish(proc).returncode == -signal.SIGKILL
    _no_orphans(out)
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    record = read_record(out)
    assert record.status == "interrupted" and "without recording its outcome" in record.message


def test_sigterm_during_a_mini_dem_run(tmp_path):
    # a settling speed no packing reaches keeps the loop running until the signal
    case = _small_case(tmp_path, count=100, **{"settle_max_speed = 0.01": "settle_max_speed = 1e-12"})
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli_argv("run", str(case), "-o", str(out), "--engine", "minidem", "--no-progress"),
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the log's first settling check is written once the time loop runs
    _wait_for(lambda: (out / "log.minidem").is_file() and len((out / "log.minidem").read_text().splitlines()) > 5,
              "the time loop started", proc)
    proc.send_signal(signal.SIGTERM)
    data = assert_clean_failure(_finish(proc), out, "interrupted by SIGTERM")
    assert data["status"] == "interrupted"


def test_liggghts_killed_with_sigkill(tmp_path):
    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho '{BANNER}'\nkill -9 $$\n")
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts", "--no-progress",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake)))
    data = assert_clean_failure(result, out, "LIGGGHTS was killed by SIGKILL (signal 9)", "run it again")
    assert data["status"] == "interrupted" and "SIGKILL" in data["message"]


def test_liggghts_crash(tmp_path):
    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho '{BANNER}'\nkill -SEGV $$\n")
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts", "--no-progress",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake)))
    data = assert_clean_failure(result, out, "LIGGGHTS crashed with SIGSEGV (signal 11)")
    assert data["status"] == "failed"


def test_liggghts_error_then_exit(tmp_path):
    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho '{BANNER}'\n"
                        "echo 'ERROR: Cannot open dump file post/atoms_0.dump (../dump.cpp:123)'\nexit 1\n")
    out = tmp_path / "run"
    result = run_cli("run", str(_small_case(tmp_path)), "-o", str(out), "--engine", "liggghts", "--no-progress",
                     env=_env(CONTACTNET_LIGGGHTS=str(fake)))
    data = assert_clean_failure(result, out, "LIGGGHTS stopped with an error: Cannot open dump file",
                                "disk space and the permissions")
    assert data["status"] == "failed"


@pytest.mark.liggghts
def test_sigterm_ends_mpirun_and_its_ranks(tmp_path):
    """The real LIGGGHTS on two MPI ranks, which OpenMPI puts into process groups of their own."""
    case = _small_case(tmp_path, count=300, **{"settle_max_speed = 0.01": "settle_max_speed = 1e-12"})
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli_argv("run", str(case), "-o", str(out), "--engine", "liggghts", "--np", "2",
                                      "--no-progress"), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    _wait_for(_log_has(out / "log.liggghts", "CONTACTNET_PROGRESS"), "the settling loop started", proc)
    ranks = [p for p in _processes_in(out) if "liggghts" in p and "mpirun" not in p]
    assert len(ranks) >= 2, _processes_in(out)
    proc.send_signal(signal.SIGTERM)
    data = assert_clean_failure(_finish(proc), out, "interrupted by SIGTERM")
    assert data["status"] == "interrupted"
    assert not list(out.glob("restart_forced_*"))      # killed, not left to write its forced restart


# --------------------------------------------------------------------------- in process: the record on a full disk


def test_final_record_is_written_when_even_run_json_cannot_be_replaced(tmp_path, monkeypatch):
    """A disk so full that run.json's temporary copy cannot be written: the final state goes in
    place, so the record never stays 'running'; the run's own error is what the user sees."""
    import contactnet.engines.minidem as minidem
    import contactnet.engines.run_folder as run_folder
    from contactnet.case import load_case
    from contactnet.engines import run_case
    from contactnet.errors import SetupError

    calls = {"n": 0}
    real = run_folder.write_json_atomic

    def filling_up(path, data):
        calls["n"] += 1
        if calls["n"] > 2:        # the two running records fit, nothing after them
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, data)

    def no_room_for_frames(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "run/post/atoms_0.dump"))

    monkeypatch.setattr(run_folder, "write_json_atomic", filling_up)
    monkeypatch.setattr(minidem, "write_frame", no_room_for_frames)
    case = load_case(SMOKE / "cuboid_in_volume.toml")
    with pytest.raises(SetupError) as info:
        run_case(case.with_changes(particles=replace(case.particles, count=20)), tmp_path / "run", engine="minidem",
                 progress=False)
    assert "the disk is full" in info.value.what and "atoms_0.dump" in info.value.where
    data = json.loads((tmp_path / "run" / "run.json").read_text())
    assert data["status"] == "failed" and "disk is full" in data["message"]


# --------------------------------------------------------------------------- many runs: study and paper


# a mini DEM case of 40 spheres that never settles (no packing reaches this speed), so that its
# points are still running when the signal comes; max_time keeps a run that is not stopped short
NEVER_SETTLES = {"settle_max_speed = 0.01": "settle_max_speed = 1e-12", "max_time = 3": "max_time = 60"}


def _tiny_paper_cases(tmp_path: Path, **changes: str) -> Path:
    """A copy of cases/smoke with two of its cases, of 40 spheres each."""
    folder = tmp_path / "cases"
    folder.mkdir()
    for name in ("cuboid_in_volume", "cylinder_in_volume"):
        text = (SMOKE / f"{name}.toml").read_text()
        text = text.replace(f"count = {_count_of(text)}", "count = 40")
        for old, new in changes.items():
            assert old in text, (name, old)
            text = text.replace(old, new)
        (folder / f"{name}.toml").write_text(text)
    return folder


def _count_of(text: str) -> int:
    line = next(line for line in text.splitlines() if line.startswith("count = "))
    return int(line.split("=")[1])


def _running_logs(folder: Path, n: int):
    """n runs below folder whose mini DEM time loop runs (its log has settling checks)."""
    def ready() -> bool:
        logs = [p for p in folder.rglob("log.minidem") if len(p.read_text(errors="replace").splitlines()) > 5]
        return len(logs) >= n
    return ready


def _signal_name(signum: int) -> str:
    return "Ctrl-C (SIGINT)" if signum == signal.SIGINT else signal.Signals(signum).name


def _interrupt_pool(argv: list[str], out: Path, signum: int, runs: int = 2) -> subprocess.CompletedProcess:
    """Start a study or reproduction, wait until `runs` runs are in their time loop, then send
    signum: SIGTERM to contactnet alone (a kill, a scheduler), SIGINT and SIGHUP to its whole
    process group, as a terminal sends Ctrl-C and a hang-up."""
    proc = subprocess.Popen(_cli_argv(*argv), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        _wait_for(_running_logs(out, runs), f"{runs} runs started", proc, timeout=60)
        if signum == signal.SIGTERM:
            proc.send_signal(signum)
        else:
            os.killpg(proc.pid, signum)
        return _finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()


def _records(folder: Path) -> dict[Path, dict]:
    return {p.parent: json.loads(p.read_text()) for p in folder.rglob("run.json")}


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_to_a_study_stops_every_point(tmp_path, signum):
    case = _small_case(tmp_path, **NEVER_SETTLES)
    out = tmp_path / "study"
    argv = ["study", str(case), "--vary", "seed=15485863,32452843,49979687", "-o", str(out), "--engine",
            "minidem", "--jobs", "2"]
    result = _interrupt_pool(argv, out, signum)
    name = _signal_name(signum)
    assert_clean_failure(result, out, f"interrupted by {name}: study cuboid_in_volume stopped",
                         "0 finished, 2 interrupted, 2 not started", "not started:", f"where: {out}",
                         "run the same command again")
    records = _records(out)
    # the two running points were stopped and recorded; the queued ones never started
    assert len(records) == 2 and {r["status"] for r in records.values()} == {"interrupted"}, records
    assert all(name in r["message"] for r in records.values())
    assert not list(out.rglob("result.json"))          # nothing is kept, so the next run redoes them


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_to_a_paper_reproduction_stops_every_run(tmp_path, signum):
    cases = _tiny_paper_cases(tmp_path, **NEVER_SETTLES)
    out = tmp_path / "paper"
    argv = ["paper", "--cases", str(cases), "-o", str(out), "--engine", "minidem", "--jobs", "2", "--seeds", "2",
            "--modulus-case", "none"]
    result = _interrupt_pool(argv, out, signum)
    assert_clean_failure(result, out, f"interrupted by {_signal_name(signum)}: paper reproduction stopped",
                         "0 finished, 2 interrupted, 2 not started", f"where: {out / 'runs'}",
                         "run the same command again")
    records = _records(out)
    assert len(records) == 2 and {r["status"] for r in records.values()} == {"interrupted"}, records
    assert not (out / "claims.json").exists()


@needs_mounts
@pytest.mark.parametrize("command", ["study", "paper"])
def test_read_only_output_folder_for_many_runs(tmp_path, command):
    out = tmp_path / "ro"
    if command == "study":
        args = ["study", str(_small_case(tmp_path)), "--vary", "seed=1,2", "-o", str(out), "--engine", "minidem",
                "--jobs", "2"]
    else:
        args = ["paper", "--cases", str(_tiny_paper_cases(tmp_path)), "-o", str(out), "--engine", "minidem",
                "--jobs", "2"]
    result = run_cli_on_tmpfs(out, "ro", tmp_path / "copy", *args)
    assert_clean_failure(result, None, "Read-only file system", str(out), "writable")


def _engine_runs(calls: Path) -> dict[str, int]:
    """Run folder -> how many times the stand-in ran a deck there (its version probes aside)."""
    counts: dict[str, int] = {}
    for line in calls.read_text().splitlines():
        folder, _, args = line.partition(" ")
        if args.startswith("-in "):
            counts[folder] = counts.get(folder, 0) + 1
    return counts


def test_engine_of_a_study_point_killed_with_sigkill_is_retried(tmp_path):
    """LIGGGHTS killed from outside (kill -9, the OOM killer) says nothing about the case: the
    point is recorded interrupted, not kept, and the next invocation runs it again."""
    calls = tmp_path / "calls"
    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho \"$PWD $*\" >> {calls}\necho '{BANNER}'\nkill -9 $$\n")
    out = tmp_path / "study"
    argv = ["study", str(_small_case(tmp_path)), "--vary", "seed=15485863,32452843", "-o", str(out),
            "--engine", "liggghts", "--jobs", "2"]
    env = _env(CONTACTNET_LIGGGHTS=str(fake))
    first = run_cli(*argv, env=env)
    err = first.stderr
    assert first.returncode == 2 and "Traceback" not in err, err
    assert "LIGGGHTS was killed by SIGKILL (signal 9)" in err and "retried by the next run" in err, err
    _no_orphans(out)
    points = _records(out / "points")
    assert len(points) == 2 and {r["status"] for r in points.values()} == {"interrupted"}, points
    for folder in points:
        assert json.loads((folder.parent / "result.json").read_text())["status"] == "setup_failed"
    assert all(_engine_runs(calls)[str(folder)] == 1 for folder in points), calls.read_text()
    # the next invocation takes none of them as finished, so it runs them all again (a second
    # invocation of the CLI would take another 7 s here: the decision is asked of the runner;
    # the paper's test below makes the second invocation)
    from contactnet.case import load_case
    from contactnet.study.grid import build_axes
    from contactnet.study.runner import load_result, plan_tasks

    tasks = plan_tasks(load_case(argv[1]), build_axes([argv[3]]), out, "liggghts")
    assert len(tasks) == 3 and all(task.folder.is_dir() and load_result(task) is None for task in tasks)


def test_engine_of_a_paper_run_killed_with_sigkill_is_retried(tmp_path):
    calls = tmp_path / "calls"
    fake = _fake_binary(tmp_path, f"#!/bin/sh\necho \"$PWD $*\" >> {calls}\necho '{BANNER}'\nkill -9 $$\n")
    out = tmp_path / "paper"
    argv = ["paper", "--cases", str(_tiny_paper_cases(tmp_path)), "-o", str(out), "--engine", "liggghts",
            "--jobs", "2", "--seeds", "1", "--modulus-case", "none"]
    env = _env(CONTACTNET_LIGGGHTS=str(fake))
    first = run_cli(*argv, env=env)
    err = first.stderr
    assert first.returncode == 2 and "Traceback" not in err, err
    assert "2 run(s) failed" in err, err
    for name in ("cuboid_in_volume", "cylinder_in_volume"):
        assert f"  {name} seed0: set-up failure (retried next time): LIGGGHTS was killed by SIGKILL" in err, err
    _no_orphans(out)
    records = _records(out / "runs")
    assert len(records) == 2 and {r["status"] for r in records.values()} == {"interrupted"}, records
    assert _engine_runs(calls) == {str(folder): 1 for folder in records}
    second = run_cli(*argv, env=env)
    assert second.returncode == 2 and "earlier run not reused: its run ended 'interrupted'" in second.stderr
    assert _engine_runs(calls) == {str(folder): 2 for folder in records}     # both runs were tried again


def test_sigterm_to_a_liggghts_study_ends_each_engine_tree(tmp_path):
    """The workers' engines are process trees (the stand-in and its `sleep`, as mpirun and its
    ranks): every one of them ends with the study."""
    fake = _fake_binary(tmp_path, SLOW_FAKE)
    out = tmp_path / "study"
    argv = ["study", str(_small_case(tmp_path)), "--vary", "seed=15485863,32452843", "-o", str(out),
            "--engine", "liggghts", "--jobs", "2"]
    proc = subprocess.Popen(_cli_argv(*argv), env=_env(CONTACTNET_LIGGGHTS=str(fake)), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    try:
        _wait_for(lambda: len([p for p in out.rglob("log.liggghts") if BANNER in p.read_text()]) >= 2,
                  "two engines started", proc)
        engines = [p for p in _processes_in(out) if "sleep" in p]
        assert len(engines) == 2, _processes_in(out)     # one stand-in's child per running point
        proc.send_signal(signal.SIGTERM)
        result = _finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert_clean_failure(result, out, "interrupted by SIGTERM: study cuboid_in_volume stopped",
                         "0 finished, 2 interrupted, 1 not started")
    records = _records(out)
    assert len(records) == 2 and {r["status"] for r in records.values()} == {"interrupted"}, records
