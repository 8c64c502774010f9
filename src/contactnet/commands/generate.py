"""`contactnet generate CASE -o DIR [--force]`: write the LIGGGHTS deck and meshes, run nothing."""

from __future__ import annotations

import argparse

from contactnet.case import load_case
from contactnet.commands.common_options import add_out
from contactnet.engines.faults import setup_error
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.run_folder import claim_run_folder
from contactnet.physics.parameters import derive


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="a case file (TOML)")
    add_out(parser, "folder for in.deck and meshes (required)", required=True)
    parser.add_argument("--initial", metavar="FILE", default=None,
                        help="a LIGGGHTS dump custom file whose particles replace the filling")
    parser.add_argument("--force", action="store_true", help="overwrite the outputs of a previous run in DIR")


def main(args: argparse.Namespace) -> int:
    case = load_case(args.case)
    params = derive(case)
    # the folder is locked while the deck is written: a run into it cannot interleave
    with claim_run_folder(args.out, args.force) as out:
        try:
            rendered = render_deck(case, params, out, initial=args.initial)
        except OSError as exc:
            raise setup_error(exc, "write the deck", out) from None
    for path in rendered.files:
        print(path)
    print(f"run it with: cd {out} && liggghts -in {rendered.path.name}")
    return 0
