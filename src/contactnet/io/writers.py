"""Write LIGGGHTS-format `dump custom` and `dump local` text frames.

The mini DEM writes its dumps with these, so the analysis reads both engines' output with
the same readers. Layout is LIGGGHTS's (ITEM blocks, rows ending in a space); numbers are
written at full precision (shortest repr that round-trips, ids as integers) instead of %g.
Contact columns are named (xi yi zi ... delta) rather than c_ID[k], so reading them needs
no keyword set.

A new file (append=False) is written under a temporary name and renamed when complete. An
appended frame goes in with one write: a writer killed mid-write leaves a truncated last
frame, which the readers report, or skip with skip_incomplete, as for a killed LIGGGHTS run.
"""

from __future__ import annotations

import gzip
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from contactnet.atomic import atomic_path
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.io.pair_keywords import PAIR_KEYWORD_COLUMNS, normalize_keywords, pair_columns

DEFAULT_ATOM_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                        "omegax", "omegay", "omegaz", "radius")
DEFAULT_CONTACT_KEYWORDS = ("pos", "id", "force", "force_normal", "delta")
_FIELD_FIX = "give the frame this quantity, or leave the column out of the dump"


def write_atom_dump(path: str | Path, frame: AtomFrame, columns: Sequence[str] = DEFAULT_ATOM_COLUMNS,
                    append: bool = False) -> None:
    """Write one AtomFrame as a `dump custom` frame with the given columns, in that order.

    Columns: id, x y z, vx vy vz, radius, diameter, or any name in frame.columns. append adds
    the frame to an existing multi-frame file; otherwise the file is replaced atomically.
    """
    values = [_atom_column(frame, name) for name in columns]
    header = _header(frame.timestep, "ATOMS", frame.n, _box_of(frame), columns)
    _write(Path(path), header + _rows(values, frame.n), append)


def write_contact_dump(path: str | Path, frame: ContactFrame,
                       keywords: Sequence[str] = DEFAULT_CONTACT_KEYWORDS, append: bool = False) -> None:
    """Write one ContactFrame as a `dump local` frame of compute pair/gran/local quantities.

    Columns follow LIGGGHTS's fixed keyword order and are named (see pair_columns), so
    the reader maps them without a keyword set. The box is not known to a ContactFrame and
    is written as the bounding box of the contact positions (zeros without them).
    """
    kws = normalize_keywords(keywords)
    values = [column for kw in kws for column in _contact_block(frame, kw)]
    header = _header(frame.timestep, "ENTRIES", frame.n, _contact_box(frame), pair_columns(kws))
    _write(Path(path), header + _rows(values, frame.n), append)


def _atom_column(frame: AtomFrame, name: str) -> np.ndarray:
    fixed = {"id": lambda: frame.ids, "radius": lambda: frame.radii, "diameter": lambda: 2.0 * frame.radii,
             **{axis: (lambda k=k: frame.positions[:, k]) for k, axis in enumerate("xyz")}}
    if name in fixed:
        return fixed[name]()
    if name in ("vx", "vy", "vz"):
        if frame.velocities is None:
            raise ContactnetError(f"column '{name}' asked for, but the frame has no velocities",
                                  f"timestep {frame.timestep}", fix=_FIELD_FIX)
        return frame.velocities[:, "xyz".index(name[1])]
    if name not in frame.columns:
        raise ContactnetError(f"column '{name}' is not in the frame (it has id x y z radius"
                              f"{' vx vy vz' if frame.velocities is not None else ''} "
                              f"{' '.join(frame.columns)})", f"timestep {frame.timestep}", fix=_FIELD_FIX)
    return frame.columns[name]


def _contact_block(frame: ContactFrame, keyword: str) -> list[np.ndarray]:
    """The columns of one keyword, from the frame's fields or its columns."""
    n = len(PAIR_KEYWORD_COLUMNS[keyword])
    if keyword == "id":
        block = np.column_stack([frame.id_i, frame.id_j, _periodic(frame)])
    elif keyword == "pos" and frame.pos_i is not None and frame.pos_j is not None:
        block = np.column_stack([frame.pos_i, frame.pos_j])
    else:
        field = {"force": frame.force, "force_normal": frame.force_normal, "delta": frame.delta}.get(keyword)
        block = field if field is not None else frame.columns.get(keyword)
    if block is None:
        raise ContactnetError(f"keyword '{keyword}' asked for, but the contact frame has no such data",
                              f"timestep {frame.timestep}", fix=_FIELD_FIX)
    block = np.asarray(block)
    block = block[:, None] if block.ndim == 1 else block
    if block.shape != (frame.n, n):
        raise ContactnetError(f"'{keyword}' has shape {block.shape}, LIGGGHTS writes {frame.n} rows of {n}",
                              f"timestep {frame.timestep}", fix=_FIELD_FIX)
    return [block[:, k] for k in range(n)]


def _periodic(frame: ContactFrame) -> np.ndarray:
    """The periodic flag kept in columns['id'] by the readers, else 0 (not across a boundary)."""
    ids = frame.columns.get("id")
    if ids is not None and np.shape(ids) == (frame.n, 3):
        return np.asarray(ids)[:, 2]
    return np.zeros(frame.n, dtype=np.int64)


def _box_of(frame: AtomFrame) -> np.ndarray:
    if frame.box is not None:
        return np.asarray(frame.box, dtype=np.float64)
    return _extent(frame.positions, frame.radii[:, None] if frame.n else 0.0)


def _contact_box(frame: ContactFrame) -> np.ndarray:
    if frame.pos_i is None or frame.pos_j is None:
        return np.zeros((3, 2))
    return _extent(np.vstack([frame.pos_i, frame.pos_j]), 0.0)


def _extent(points: np.ndarray, pad) -> np.ndarray:
    if len(points) == 0:
        return np.zeros((3, 2))
    return np.column_stack([(points - pad).min(axis=0), (points + pad).max(axis=0)])


def _header(timestep: int, section: str, n: int, box: np.ndarray, names: Sequence[str]) -> str:
    count = "NUMBER OF ATOMS" if section == "ATOMS" else "NUMBER OF ENTRIES"
    bounds = "".join(f"{lo!r} {hi!r}\n" for lo, hi in box.tolist())
    return (f"ITEM: TIMESTEP\n{int(timestep)}\nITEM: {count}\n{n}\nITEM: BOX BOUNDS ff ff ff\n{bounds}"
            f"ITEM: {section} {' '.join(names)} \n")


def _rows(columns: list[np.ndarray], n: int) -> str:
    """Rows with a trailing space as LIGGGHTS writes them; %r of Python floats round-trips."""
    for column in columns:
        if len(column) != n:
            raise ContactnetError(f"a column has {len(column)} values for {n} rows", None, fix=_FIELD_FIX)
        if np.issubdtype(np.asarray(column).dtype, np.floating) and not np.isfinite(column).all():
            raise ContactnetError("the frame holds NaN or inf; a dump must hold finite numbers", None,
                                  fix="check the simulation state before writing it")
    if n == 0:
        return ""
    fmt = " ".join("%d" if np.issubdtype(np.asarray(c).dtype, np.integer) else "%r" for c in columns) + " \n"
    return "".join(fmt % row for row in zip(*(np.asarray(c).tolist() for c in columns)))


def _write(path: Path, text: str, append: bool) -> None:
    data = text.encode("ascii")
    gz = path.name.lower().endswith(".gz")
    if append and path.exists():
        with (gzip.open(path, "ab") if gz else open(path, "ab")) as stream:  # gzip: one more member
            stream.write(data)
        return
    with atomic_path(path) as tmp:
        tmp.write_bytes(gzip.compress(data) if gz else data)
