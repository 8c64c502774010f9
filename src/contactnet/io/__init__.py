"""Dump readers and writers: LIGGGHTS/LAMMPS text dumps (plain or .gz) and VTK files.

Files are given as paths or glob patterns; a DumpSeries (series.py) holds their frames in
timestep order, knows the timesteps without parsing, and parses a frame only when it is asked
for. Which format a file is comes from the registry (formats.py): its suffix narrows the
candidates, its content decides, and format= overrides both. Every problem is a
ContactnetError naming the file, the timestep and the line.

What the frames hold:
- AtomFrame.columns: every per-atom column not used for id, positions, radii, velocities,
  by its dump name (type, mol, ix iy iz and proc as int64); repeated names become name#2.
  VTK arrays of three components are split as LIGGGHTS's text dump names them (f -> fx fy fz).
  For a triclinic box, AtomFrame.box holds the bounds as printed (the bounding box).
- ContactFrame.columns: each keyword read, by keyword ('force_tangential' (M, 3), 'delta'
  (M,), 'id' (M, 3) int64 with the periodic flag last). Without the `id` keyword, or in a
  local/gran/vtk file without ids, id_i and id_j are -1: match pos_i/pos_j to atoms instead.
- VTK points are float32 in LIGGGHTS's output: about 7 significant digits.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from contactnet.io.frames import AtomFrame, ContactFrame
    from contactnet.io.paths import PathsLike

__all__ = ["ATOMS", "CONTACTS", "FORMATS", "AtomFrame", "ContactFrame", "DumpSeries", "Format",
           "PAIR_KEYWORD_COLUMNS", "check_consistent", "detect", "expand_paths", "iter_atom_frames",
           "iter_contact_frames", "kind_of", "known_formats", "names_compute_columns", "pair_columns",
           "read_atoms", "read_contacts", "SortedDumps", "sort_by_kind", "write_atom_dump", "write_contact_dump"]

# The names this package offers from its modules, imported on first use (a module `__getattr__`):
# a command that needs one small module (check: the pair keywords) does not import the readers,
# the VTK formats and the writers by importing the package.
_LAZY = {"FORMATS": "formats", "Format": "formats", "Probe": "formats", "detect": "formats",
         "known_formats": "formats", "ATOMS": "frames", "CONTACTS": "frames", "AtomFrame": "frames",
         "ContactFrame": "frames", "PAIR_KEYWORD_COLUMNS": "pair_keywords", "pair_columns": "pair_keywords",
         "PathsLike": "paths", "expand_paths": "paths", "DumpSeries": "series", "SortedDumps": "series",
         "sort_by_kind": "series", "write_atom_dump": "writers", "write_contact_dump": "writers"}


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        return getattr(importlib.import_module(f"contactnet.io.{_LAZY[name]}"), name)
    if name == "dump_text":
        return importlib.import_module("contactnet.io.dump_text")
    raise AttributeError(f"module 'contactnet.io' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


# ---------------------------------------------------------------- what a file is

def kind_of(path: str | Path, *, format: str | None = None) -> str:
    """'atoms' or 'contacts': what a dump file holds, from its content (or its format=)."""
    from contactnet.io.formats import detect

    return detect(Path(path), format=format).kind


def names_compute_columns(path: str | Path, *, format: str | None = None) -> bool:
    """Whether a contact dump's columns are compute references (c_ID[k]) that only the compute's
    keywords explain; False for dumps that name their columns (our writer) and for VTK."""
    from contactnet.io import dump_text
    from contactnet.io.formats import Probe, detect
    from contactnet.io.frames import CONTACTS

    path = Path(path)
    return detect(path, CONTACTS, format).name == "dump-local" and dump_text.compute_columns(Probe(path).head)


# ---------------------------------------------------------------- public readers

def iter_atom_frames(paths: PathsLike, *, radius: float | None = None, skip_incomplete: bool = False,
                     format: str | None = None) -> Iterator[AtomFrame]:
    """Yield the AtomFrames of `dump custom` text (.gz too) or custom/vtk files, one at a time.

    Files are taken in expand_paths order and frames in file order. radius is the constant
    sphere radius for dumps with neither a radius nor a diameter column. skip_incomplete
    drops, with a warning, a truncated last frame of the last file; any other truncated
    frame is an error. format names a registered format instead of detecting it.
    """
    from contactnet.io.frames import ATOMS
    from contactnet.io.series import DumpSeries

    return iter(DumpSeries(paths, ATOMS, radius=radius, skip_incomplete=skip_incomplete, format=format))


def read_atoms(paths: PathsLike, *, frame: int | str = "last", radius: float | None = None,
               skip_incomplete: bool = False, format: str | None = None) -> AtomFrame:
    """Read one AtomFrame: frame='last' or a timestep (error listing the timesteps there are).

    'last' reads the files from the end and parses only the frame it returns, so memory
    holds one frame whatever the size of the dump.
    """
    from contactnet.io.frames import ATOMS
    from contactnet.io.series import DumpSeries

    return DumpSeries(paths, ATOMS, radius=radius, skip_incomplete=skip_incomplete, format=format).select(frame)


def iter_contact_frames(paths: PathsLike, *, keywords: Sequence[str] | str | None,
                        skip_incomplete: bool = False, format: str | None = None) -> Iterator[ContactFrame]:
    """Yield the ContactFrames of compute pair/gran/local dumps (dump local text, .gz, or
    local/gran/vtk), one at a time.

    keywords: the keywords of the compute line, in any order (they fix what c_ID[k] means);
    None is allowed for dumps whose header names the columns (our writer) and for VTK.
    """
    from contactnet.io.frames import CONTACTS
    from contactnet.io.series import DumpSeries

    return iter(DumpSeries(paths, CONTACTS, keywords=keywords, skip_incomplete=skip_incomplete, format=format))


def read_contacts(paths: PathsLike, *, keywords: Sequence[str] | str | None, frame: int | str = "last",
                  skip_incomplete: bool = False, format: str | None = None) -> ContactFrame:
    """Read one ContactFrame: frame='last' or a timestep, as read_atoms."""
    from contactnet.io.frames import CONTACTS
    from contactnet.io.series import DumpSeries

    return DumpSeries(paths, CONTACTS, keywords=keywords, skip_incomplete=skip_incomplete,
                      format=format).select(frame)


def check_consistent(atoms: AtomFrame, contacts: ContactFrame) -> None:
    """Raise unless the contacts belong to the atom frame: same timestep, and every contact id
    (ids of -1, unknown in VTK dumps without ids, are not checked) is an atom of the frame."""
    import numpy as np

    from contactnet.errors import ContactnetError, locate

    where = f"{locate(contacts.source or 'contacts', timestep=contacts.timestep)} vs " \
            f"{locate(atoms.source or 'atoms', timestep=atoms.timestep)}"
    if atoms.timestep != contacts.timestep:
        raise ContactnetError(f"the atom frame is from timestep {atoms.timestep}, the contacts from "
                              f"timestep {contacts.timestep}", where,
                              fix="read both at the same timestep (frame=...)")
    ids = np.concatenate([contacts.id_i, contacts.id_j])
    ids = ids[ids >= 0]
    absent = np.unique(ids[~np.isin(ids, atoms.ids)])
    if absent.size:
        shown = " ".join(map(str, absent[:10])) + (" ..." if absent.size > 10 else "")
        raise ContactnetError(f"{absent.size} atom id(s) in the contacts are not in the atom frame: {shown}",
                              where, fix="use atom and contact dumps of the same run and timestep")
