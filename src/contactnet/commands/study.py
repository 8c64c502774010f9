"""`contactnet study CASE --vary NAME=v1,v2 [--vary ...] -o DIR`: what accuracy costs in time."""

from __future__ import annotations

import argparse
import sys

from contactnet.case import load_case
from contactnet.study.entry import study_case
from contactnet.study.grid import PARAMETER_HELP, build_axes, expand_grid
from contactnet.commands.cluster_options import add_executor_arguments, executor_from_args
from contactnet.commands.common_options import add_engine, add_jobs, add_out, add_quiet, jobs_of


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", help="case file (TOML)")
    parser.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2,...",
                        help="a parameter and its values; several flags make a grid. "
                        + "; ".join(f"{k}: {v}" for k, v in PARAMETER_HELP.items()))
    add_out(parser, "study folder, required (rerun to resume)", required=True)
    add_engine(parser)
    add_jobs(parser, "points")
    parser.add_argument("--dry-run", action="store_true", help="list the points and stop")
    parser.add_argument("--no-rerun", action="store_true",
                        help="refuse, instead of redoing, when the study in -o was run with another case or engine")
    add_quiet(parser)
    add_executor_arguments(parser)


def main(args: argparse.Namespace) -> int:
    axes = build_axes(args.vary)
    case = load_case(args.case)
    if args.dry_run:
        for point in expand_grid(axes):
            print(point)
        return 0
    outcome = study_case(case, args.vary, args.out, engine=args.engine, jobs=jobs_of(args),
                         progress=not args.quiet, no_rerun=args.no_rerun,
                         executor=executor_from_args(args, progress=not args.quiet))
    paths = outcome.files
    if not args.quiet:
        for name, path in paths.items():
            print(f"{name}: {path}", file=sys.stderr)
    print(paths["md"].read_text(encoding="utf-8"))
    failed = outcome.failed
    if failed:
        print(f"{len(failed)} task(s) failed (set-up failures are retried by the next run):", file=sys.stderr)
        for line in failed:
            print(f"  {line}", file=sys.stderr)
        return 2
    return 0
