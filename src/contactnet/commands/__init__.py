"""One module per CLI subcommand: add_arguments(parser) and main(args)."""

from __future__ import annotations

import argparse
from typing import Callable


def at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type for a whole-number option such as --np or --seeds: argparse then reports
    a bad value as `contactnet run: error: argument --np: ...` with the usage line, exit 2."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be at least {minimum}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse
