"""The options several subcommands share, defined once so that one thing has one name, one
default and one help text everywhere: -o/--out, --quiet, --engine, --np, --jobs, --bins.

Spellings that an earlier version used (`--output`, `--no-progress`) still work as deprecated
aliases: they set the same value, and --help lists them as deprecated with the option that
replaces them. They print nothing when used: a command's stderr stays its one message (what
went wrong, where, how to fix it), which scripts and the reliability suite read.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, Sequence

from contactnet.commands import at_least

# The engines a run can name: kept equal to engines.base.ENGINES by a test (this module must
# stay light: it is imported to build the parser, before any engine is needed).
ENGINE_CHOICES = ("auto", "liggghts", "minidem")
ENGINE_HELP = "simulation engine: liggghts, minidem, or auto: LIGGGHTS when installed, else the mini DEM (default auto)"
DEFAULT_BINS_DEG = 2.0


class DeprecatedAlias(argparse.Action):
    """An old spelling of an option: stores like the new one (a value, or True for a flag); its
    help says which option replaces it."""

    def __init__(self, option_strings: Sequence[str], dest: str, replacement: str, flag: bool = False,
                 **kwargs: Any):
        self.replacement, self.flag = replacement, flag
        kwargs.setdefault("help", f"deprecated spelling of {replacement}")
        super().__init__(option_strings, dest, nargs=0 if flag else None, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, True if self.flag else values)


def add_out(parser: argparse.ArgumentParser, help: str, *, required: bool = False,
            default: Path | None = None) -> None:
    """-o/--out DIR (args.out, a Path), with --output as its deprecated alias. A required folder
    is checked after parsing (argparse cannot require one of two spellings)."""
    parser.add_argument("-o", "--out", type=Path, default=default, metavar="DIR", help=help)
    parser.add_argument("--output", dest="out", type=Path, action=DeprecatedAlias, replacement="-o/--out",
                        metavar="DIR")
    if required:
        parser.set_defaults(_required_out=True)


def require_out(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The usage error of a missing -o/--out for a subcommand whose add_out said required."""
    if getattr(args, "_required_out", False) and args.out is None:
        parser.error("the following arguments are required: -o/--out")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """--quiet (args.quiet): no progress bars or lines; --no-progress is its deprecated alias."""
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--no-progress", dest="quiet", action=DeprecatedAlias, replacement="--quiet", flag=True)


def add_engine(parser: argparse.ArgumentParser) -> None:
    """--engine auto|liggghts|minidem (args.engine), default auto for every subcommand."""
    parser.add_argument("--engine", choices=ENGINE_CHOICES, default="auto", help=ENGINE_HELP)


def add_np(parser: argparse.ArgumentParser) -> None:
    """--np N (args.np): LIGGGHTS processes per run, default 1."""
    parser.add_argument("--np", type=at_least(1), default=1, metavar="N",
                        help="LIGGGHTS processes per run (mpirun -np; default 1)")


def add_jobs(parser: argparse.ArgumentParser, what: str) -> None:
    """--jobs N (args.jobs): runs at once; default one per core, divided by --np where it exists."""
    parser.add_argument("--jobs", type=at_least(1), default=None, metavar="N",
                        help=f"{what} at once, each its own engine process (default: one per core, "
                             "divided by --np; --jobs 2 --np 1 keeps both cores of a 2-core machine busy)")


def jobs_of(args: argparse.Namespace) -> int:
    """The --jobs to use: as given, else the cores divided by the processes of each run."""
    if args.jobs is not None:
        return args.jobs
    return max(1, (os.cpu_count() or 1) // getattr(args, "np", 1))


def bins_type(text: str) -> float:
    """--bins: a cell size in degrees that divides 180 (checked here, so a bad one never reaches the analysis)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    cells = 180.0 / value if value > 0 else 0.0
    if not math.isfinite(value) or value <= 0 or value > 180 or abs(cells - round(cells)) > 1e-9:
        raise argparse.ArgumentTypeError(f"--bins takes a cell size in degrees that divides 180 (e.g. 2, 3, 5, 10), "
                                         f"not {text!r}")
    return value


def add_bins(parser: argparse.ArgumentParser) -> None:
    """--bins DEG (args.bins): the (phi, theta) cell size of the maps, default 2 degrees as in the paper."""
    parser.add_argument("--bins", type=bins_type, default=DEFAULT_BINS_DEG, metavar="DEG",
                        help=f"cell size of the maps in degrees, dividing 180 (default {DEFAULT_BINS_DEG:g}, the "
                             "paper's; 5 or 10 fill the cells of a few hundred spheres)")
