"""`contactnet cases list [SET]` and `contactnet cases copy NAME DIR`: the shipped case files
(case.shipped), so that a user of the wheel has the paper's and the smoke cases to start from."""

from __future__ import annotations

import argparse

from contactnet.case.shipped import CASE_SETS, copy_shipped, shipped_cases


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True)
    listing = actions.add_parser("list", help="list the shipped cases", description="list the shipped cases")
    listing.add_argument("set", nargs="?", choices=tuple(CASE_SETS), help="only this set")
    copying = actions.add_parser("copy", help="copy shipped cases into a folder",
                                 description="copy shipped cases into a folder, to edit and run them")
    copying.add_argument("name", metavar="NAME", help="a set (paper, smoke, examples) or one case (smoke/cuboid_centric)")
    copying.add_argument("dir", metavar="DIR", help="the folder to copy into (made if missing)")
    copying.add_argument("--force", action="store_true", help="write over files of the same name in DIR")


def main(args: argparse.Namespace) -> int:
    if args.action == "list":
        current = None
        for case in shipped_cases(args.set):
            if case.set_name != current:
                current = case.set_name
                print(f"{current}: {CASE_SETS[current]}")
            print(f"  {case.full_name}")
        return 0
    for path in copy_shipped(args.name, args.dir, force=args.force):
        print(path)
    print(f"check one with: contactnet check {path}")
    return 0
