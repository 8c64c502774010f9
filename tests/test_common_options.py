"""One name, one default and one help text per thing across the subcommands (commands/common_options)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from contactnet import cli
from contactnet.commands.common_options import ENGINE_CHOICES, jobs_of
from contactnet.engines.base import ENGINES
from contactnet.paper.reproduce import SEED_STRIDE

# A minimal valid command line per subcommand that takes the option.
WITH_OUT = {"generate": ["generate", "c.toml"], "run": ["run", "c.toml"], "study": ["study", "c.toml"],
            "analyze": ["analyze", "x"], "paper": ["paper"]}
WITH_ENGINE = ("run", "study", "paper")


def _parse(argv: list[str]):
    return cli.build_parser(argv).parse_args(argv)


def test_engine_choices_are_the_engines():
    assert ENGINE_CHOICES == ENGINES


@pytest.mark.parametrize("name", sorted(WITH_OUT))
def test_out_has_one_spelling_and_the_old_one_still_works(name, capsys):
    assert _parse(WITH_OUT[name] + ["-o", "a"]).out == Path("a")
    assert _parse(WITH_OUT[name] + ["--out", "b"]).out == Path("b")
    assert capsys.readouterr().err == ""
    assert _parse(WITH_OUT[name] + ["--output", "c"]).out == Path("c")
    assert capsys.readouterr().err == ""          # stderr stays the command's one message
    with pytest.raises(SystemExit):
        cli.main([WITH_OUT[name][0], "--help"])
    assert "deprecated spelling of -o/--out" in " ".join(capsys.readouterr().out.split())


def test_a_required_out_is_still_required(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "c.toml"])
    assert exc.value.code == 2
    assert "required: -o/--out" in capsys.readouterr().err


@pytest.mark.parametrize("name", WITH_ENGINE)
def test_engine_and_jobs_defaults_agree(name):
    argv = WITH_OUT[name] + ["-o", "x"]
    args = _parse(argv)
    assert args.engine == "auto"
    if name != "run":
        assert jobs_of(args) == max(1, (os.cpu_count() or 1) // getattr(args, "np", 1))
        assert jobs_of(_parse(argv + ["--jobs", "3"])) == 3


def test_jobs_default_divides_the_cores_by_np():
    args = _parse(["paper", "--np", str(os.cpu_count() or 1)])
    assert jobs_of(args) == 1


def test_quiet_is_the_one_spelling_no_progress_its_alias(capsys):
    argv = ["run", "c.toml", "-o", "x"]
    assert not _parse(argv).quiet
    assert _parse(argv + ["--quiet"]).quiet
    assert _parse(argv + ["--no-progress"]).quiet
    assert capsys.readouterr().err == ""
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    assert "deprecated spelling of --quiet" in " ".join(capsys.readouterr().out.split())
    assert _parse(["study", "c.toml", "-o", "x", "--quiet"]).quiet and _parse(["paper", "--quiet"]).quiet


@pytest.mark.parametrize("argv", [["run", "c.toml", "-o", "x"], ["paper"], ["analyze", "x"]])
def test_bins_everywhere_with_one_check(argv, capsys):
    assert _parse(argv).bins == 2.0
    assert _parse(argv + ["--bins", "5"]).bins == 5.0
    with pytest.raises(SystemExit):
        _parse(argv + ["--bins", "7"])
    assert "divides 180" in capsys.readouterr().err


def test_paper_seeds_help_matches_the_seed_stride(capsys):
    with pytest.raises(SystemExit):
        cli.main(["paper", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"case.seed + {SEED_STRIDE} k" in help_text
    # the default --cases is the shipped set, found wherever contactnet is installed
    assert _parse(["paper"]).cases.is_dir()


def test_a_bad_cases_folder_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["paper", "--cases", "no_such_folder"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "no folder of case files 'no_such_folder'" in err and "contactnet cases list" in err
