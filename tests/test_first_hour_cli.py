"""A user's first minutes with the command line: --version, `python -m contactnet`, a --help
that imports none of the heavy libraries, and the shipped cases (`contactnet cases`)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from contactnet import cli
from contactnet.case import load_case
from contactnet.case.shipped import CASE_SETS, copy_shipped, find_shipped, resolve_cases_dir, shipped_cases
from contactnet.errors import ContactnetError

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "pandas", "numba", "matplotlib")
ENV = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin", "CONTACTNET_NO_CACHE": "1"}   # conftest: no user cache


def _python(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=ENV, cwd=cwd, timeout=60)


def test_help_imports_no_heavy_library():
    # sys.modules after the parser ran is the honest measure: a lazy import that is not lazy shows here
    code = ("import sys\nfrom contactnet import cli\ntry:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "import json; print(json.dumps(sorted(m for m in sys.modules)))")
    done = _python("-c", code)
    assert done.returncode == 0, done.stderr
    loaded = json.loads(done.stdout.splitlines()[-1])
    assert "usage: contactnet" in done.stdout
    assert [m for m in HEAVY if m in loaded] == []
    assert "numpy" not in loaded


def test_version_and_python_dash_m(tmp_path):
    from contactnet import __version__

    done = _python("-m", "contactnet", "--version", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"contactnet {__version__}"
    # python -m runs the same dispatcher: a user error gives exit 2 and no traceback
    done = _python("-m", "contactnet", "check", "no_such_case.toml", cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "contactnet cases list" in done.stderr     # the fix names what exists, not a cases/ folder


def test_every_command_is_offered_and_parses():
    parser = cli.build_parser()
    for name in cli._COMMANDS:
        argv = {"cases": ["cases", "list"], "paper": ["paper"], "analyze": ["analyze", "x"],
                "check": ["check", "x.toml"]}.get(name, [name, "x.toml", "-o", "out"])
        assert parser.parse_args(argv).command == name


def test_shipped_sets_hold_loadable_cases():
    cases = shipped_cases()
    assert {c.set_name for c in cases} == set(CASE_SETS)
    for c in cases:
        assert load_case(c.path).particles.count > 0
    paper = {c.name for c in shipped_cases("paper")}
    assert paper == {c.name for c in shipped_cases("smoke")} and len(paper) == 6


def test_cases_list_and_copy_through_the_cli(tmp_path, capsys):
    assert cli.main(["cases", "list"]) == 0
    out = capsys.readouterr().out
    for c in shipped_cases():
        assert f"  {c.full_name}\n" in out
    assert cli.main(["cases", "copy", "smoke", str(tmp_path / "mine")]) == 0
    copied = sorted(p.name for p in (tmp_path / "mine").iterdir())
    assert copied == sorted(c.path.name for c in shipped_cases("smoke"))
    # an edited copy is never written over silently
    edited = tmp_path / "mine" / "cuboid_centric.toml"
    edited.write_text(edited.read_text() + "\n# mine\n")
    assert cli.main(["cases", "copy", "smoke/cuboid_centric", str(tmp_path / "mine")]) == 2
    assert "--force" in capsys.readouterr().err and edited.read_text().endswith("# mine\n")
    assert cli.main(["cases", "copy", "smoke/cuboid_centric", str(tmp_path / "mine"), "--force"]) == 0
    assert not edited.read_text().endswith("# mine\n")


def test_case_names_resolve_or_say_what_exists(tmp_path):
    assert [c.full_name for c in find_shipped("examples/annotated")] == ["examples/annotated"]
    assert [c.full_name for c in find_shipped("annotated")] == ["examples/annotated"]
    with pytest.raises(ContactnetError, match="several sets") as exc:
        find_shipped("cuboid_centric")
    assert "smoke/cuboid_centric" in exc.value.fix
    with pytest.raises(ContactnetError, match="no shipped case"):
        copy_shipped("smoke/nothing", tmp_path)
    # paper --cases: a folder, a set's name, or the checkout path of a set where none is here
    assert resolve_cases_dir("smoke") == resolve_cases_dir(ROOT / "cases" / "smoke").resolve()
    elsewhere = tmp_path / "empty"
    elsewhere.mkdir()
    assert resolve_cases_dir(elsewhere) == elsewhere
    with pytest.raises(ContactnetError, match="no folder of case files") as exc:
        resolve_cases_dir(tmp_path / "missing")
    assert "contactnet cases list" in exc.value.fix


def test_readme_shows_the_annotated_example_as_shipped():
    """The README's case-file block is the shipped example, so the two cannot drift apart
    (they did: the README's in-volume example gave an inlet speed its own comment ruled out)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    shipped = (ROOT / "cases/examples/annotated.toml").read_text(encoding="utf-8")
    assert f"```toml\n{shipped}```" in readme
    case = load_case(ROOT / "cases/examples/annotated.toml")
    assert case.filling.method == "in_volume" and case.filling.initial_speed == 0.0


@pytest.mark.reliability
@pytest.mark.parametrize("max_time, code", [("1.19", 2), ("1.21", 0)])
def test_check_refuses_a_max_time_shorter_than_the_insertion(tmp_path, max_time, code):
    # smoke cylinder_centric: 300 spheres at 250 per second take 1.2 s to insert
    text = (ROOT / "cases/smoke/cylinder_centric.toml").read_text()
    assert "max_time = 5" in text and "count = 300" in text and "rate" not in text   # the default rate, 250/s
    case = tmp_path / "short.toml"
    case.write_text(text.replace("max_time = 5", f"max_time = {max_time}"))
    done = _python("-m", "contactnet", "check", str(case), cwd=tmp_path)
    assert done.returncode == code, done.stderr
    if code:
        line = 1 + text.splitlines().index("max_time = 5")
        assert f"{case}, line {line}, key 'numerics.max_time'" in done.stderr
        assert "ends before the insertion" in done.stderr and "raise numerics.max_time above 1.2 s" in done.stderr
        assert "Traceback" not in done.stderr
    else:
        assert "ok: max_time leaves room for the whole insertion" in done.stdout


def test_readme_links_stay_inside_the_repository():
    import re

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#]+)\)", readme) + re.findall(r"`(\.\./[^`]+)`", readme)
    assert "docs/physics.md" in targets
    for target in targets:
        if "://" in target:
            continue
        path = (ROOT / target).resolve()
        assert ROOT in path.parents and path.exists(), f"README links {target}, which is not in the repository"


def test_readme_documents_the_environment_variables():
    from contactnet.engines.liggghts.binary import BINARY_ENV
    from contactnet.engines.liggghts.deck import TEMPLATES_ENV

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in (BINARY_ENV, TEMPLATES_ENV):
        assert f"| `{name}` |" in readme
