"""`contactnet run CASE -o DIR`: run a case to a settled packing, then analyse it.

Exit status 0 when settled (and analysed), 1 when the time limit came first, 2 on an error.
With --executor slurm the same work is one Slurm task; its output is printed here when it ends.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from pathlib import Path

from contactnet.case import load_case
from contactnet.case.fingerprint import case_hash
from contactnet.engines import run_case
from contactnet.engines.executors import Calls
from contactnet.engines.faults import setup_error
from contactnet.engines.launch import LAUNCHERS, Mpirun
from contactnet.commands.cluster_options import add_executor_arguments, executor_from_args
from contactnet.commands.common_options import add_bins, add_engine, add_np, add_out, add_quiet
from contactnet.errors import ContactnetError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="a case file (TOML)")
    add_out(parser, "the run folder (required)", required=True)
    add_np(parser)
    parser.add_argument("--launcher", choices=sorted(LAUNCHERS), default=None,
                        help="how LIGGGHTS is started on --np processes: mpirun (default for np > 1) or srun "
                             "(inside a Slurm allocation)")
    parser.add_argument("--hostfile", metavar="FILE", default=None,
                        help="an MPI hostfile: mpirun starts the --np ranks on its hosts (plain MPI across machines)")
    add_engine(parser)
    parser.add_argument("--initial", metavar="FILE", default=None,
                        help="a LIGGGHTS dump custom file whose particles replace the filling")
    parser.add_argument("--force", action="store_true", help="overwrite the outputs of a previous run in DIR")
    parser.add_argument("--no-analyze", action="store_true", help="stop after the run, skip the analysis")
    add_bins(parser)
    add_quiet(parser)
    add_executor_arguments(parser)


def _profile(args: argparse.Namespace):
    """The launch profile the options ask for (None: the engine's default)."""
    if args.hostfile is not None:
        if args.launcher == "srun":
            raise ContactnetError("--hostfile is for mpirun; srun takes its hosts from the Slurm allocation",
                                  "--hostfile", "drop --hostfile, or use --launcher mpirun")
        profile = Mpirun(hostfile=Path(args.hostfile))
        profile.check(args.np)      # a missing hostfile is said before anything is written
        return profile
    return LAUNCHERS[args.launcher]() if args.launcher else None


def run_and_analyze(args: argparse.Namespace) -> int:
    """The run and its analysis, printing what `contactnet run` prints; the exit status."""
    case = load_case(args.case)
    record = run_case(case, args.out, engine=args.engine, np=args.np, initial=args.initial,
                      force=args.force, progress=not args.quiet, profile=_profile(args))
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
    try:
        result = analyze_run(args.out, bins_deg=args.bins)
    except (ContactnetError, OSError) as exc:
        # the run itself is done and kept: say so, and how to analyse it without running it again
        again = f"analyse the run without running it again: contactnet analyze {args.out}"
        if isinstance(exc, ContactnetError):
            error, fix = exc, (f"{exc.fix}; then {again}" if exc.fix else again)
        else:
            error = setup_error(exc, "write the analysis", args.out, then=again)
            fix = error.fix
        raise ContactnetError(f"the run {record.status} and is kept in {args.out}, but its analysis failed: {error.what}",
                              error.where, fix) from None
    for name, path in result.files.items():
        print(f"  {name}: {path}")
    return 0


def run_captured(args: argparse.Namespace) -> tuple[int, str, str]:
    """run_and_analyze in a Slurm task: its exit status and what it printed, to print here."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run_and_analyze(args)
    return code, out.getvalue(), err.getvalue()


def main(args: argparse.Namespace) -> int:
    executor = executor_from_args(args, np=args.np, progress=not args.quiet)
    if executor.name == "local":
        return run_and_analyze(args)
    _profile(args)
    output = Path(args.out).resolve()
    # the task runs from the submission folder (sbatch's default): absolute paths all the same
    remote = argparse.Namespace(**{**vars(args), "out": output, "case": str(Path(args.case).resolve()),
                                   "initial": str(Path(args.initial).resolve()) if args.initial else None,
                                   "quiet": True})
    calls = Calls(run_captured, [(remote,)], [f"run {output.name}"],
                  [f"run {output} {case_hash(load_case(args.case))} {args.engine} np{args.np}"],
                  what=f"contactnet run {Path(args.case).name}", where=str(output),
                  fix="run the same command again to collect or resubmit it",
                  state_dir=output.with_name(output.name + ".slurm"))
    code, out, err = executor.run(calls)[0]
    sys.stdout.write(out)
    sys.stderr.write(err)
    return code
