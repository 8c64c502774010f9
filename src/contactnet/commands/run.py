"""`contactnet run CASE -o DIR`: run a case to a settled packing, then analyse it.

Exit status 0 when settled (and analysed), 1 when the time limit came first, 2 on an error.
"""

from __future__ import annotations

import argparse
import sys

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.launch import LAUNCHERS
from contactnet.commands.common_options import add_bins, add_engine, add_np, add_out, add_quiet


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="a case file (TOML)")
    add_out(parser, "the run folder (required)", required=True)
    add_np(parser)
    parser.add_argument("--launcher", choices=sorted(LAUNCHERS), default=None,
                        help="how LIGGGHTS is started on --np processes: mpirun (default for np > 1) or srun "
                             "(inside a Slurm allocation)")
    add_engine(parser)
    parser.add_argument("--initial", metavar="FILE", default=None,
                        help="a LIGGGHTS dump custom file whose particles replace the filling")
    parser.add_argument("--force", action="store_true", help="overwrite the outputs of a previous run in DIR")
    parser.add_argument("--no-analyze", action="store_true", help="stop after the run, skip the analysis")
    add_bins(parser)
    add_quiet(parser)


def main(args: argparse.Namespace) -> int:
    case = load_case(args.case)
    profile = LAUNCHERS[args.launcher]() if args.launcher else None
    record = run_case(case, args.out, engine=args.engine, np=args.np, initial=args.initial,
                      force=args.force, progress=not args.quiet, profile=profile)
    print(f"{record.engine} {record.engine_version}: {record.status} after {record.steps} steps "
          f"({record.simulated_time:.4g} s simulated, {record.wall_time:.1f} s wall), "
          f"{record.particles_final} particles, max speed {record.max_speed:.3g} m/s -> {args.out}")
    if record.status == "time_limit":
        print(f"contactnet run: warning: {record.message}\n  fix:   raise numerics.max_time in {case.source} "
              "(or relax numerics.settle_max_speed); the unsettled state is in the run folder", file=sys.stderr)
        return 1
    if args.no_analyze:
        return 0
    from contactnet.analysis.pipeline import analyze_run  # imported here: matplotlib is not needed for --no-analyze
    result = analyze_run(args.out, bins_deg=args.bins)
    for name, path in result.files.items():
        print(f"  {name}: {path}")
    return 0
