"""The timestep in a dump's file name: LIGGGHTS writes `dump ... post/atoms_*.dump` as one
file per step with the step in place of the star."""

from __future__ import annotations

import re
from pathlib import Path

from contactnet.io.compression import strip_gzip_suffix


def timestep_from_name(path: Path) -> int | None:
    """The last run of digits in a file name, ignoring .gz and a textual extension."""
    name = strip_gzip_suffix(path.name)
    stem, dot, ext = name.rpartition(".")
    if dot and stem and not ext.isdigit():
        name = stem
    digits = re.findall(r"\d+", name)
    return int(digits[-1]) if digits else None
