"""The `contactnet` command line: check, generate, run, analyze, study, paper, cases.

Each subcommand is a thin layer over a module; user errors (ContactnetError), operating-system
failures (a full disk, a read-only folder) and interruptions (Ctrl-C, SIGTERM, SIGHUP) are
printed without a traceback, as what happened, where and how to go on, and give exit status 2.

Only the module of the subcommand asked for is imported (and nothing heavy here), so that
`contactnet --help` and `contactnet --version` answer at once: numpy, scipy, pandas, numba and
matplotlib are loaded by the commands that need them.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

# One BLAS thread, set before numpy loads OpenBLAS: the analysis's matrix products are narrow
# (a bootstrap's sums, B x 9), where OpenBLAS's threads cost more than they give (a 3000-sphere
# `analyze --no-figures` took 2.0-2.6 s with them and 1.5-1.8 s without, 3 interleaved runs on 2
# busy cores), and contactnet's own kernels take the cores (contactnet.parallel). A value the
# user set wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from contactnet import __version__
from contactnet.commands.common_options import require_out
from contactnet.errors import ContactnetError

# The subcommands: name -> (module, help). Each module provides `add_arguments(parser)` and
# `main(args) -> int`; build_parser imports it only to offer the command.
_COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("contactnet.commands.check", "validate a case and print its derived parameters"),
    "generate": ("contactnet.commands.generate", "write the LIGGGHTS deck and meshes of a case"),
    "run": ("contactnet.commands.run", "run a case to a settled packing and analyse it"),
    "analyze": ("contactnet.commands.analyze", "analyse LIGGGHTS dumps: contact-network maps and statistics"),
    "study": ("contactnet.commands.study", "measure what accuracy costs in time"),
    "paper": ("contactnet.commands.paper", "reproduce the paper's six cases and test its claims"),
    "cases": ("contactnet.commands.cases", "list the shipped case files, or copy them into a folder"),
}


def _requested(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first word that is one), if any."""
    return next((word for word in argv if word in _COMMANDS), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand; given argv, only the subcommand it names gets its options
    (and its module imported), the others are listed by name and help alone."""
    import importlib

    wanted = None if argv is None else _requested(argv)
    parser = argparse.ArgumentParser(prog="contactnet", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"contactnet {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if argv is not None and name != wanted:
            continue
        module = importlib.import_module(module_name)
        module.add_arguments(p)
        p.set_defaults(_main=module.main, _parser=p)
    return parser


def interrupted_message(exc: KeyboardInterrupt) -> str:
    """What an interruption stopped, where, and how to go on."""
    from contactnet.engines.interrupt import Interrupted

    return (exc if isinstance(exc, Interrupted) else Interrupted()).report()


def main(argv: Sequence[str] | None = None) -> int:
    """Run one subcommand; its exit status (2 for an error a user can cause, printed without a traceback)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    require_out(args._parser, args)
    from contactnet.engines.executors import Detached
    from contactnet.engines.faults import setup_error
    from contactnet.engines.interrupt import signals_interrupt

    try:
        with signals_interrupt():
            return int(args._main(args) or 0)
    except ContactnetError as exc:
        print(f"contactnet {args.command}: error: {exc.message}", file=sys.stderr)
        return 2
    except Detached as exc:
        # --detach or --emit-sbatch: the runs were handed on, not failed
        print(f"contactnet {args.command}: {exc.message}", file=sys.stderr)
        return 0
    except OSError as exc:
        # a failure of the file system the command's own code did not expect: still no traceback
        where = getattr(args, "out", None)      # the output folder, where the error names no file
        print(f"contactnet {args.command}: error: {setup_error(exc, 'write or read a file', where).message}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"contactnet {args.command}: {interrupted_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
