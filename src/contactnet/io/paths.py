"""Dump files and glob patterns to a list of files in timestep order."""

from __future__ import annotations

import glob
from collections.abc import Sequence
from pathlib import Path

from contactnet.errors import ContactnetError
from contactnet.io.timestep_names import timestep_from_name
from contactnet.io.vtk import has_vtk_name

PathsLike = str | Path | Sequence[str | Path]
_GLOB_CHARS = set("*?[")


def expand_paths(paths: PathsLike) -> list[Path]:
    """Files and glob patterns ('post/atoms_*.txt') to a list of files in timestep order.

    Sorted by the last number in the file name when there is one (atoms_900 before
    atoms_1000), else by name. LIGGGHTS's *_boundingBox_* companions of VTK dumps are left
    out of pattern matches. Raises if a file is missing or a pattern matches nothing.
    """
    items = [paths] if isinstance(paths, (str, Path)) else list(paths)
    if not items:
        raise ContactnetError("no dump files given", fix="give a file or a pattern such as 'post/atoms_*.txt'")
    found: dict[Path, None] = {}
    for item in items:
        found.update(dict.fromkeys(_expand_one(str(item))))
    return sorted(found, key=_order_key)


def _expand_one(item: str) -> list[Path]:
    path = Path(item)
    if path.is_file():
        return [path]
    if path.is_dir():
        raise ContactnetError("a folder, not a dump file", item,
                              fix=f"give files or a pattern, e.g. '{Path(item) / 'atoms_*.txt'}'")
    if not _GLOB_CHARS & set(item):
        raise ContactnetError("dump file not found", item, fix="check the path")
    matches = [Path(m) for m in glob.glob(item) if Path(m).is_file()]
    if "boundingBox" not in item:
        matches = [m for m in matches if not (has_vtk_name(m) or m.suffix == ".vtr") or "_boundingBox_" not in m.name]
    if not matches:
        raise ContactnetError("no file matches the pattern", item, fix="check the folder and the pattern")
    return matches


def _order_key(path: Path) -> tuple[bool, int, str]:
    timestep = timestep_from_name(path)
    return (timestep is None, timestep or 0, str(path))


def describe(files: Sequence[Path]) -> str:
    """Files for a message: the one file, or the first and last and how many."""
    return str(files[0]) if len(files) == 1 else f"{files[0]} .. {files[-1]} ({len(files)} files)"
