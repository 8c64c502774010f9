"""`contactnet generate CASE -o DIR [--force]`: write the LIGGGHTS deck and meshes, run nothing.

The folder also gets a run.json with status "generated" (the case, its parameters, where the
deck's dumps will be), so that once LIGGGHTS has run the deck by hand, `contactnet analyze DIR`
takes the folder as a run folder: it reads the pair keywords, material and container from there.
"""

from __future__ import annotations

import argparse

from contactnet.case import load_case
from contactnet.commands.common_options import add_out
from contactnet.engines.faults import setup_error
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.lifecycle import UNKNOWN_VERSION
from contactnet.engines.liggghts.runner import LOG_NAME, deck_record_fields
from contactnet.engines.run_folder import RunRecord, claim_run_folder, write_record
from contactnet.physics.parameters import derive


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="a case file (TOML)")
    add_out(parser, "folder for in.deck and meshes (required)", required=True)
    parser.add_argument("--initial", metavar="FILE", default=None,
                        help="a LIGGGHTS dump custom file whose particles replace the filling")
    parser.add_argument("--force", action="store_true", help="overwrite the outputs of a previous run in DIR")


def generated_record(case, params, rendered) -> RunRecord:
    """The run.json of a generated deck: a run folder whose run has not happened here (status
    'generated'; LIGGGHTS's version and the outcome are unknown until someone runs it)."""
    command = ["liggghts", "-in", rendered.path.name, "-log", LOG_NAME]
    return RunRecord(case_name=case.name, case_file=str(case.source) if case.source else None,
                     case_text=case.text, engine="liggghts", engine_version=UNKNOWN_VERSION, command=command,
                     seed=case.seed, parameters=params.to_dict(), status="generated",
                     particles_requested=rendered.particles,
                     message=f"deck written by contactnet generate, to be run by hand: {' '.join(command)}",
                     extra={"log": LOG_NAME, **deck_record_fields(case, params, rendered)})


def main(args: argparse.Namespace) -> int:
    case = load_case(args.case)
    params = derive(case)
    # the folder is locked while the deck is written: a run into it cannot interleave
    with claim_run_folder(args.out, args.force) as out:
        try:
            rendered = render_deck(case, params, out, initial=args.initial)
            write_record(out, generated_record(case, params, rendered))
        except OSError as exc:
            raise setup_error(exc, "write the deck", out) from None
    for path in rendered.files:
        print(path)
    print(f"run it with: cd {out} && liggghts -in {rendered.path.name} -log {LOG_NAME}")
    print(f"then analyse it with: contactnet analyze {out}")
    return 0
