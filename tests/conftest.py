"""Shared test set-up: the `liggghts` marker skips a test where the binary cannot be found.

The binary is looked up the way the runner does (engines.liggghts.find_liggghts: the
CONTACTNET_LIGGGHTS variable, else `liggghts` on PATH), so a test skips exactly when a run
would fail for want of LIGGGHTS, and runs against the binary a user points us to.

CI sets CONTACTNET_REQUIRE_LIGGGHTS=1: there a skipped `liggghts` test (for whatever reason,
a missing binary or a skip inside the test) is reported as a failure, so the comparisons with
LIGGGHTS cannot silently drop out of a green run.

The `slurm` marker works the same way with CONTACTNET_REQUIRE_SLURM=1. Its tests take the
session fixture `slurm_cluster`: when no cluster answers `sinfo`, it starts the one-node cluster
of .ci/slurm-up (as root; the same script .ci/run uses) and, at the end of the session, stops
the daemons that script started, by the pids it wrote (.ci/slurm-down), and nothing else.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from contactnet.engines.liggghts import INSTALL_HINT, find_liggghts

REQUIRE_ENV = "CONTACTNET_REQUIRE_LIGGGHTS"
REQUIRE_SLURM_ENV = "CONTACTNET_REQUIRE_SLURM"
# marker -> the variable under which a skipped test of that marker fails
_REQUIRED = {"liggghts": REQUIRE_ENV, "slurm": REQUIRE_SLURM_ENV}
CI_DIR = Path(__file__).resolve().parents[1] / ".ci"

# The tests integrate every collision they use, and leave the user's cache folder alone: the
# on-disk collision cache (physics.collision_cache) is off here (subprocesses inherit it);
# its own tests turn it on in a temporary folder.
os.environ["CONTACTNET_NO_CACHE"] = "1"


def _slurm_answers() -> bool:
    if shutil.which("sinfo") is None:
        return False
    try:
        return subprocess.run(["sinfo", "-h"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@pytest.fixture(scope="session")
def slurm_cluster(tmp_path_factory):
    """A Slurm cluster that answers: the one already up, or the one-node cluster of .ci/slurm-up."""
    if _slurm_answers():
        yield
        return
    if os.geteuid() != 0:
        pytest.skip("no Slurm cluster answers sinfo, and starting one (.ci/slurm-up) needs root")
    env = {**os.environ, "SLURM_UP_PIDS": str(tmp_path_factory.mktemp("slurm") / "started.pids")}
    up = subprocess.run([str(CI_DIR / "slurm-up")], env=env, capture_output=True, text=True, timeout=600)
    try:
        if up.returncode != 0:
            pytest.skip(f"could not start a one-node Slurm cluster (.ci/slurm-up): {up.stderr[-800:]}")
        yield
    finally:
        subprocess.run([str(CI_DIR / "slurm-down")], env=env, capture_output=True, timeout=120)


def pytest_collection_modifyitems(config, items):
    if find_liggghts() is not None:
        return
    skip = pytest.mark.skip(reason=f"LIGGGHTS is not installed: {INSTALL_HINT}")
    for item in items:
        if "liggghts" in item.keywords:
            item.add_marker(skip)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not report.skipped:
        return
    for marker, env in _REQUIRED.items():
        if marker in item.keywords and os.environ.get(env) == "1":
            reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
            report.outcome = "failed"
            report.longrepr = (f"a test marked `{marker}` was skipped while {env}=1 "
                               f"(CI must run every {marker} test): {reason}")
            return


@pytest.fixture(autouse=True)
def hangup_not_ignored(request):
    """A test that sends SIGHUP gets it handled: under `nohup make test` (or a CI step started
    by nohup) SIGHUP is inherited as ignored, and contactnet keeps a signal ignored on purpose
    ignored (engines.interrupt), so those tests would see no interruption. Only the modules
    that send SIGHUP (SENDS_SIGHUP = True) get the default disposition back, for the test's
    own duration; their subprocesses inherit it."""
    if not getattr(request.module, "SENDS_SIGHUP", False):
        yield
        return
    import signal
    previous = signal.getsignal(signal.SIGHUP)
    if previous is signal.SIG_IGN:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGHUP, previous)


@pytest.fixture(scope="module", params=["float()", "compiled"])
def parse_path(request):
    """The text dump tests of a module run on both row parsers: the small frames' (plain_parse,
    float(), no numba) and the compiled one (fastparse; pandas where numba is missing), by
    moving the size bounds that choose between them. Module-scoped: hypothesis tests may use it."""
    from contactnet.io import text_lines, text_rows

    small = request.param == "float()"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(text_rows, "SMALL_TOKENS", 2**62 if small else -1)
        patch.setattr(text_lines, "SMALL_LINES", 2**62 if small else -1)
        yield request.param
