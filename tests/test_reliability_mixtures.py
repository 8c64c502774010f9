"""Mixture mistakes through the real command line (`python -m contactnet.cli check CASE`): each
refused with exit status 2, no traceback, the file, line and key, and a fix."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.reliability

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "cases/examples/bidisperse_smoke.toml").read_text()

MISTAKES = {
    # name: (old text, new text, words of `what`, the key the location names)
    "negative_size": ("diameter = 0.0016", "diameter = -0.0016", "must be > 0", "types.small.diameter"),
    "fractions_off": ("number_fraction = 0.5\ndiameter = 0.0024", "number_fraction = 0.6\ndiameter = 0.0024",
                      "sum to 1.1", "types.small.number_fraction"),
    "friction_pair_missing": ("small-large = 0.35\n", "", "lacks the pair small-large", "friction"),
    "larger_than_container": ("diameter = 0.0024", "diameter = 0.03", "not smaller than the container",
                              "types.large.diameter"),
}


# each case through contactnet.cli.main as `python -m contactnet.cli check` runs it, all in one
# process (one interpreter start instead of one per mistake); exit status and stderr of each
_DRIVER = """
import contextlib, io, json, sys
from contactnet import cli
results = {}
for name, path in json.load(sys.stdin):
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = cli.main(["check", path])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
    results[name] = [code, err.getvalue()]
json.dump(results, sys.stdout)
"""


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """name -> (exit status, stderr) of `check` on each mistake; the first also as its own process."""
    tmp = tmp_path_factory.mktemp("mixtures")
    paths = {}
    for name, (old, new, _, _) in MISTAKES.items():
        assert old in BASE, old
        paths[name] = tmp / name / "bad.toml"
        paths[name].parent.mkdir()
        paths[name].write_text(BASE.replace(old, new, 1))
    # this checkout's package, whatever the folder the command runs in
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    done = subprocess.run([sys.executable, "-c", _DRIVER], input=json.dumps([(n, str(p)) for n, p in paths.items()]),
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    results = {name: tuple(v) for name, v in json.loads(done.stdout).items()}
    first = sorted(MISTAKES)[0]
    alone = subprocess.run([sys.executable, "-m", "contactnet.cli", "check", str(paths[first])], capture_output=True,
                           text=True, timeout=120, cwd=paths[first].parent, env=env)
    assert (alone.returncode, alone.stderr) == results[first]
    return results


@pytest.mark.parametrize("name", sorted(MISTAKES))
def test_mixture_mistake_is_refused_clearly(name, outcomes):
    _, _, what, key = MISTAKES[name]
    code, err = outcomes[name]
    assert code == 2, err
    assert "Traceback" not in err and what in err, err
    where = next(line for line in err.splitlines() if line.startswith("  where: "))
    assert "bad.toml" in where and f"key '{key}'" in where and "line " in where, where
    assert "  fix:   " in err
