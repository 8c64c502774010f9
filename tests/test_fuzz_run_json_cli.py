"""Hypothesis fuzzers of run.json and of the command-line options (issue 12's reliability suite).

- run.json: any mangled record (a real one with values replaced, keys dropped, types changed,
  bytes cut or flipped) read by read_record, by the reuse check and by `contactnet analyze`
  gives a RunRecord, a verdict or the project's error: never another exception.
- the CLI: any argument list built from the real subcommands and options with odd values
  (0, -1, nan, inf, 1e300, empty, a newline, a missing path) exits 0 or 2 (argparse's usage error
  is 2 as well) and prints no traceback.
"""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactnet.analysis.provenance import reuse_verdict
from contactnet.case import load_case
from contactnet.cli import main as cli_main
from contactnet.engines.run_folder import RunRecord, read_record, write_record
from contactnet.errors import ContactnetError

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases" / "smoke" / "cuboid_centric.toml"

pytestmark = pytest.mark.reliability


def _good_record() -> dict:
    case = load_case(SMOKE)
    with tempfile.TemporaryDirectory() as tmp:
        write_record(Path(tmp), RunRecord(case.name, str(SMOKE), case.text, "minidem", "0.1.0", ["x"], case.seed,
                                          {"timestep": 1e-5}, status="settled"))
        return json.loads((Path(tmp) / "run.json").read_text())


GOOD = _good_record()
ODD_VALUES = st.sampled_from([None, 0, -1, 1e300, float("nan"), "", "x\ny", [], {}, [1, "a"], {"a": None}, True,
                              "settled", "running", 2 ** 70, -0.0])


@st.composite
def mangled_records(draw):
    data = json.loads(json.dumps(GOOD))
    for _ in range(draw(st.integers(1, 4))):
        key = draw(st.sampled_from(sorted(data) or ["case_name"]))
        action = draw(st.sampled_from(["drop", "replace", "nest"]))
        if action == "drop":
            data.pop(key, None)
        elif action == "replace":
            data[key] = draw(ODD_VALUES)
        else:
            data[key] = {"inner": draw(ODD_VALUES)}
    text = json.dumps(data, allow_nan=True)
    if draw(st.booleans()):
        cut = draw(st.integers(0, len(text)))
        text = text[:cut]
    return text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mangled_records())
def test_a_mangled_run_json_gives_a_record_or_the_projects_error(text):
    case = load_case(SMOKE)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "run.json").write_text(text)
        try:
            record = read_record(folder)
            assert isinstance(record, RunRecord)
        except ContactnetError as exc:
            assert exc.what and exc.where
        verdict = reuse_verdict(folder, case, "minidem", 1)      # never raises: a bad record is not reusable
        assert isinstance(verdict.reusable, bool)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mangled_records())
def test_analyze_of_a_folder_with_a_mangled_run_json_exits_2_without_traceback(text):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run"
        (folder / "post").mkdir(parents=True)
        (folder / "run.json").write_text(text)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli_main(["analyze", str(folder), "-o", str(Path(tmp) / "out")])
        assert code == 2 and "Traceback" not in err.getvalue()


ODD_OPTION_VALUES = ["0", "-1", "nan", "inf", "1e300", "", "x\ny", "/nonexistent/path", "2.5", "auto", "--"]
COMMANDS = {
    "check": ["--help-never"],
    "generate": ["-o", "--force"],
    "run": ["-o", "--np", "--engine", "--launcher", "--initial", "--force"],
    "analyze": ["-o", "--frame", "--contacts-from", "--pair-keywords", "--radius", "--bins", "--tolerance",
                "--bootstrap", "--seed", "--modulus"],
    "study": ["--vary", "-o", "--jobs", "--engine"],
    "paper": ["-o", "--seeds", "--jobs", "--np", "--cases", "--engine", "--modulus-seeds"],
}


@st.composite
def argument_lists(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    args = [command]
    if command != "analyze" and draw(st.booleans()):
        args.append(draw(st.sampled_from([str(SMOKE), "/nonexistent.toml", "", "x\ny"])))
    for _ in range(draw(st.integers(0, 3))):
        option = draw(st.sampled_from(COMMANDS[command]))
        args.append(option)
        if draw(st.integers(0, 4)):
            args.append(draw(st.sampled_from(ODD_OPTION_VALUES)))
    return args


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(argument_lists())
def test_odd_options_exit_0_or_2_without_traceback(args):
    """Option values that can do no work (or a missing case) never reach a traceback. Anything
    that would start a real run is kept out: every case path here is refused before a run, or the
    output goes into a fresh temporary folder and the values make the command refuse early."""
    # every output inside the temporary folder: each -o value is replaced, and the command runs
    # there, so an option value taken as an output folder (`-o -o auto`) cannot land in the checkout
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        for i in [k for k, a in enumerate(args) if a == "-o"]:
            if i + 1 < len(args):
                args[i + 1] = str(Path(tmp) / "out")
        if args[0] in ("run", "study", "paper") and "--np" not in args and "--jobs" not in args:
            # only refusals are fuzzed for the commands that run engines: a value that cannot be run
            args += ["--np", "0"]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli_main(args)
            except SystemExit as exc:          # argparse's own exit (usage error, --help)
                code = exc.code
        assert code in (0, 2), (args, err.getvalue()[-400:])
        assert "Traceback" not in err.getvalue(), args
