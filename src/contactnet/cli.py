"""The `contactnet` command line: check, generate, run, analyze, study, paper.

Each subcommand is a thin layer over a module; user errors (ContactnetError), operating-system
failures (a full disk, a read-only folder) and interruptions (Ctrl-C, SIGTERM, SIGHUP) are
printed without a traceback, as what happened, where and how to go on, and give exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from contactnet.engines.executors import Detached
from contactnet.engines.faults import setup_error
from contactnet.engines.interrupt import Interrupted, signals_interrupt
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
}


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = argparse.ArgumentParser(prog="contactnet", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in _COMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue    # a command whose module does not exist yet is simply not offered
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    return parser


def interrupted_message(exc: KeyboardInterrupt) -> str:
    """What an interruption stopped, where, and how to go on."""
    return (exc if isinstance(exc, Interrupted) else Interrupted()).report()


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
        print(f"contactnet {args.command}: error: {setup_error(exc, 'write or read a file').message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"contactnet {args.command}: {interrupted_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
