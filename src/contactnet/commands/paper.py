"""`contactnet paper`: reproduce the paper's six cases with several seeds and judge its claims."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from contactnet.case.shipped import resolve_cases_dir
from contactnet.errors import ContactnetError
from contactnet.paper.reproduce import SEED_STRIDE
from contactnet.commands import at_least
from contactnet.commands.cluster_options import add_executor_arguments, executor_from_args
from contactnet.commands.common_options import add_bins, add_engine, add_jobs, add_np, add_out, add_quiet, jobs_of


def _cases_dir(text: str) -> Path:
    """--cases: a folder or a shipped set (case.shipped.resolve_cases_dir), as an argparse type:
    a bad one is a usage error (exit 2) saying what there is."""
    try:
        return resolve_cases_dir(text)
    except ContactnetError as exc:
        raise argparse.ArgumentTypeError(f"{exc.what}; {exc.fix}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_out(parser, "output folder: runs/, figures/, claims.json, report.html (default runs/paper, "
                    "which is not committed; give results/paper explicitly to update the committed report)",
            default=Path("runs/paper"))
    parser.add_argument("--cases", type=_cases_dir, default="paper", metavar="DIR|SET",
                        help="a folder of case files, or a shipped set: paper (default) or smoke for the small "
                             "ones (`contactnet cases list`)")
    parser.add_argument("--seeds", type=at_least(1), default=3, metavar="N",
                        help=f"seeds per case: case.seed + {SEED_STRIDE} k, k = 0..N-1 (seeds 1 apart would share "
                             "LIGGGHTS's primes; default 3)")
    add_np(parser)
    add_jobs(parser, "runs")
    add_engine(parser)
    add_bins(parser)
    reuse = parser.add_mutually_exclusive_group()
    reuse.add_argument("--rerun", action="store_true", help="rerun cases whose settled runs exist")
    reuse.add_argument("--no-rerun", action="store_true",
                        help="refuse, instead of redoing, when an existing run does not match its case "
                             "(case hash, engine or np differ)")
    parser.add_argument("--force", action="store_true",
                        help="write over a report in -o that was made from other cases or fingerprints")
    parser.add_argument("--only", default="", help="comma-separated case names to run (default: all)")
    parser.add_argument("--modulus-case", default="cuboid_in_volume",
                        help="case rerun with the 'standard' effective modulus for the modulus row "
                             "(default cuboid_in_volume; 'none' to skip)")
    parser.add_argument("--modulus-seeds", type=at_least(0), default=1, help="seeds of the modulus variant (default 1)")
    parser.add_argument("--note", action="append", default=[],
                        help="a note for the report (repeatable), e.g. why a case was not run")
    parser.add_argument("--sweep", type=Path, default=None, metavar="FILE",
                        help="sweep the fill settings of a sweep file (e.g. studies/paper_fill_settings.toml) "
                             "instead: -o gets sweep.md and sweep.json (which verdicts change)")
    parser.add_argument("--ledger", type=Path, default=None, metavar="DIR",
                        help="record every analysed run in DIR (one small JSON per run, committable); with "
                             "--sweep also take runs from it, so a sweep goes on where an earlier sitting, "
                             "here or elsewhere, stopped (default for --sweep: the sweep file's `ledger`)")
    parser.add_argument("--max-runs", type=at_least(0), default=None, metavar="N",
                        help="with --sweep: run at most N new runs this time (runs found in run folders or the "
                             "ledger are free); points not yet complete are listed as pending, not judged")
    add_quiet(parser)
    add_executor_arguments(parser)


def main(args: argparse.Namespace) -> int:
    from contactnet.paper.reproduce import PaperOptions, reproduce

    only = tuple(s.strip() for s in args.only.split(",") if s.strip())
    modulus_case = None if args.modulus_case.lower() == "none" else args.modulus_case
    options = PaperOptions(out_dir=args.out, cases_dir=args.cases, seeds=args.seeds, np=args.np,
                           engine=args.engine, rerun=args.rerun, only=only, modulus_case=modulus_case,
                           modulus_seeds=args.modulus_seeds, progress=not args.quiet,
                           notes=tuple(args.note), jobs=jobs_of(args), no_rerun=args.no_rerun, force=args.force,
                           bins_deg=args.bins, ledger_dir=args.ledger, max_new_runs=args.max_runs)
    if args.max_runs is not None and args.sweep is None:
        raise ContactnetError("--max-runs limits the runs of a sweep", "--max-runs",
                              "give it with --sweep FILE, or leave it out")
    if args.sweep is not None:
        return sweep_main(args.sweep, options)
    result = reproduce(options, executor=executor_from_args(args, np=args.np, progress=not args.quiet))
    table = result.table
    width = max(len(c.key) for c in table.claims)
    for claim in table.claims:
        print(f"{claim.key:<{width}}  {claim.verdict}")
    if result.engine == "minidem":
        print("NOTE: made by the built-in mini DEM, not LIGGGHTS (the report says so in its header)")
    print(f"claims.json and report.html in {args.out} ({result.wall_time:.0f} s)")
    if result.failed:
        print(f"{len(result.failed)} run(s) failed:", file=sys.stderr)
        for line in result.failed:
            print(f"  {line}", file=sys.stderr)
        return 2
    return 0


def sweep_main(path: Path, options) -> int:
    """`contactnet paper --sweep FILE -o DIR`: run the sweep and print sweep.md."""
    from contactnet.paper.fill_sweep import load_sweep, run_sweep

    result = run_sweep(load_sweep(path), options.out_dir, options)
    print((Path(options.out_dir) / "sweep.md").read_text(encoding="utf-8"))
    if result.failed:
        print(f"{len(result.failed)} run(s) failed:", file=sys.stderr)
        for line in result.failed:
            print(f"  {line}", file=sys.stderr)
        return 2
    return 0
