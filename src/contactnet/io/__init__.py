"""Dump readers and writers: LIGGGHTS/LAMMPS text dumps (plain or .gz) and VTK files.

Files are given as paths or glob patterns; frames come one at a time in timestep order,
parsed only when needed. The format follows the extension: .vtk, .vtu, .vtp are VTK,
anything else is a text dump (gzipped or not, recognised by its first bytes). Every problem
is a ContactnetError naming the file, the timestep and the line.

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

import glob
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io import dump_text, vtk
from contactnet.io.dump_text import PendingFrame, TruncatedFrame
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.io.pair_keywords import PAIR_KEYWORD_COLUMNS, pair_columns
from contactnet.io.writers import write_atom_dump, write_contact_dump

__all__ = ["AtomFrame", "ContactFrame", "PAIR_KEYWORD_COLUMNS", "check_consistent", "expand_paths",
           "iter_atom_frames", "iter_contact_frames", "pair_columns", "read_atoms", "read_contacts",
           "write_atom_dump", "write_contact_dump"]

PathsLike = str | Path | Sequence[str | Path]
_Scanner = Callable[[Path], Iterator[PendingFrame]]
_GLOB_CHARS = set("*?[")


# ---------------------------------------------------------------- paths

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
        matches = [m for m in matches if not (vtk.is_vtk(m) or m.suffix == ".vtr") or "_boundingBox_" not in m.name]
    if not matches:
        raise ContactnetError("no file matches the pattern", item, fix="check the folder and the pattern")
    return matches


def _order_key(path: Path) -> tuple[bool, int, str]:
    timestep = dump_text.timestep_from_name(path)
    return (timestep is None, timestep or 0, str(path))


# ---------------------------------------------------------------- frame sources

def _scanner(text_scan: Callable, vtk_scan: Callable, option) -> _Scanner:
    """path -> pending frames, by the VTK or the text module according to the extension."""
    return lambda path: (vtk_scan if vtk.is_vtk(path) else text_scan)(path, option)


def _atom_scanner(radius: float | None) -> _Scanner:
    return _scanner(dump_text.scan_atom_frames, vtk.scan_atom_frames, _check_radius(radius))


def _contact_scanner(keywords: Sequence[str] | str | None) -> _Scanner:
    return _scanner(dump_text.scan_contact_frames, vtk.scan_contact_frames, keywords)


def _skippable(exc: TruncatedFrame, may_skip: bool) -> bool:
    """Whether to drop a truncated frame (warning about it): only the end of the last file."""
    if not (may_skip and exc.at_end):
        return False
    warnings.warn(f"skipped an incomplete last frame: {exc.what} ({exc.where})", stacklevel=4)
    return True


def _guarded(pending: Iterator[PendingFrame], may_skip: bool) -> Iterator[PendingFrame]:
    try:
        yield from pending
    except TruncatedFrame as exc:
        if not _skippable(exc, may_skip):
            raise


def _load(pending: PendingFrame, may_skip: bool) -> AtomFrame | ContactFrame | None:
    try:
        return pending.load()
    except TruncatedFrame as exc:
        if not _skippable(exc, may_skip):
            raise
        return None


def _pending(files: list[Path], scan: _Scanner, skip_incomplete: bool) -> Iterator[tuple[PendingFrame, bool]]:
    for k, path in enumerate(files):
        may_skip = skip_incomplete and k == len(files) - 1
        for pending in _guarded(scan(path), may_skip):
            yield pending, may_skip


def _iterate(files: list[Path], scan: _Scanner, skip_incomplete: bool) -> Iterator:
    for pending, may_skip in _pending(files, scan, skip_incomplete):
        frame = _load(pending, may_skip)
        if frame is not None:
            yield frame


def _select(files: list[Path], scan: _Scanner, frame: int | str, skip_incomplete: bool):
    wanted = _frame_choice(frame)
    if wanted == "last":
        return _last(files, scan, skip_incomplete)
    seen: list[int] = []
    for pending, may_skip in _pending(files, scan, skip_incomplete):
        if pending.timestep == wanted:
            found = _load(pending, may_skip)
            if found is not None:
                return found
        seen.append(pending.timestep)
    raise ContactnetError(f"no frame with timestep {wanted}; available: {_list_timesteps(seen)}",
                          _describe(files), fix="pick one of the available timesteps, or frame='last'")


def _last(files: list[Path], scan: _Scanner, skip_incomplete: bool):
    """The last complete frame, reading files from the last backwards: earlier files are not
    opened once a later one has a frame, and frames before the last are scanned, not parsed."""
    for k in range(len(files) - 1, -1, -1):
        may_skip = skip_incomplete and k == len(files) - 1
        last: PendingFrame | None = None
        for pending in _guarded(scan(files[k]), may_skip):
            last = pending
        if last is not None and (frame := _load(last, may_skip)) is not None:
            return frame
    raise ContactnetError("no complete frame in the dump files", _describe(files),
                          fix="the run wrote no complete frame yet; let it run longer")


def _frame_choice(frame: int | str) -> int | str:
    if isinstance(frame, str) and frame.strip().lower() == "last":
        return "last"
    if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
        return int(frame)
    if isinstance(frame, str) and frame.strip().isdigit():
        return int(frame)
    raise ContactnetError(f"frame must be 'last' or a timestep, not {frame!r}", fix="e.g. frame='last' or frame=20000")


def _list_timesteps(seen: list[int], limit: int = 12) -> str:
    if not seen:
        return "none"
    if len(seen) <= limit:
        return " ".join(map(str, seen))
    half = limit // 2
    return f"{' '.join(map(str, seen[:half]))} ... {' '.join(map(str, seen[-half:]))} ({len(seen)} frames)"


def _describe(files: list[Path]) -> str:
    return str(files[0]) if len(files) == 1 else f"{files[0]} .. {files[-1]} ({len(files)} files)"


def _check_radius(radius: float | None) -> float | None:
    if radius is None:
        return None
    try:
        value = float(radius)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ContactnetError(f"radius={radius!r} must be a positive number of metres", fix="e.g. radius=0.001")
    return value


# ---------------------------------------------------------------- public readers

def iter_atom_frames(paths: PathsLike, *, radius: float | None = None,
                     skip_incomplete: bool = False) -> Iterator[AtomFrame]:
    """Yield the AtomFrames of `dump custom` text (.gz too) or custom/vtk files, one at a time.

    Files are taken in expand_paths order and frames in file order. radius is the constant
    sphere radius for dumps with neither a radius nor a diameter column. skip_incomplete
    drops, with a warning, a truncated last frame of the last file; any other truncated
    frame is an error.
    """
    files = expand_paths(paths)
    return _iterate(files, _atom_scanner(radius), skip_incomplete)


def read_atoms(paths: PathsLike, *, frame: int | str = "last", radius: float | None = None,
               skip_incomplete: bool = False) -> AtomFrame:
    """Read one AtomFrame: frame='last' or a timestep (error listing the timesteps there are).

    'last' reads the files from the end and parses only the frame it returns, so memory
    holds one frame whatever the size of the dump.
    """
    return _select(expand_paths(paths), _atom_scanner(radius), frame, skip_incomplete)


def iter_contact_frames(paths: PathsLike, *, keywords: Sequence[str] | str | None,
                        skip_incomplete: bool = False) -> Iterator[ContactFrame]:
    """Yield the ContactFrames of compute pair/gran/local dumps (dump local text, .gz, or
    local/gran/vtk), one at a time.

    keywords: the keywords of the compute line, in any order (they fix what c_ID[k] means);
    None is allowed for dumps whose header names the columns (our writer) and for VTK.
    """
    files = expand_paths(paths)
    return _iterate(files, _contact_scanner(keywords), skip_incomplete)


def read_contacts(paths: PathsLike, *, keywords: Sequence[str] | str | None, frame: int | str = "last",
                  skip_incomplete: bool = False) -> ContactFrame:
    """Read one ContactFrame: frame='last' or a timestep, as read_atoms."""
    return _select(expand_paths(paths), _contact_scanner(keywords), frame, skip_incomplete)


def check_consistent(atoms: AtomFrame, contacts: ContactFrame) -> None:
    """Raise unless the contacts belong to the atom frame: same timestep, and every contact id
    (ids of -1, unknown in VTK dumps without ids, are not checked) is an atom of the frame."""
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
