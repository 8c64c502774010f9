"""Legacy `.vtk` files ("# vtk DataFile Version 5.1" ASCII POLYDATA): our own parser, because
meshio refuses POLYDATA. VTK 5.1 OFFSETS/CONNECTIVITY cell lists and the older ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.compression import read_all
from contactnet.io.problems import TruncatedFrame
from contactnet.io.vtk_data import FIX_VTK, VtkData, parse_numbers, split_cells

_CELL_KINDS = ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS")


class _Cursor:
    """Line cursor over a legacy VTK file; line numbers are 1-based."""

    def __init__(self, path: Path, lines: list[bytes]):
        self.path = path
        self.lines = lines
        self.i = 0

    def where(self) -> str:
        return locate(self.path, line=self.i)

    def next_words(self, required: bool = True) -> list[str] | None:
        while self.i < len(self.lines):
            self.i += 1
            words = self.lines[self.i - 1].decode("latin-1").split()
            if words:
                return words
        if required:
            raise TruncatedFrame("the file ends before the data it announces", self.where(), at_end=True)
        return None

    def peek_word(self) -> str | None:
        j = self.i
        while j < len(self.lines) and not self.lines[j].split():
            j += 1
        return self.lines[j].decode("latin-1").split()[0].upper() if j < len(self.lines) else None

    def numbers(self, count: int, what: str) -> np.ndarray:
        start, found = self.i, 0
        while found < count:
            if self.i >= len(self.lines):
                raise TruncatedFrame(f"the file ends inside {what} ({found} of {count} values)",
                                     self.where(), at_end=True)
            found += len(self.lines[self.i].split())
            self.i += 1
        return parse_numbers(self.lines[start:self.i], count, f"{locate(self.path, line=start + 1)} ({what})",
                             first_line=start + 1)


def _int_word(words: list[str], k: int, cur: _Cursor) -> int:
    try:
        value = int(words[k])
    except (IndexError, ValueError):
        value = -1
    if value < 0:
        raise ContactnetError(f"bad line {' '.join(words)!r}: expected a non-negative count",
                              cur.where(), fix=FIX_VTK)
    return value


def read_legacy(path: Path) -> VtkData:
    """Parse an ASCII legacy VTK POLYDATA file (VTK 5.1 OFFSETS/CONNECTIVITY or older cell lists)."""
    content = read_all(path)
    if not content.strip():
        raise TruncatedFrame("empty file: no frame in it", str(path), at_end=True)
    cur = _Cursor(path, content.split(b"\n"))
    _legacy_preamble(cur)
    data = VtkData(path)
    cells: dict[str, np.ndarray] = {}
    target: tuple[dict[str, np.ndarray], int] | None = None
    while (words := cur.next_words(required=False)) is not None:
        key = words[0].upper()
        if key == "POINTS":
            data.points = cur.numbers(3 * _int_word(words, 1, cur), "POINTS").reshape(-1, 3)
        elif key in _CELL_KINDS:
            cells[key] = _legacy_cells(cur, words)
        elif key in ("POINT_DATA", "CELL_DATA"):
            target = (data.point_data if key == "POINT_DATA" else data.cell_data, _int_word(words, 1, cur))
        elif key == "METADATA":
            _skip_metadata(cur)
        elif key in ("SCALARS", "VECTORS", "NORMALS", "FIELD") and target is not None:
            _legacy_arrays(cur, words, *target)
        else:
            raise ContactnetError(f"unexpected line {' '.join(words)[:60]!r}", cur.where(), fix=FIX_VTK)
    for kind, cell in cells.items():  # vertices too: the frame does not use them, but they say the file is damaged
        if cell.size and (cell.max() >= len(data.points) or cell.min() < 0):
            raise ContactnetError(f"a cell refers to a point that does not exist ({kind})", str(path), fix=FIX_VTK)
    _attach_lines(data, cells)
    return data


def _legacy_preamble(cur: _Cursor) -> None:
    magic = cur.next_words()
    if magic[:3] != ["#", "vtk", "DataFile"]:
        raise ContactnetError("not a legacy VTK file (no '# vtk DataFile' first line)", cur.where(),
                              fix="give a LIGGGHTS .vtk dump, or a text dump with another extension")
    cur.i += 1  # the title line may hold anything
    encoding = cur.next_words()
    if encoding[0].upper() != "ASCII":
        raise ContactnetError(f"only ASCII legacy VTK is supported, this one is {encoding[0]!r}",
                              cur.where(), fix="write the dump as ASCII (the LIGGGHTS default) or as .vtu")
    dataset = cur.next_words()
    if [w.upper() for w in dataset[:2]] != ["DATASET", "POLYDATA"]:
        kind = " ".join(dataset[1:2]) or "no dataset"
        hint = " (LIGGGHTS's *_boundingBox_* companion file)" if "RECTILINEAR" in kind.upper() else ""
        raise ContactnetError(f"expected DATASET POLYDATA, found {kind}{hint}", cur.where(),
                              fix="give the particle or contact dump, not the bounding box file")


def _legacy_cells(cur: _Cursor, words: list[str]) -> np.ndarray:
    """Cells as (offsets, connectivity) flattened into one array of point lists per cell."""
    n, size = _int_word(words, 1, cur), _int_word(words, 2, cur)
    if cur.peek_word() == "OFFSETS":  # VTK >= 5: n = cells + 1 offsets, then size indices
        cur.next_words()
        offsets = cur.numbers(n, "OFFSETS").astype(np.int64)
        cur_words = cur.next_words()
        if cur_words[0].upper() != "CONNECTIVITY":
            raise ContactnetError("expected CONNECTIVITY after OFFSETS", cur.where(), fix=FIX_VTK)
        connectivity = cur.numbers(size, "CONNECTIVITY").astype(np.int64)
        return split_cells(offsets, connectivity, cur.where())
    flat = cur.numbers(size, words[0]).astype(np.int64)  # older layout: "k i1 .. ik" per cell
    offsets, connectivity, pos = [0], [], 0
    for _ in range(n):
        k = int(flat[pos]) if pos < len(flat) else -1
        if k < 0 or pos + 1 + k > len(flat):
            raise ContactnetError(f"{words[0]} cell list does not match its size {size}", cur.where(), fix=FIX_VTK)
        connectivity.extend(flat[pos + 1:pos + 1 + k])
        pos += 1 + k
        offsets.append(len(connectivity))
    return split_cells(np.array(offsets), np.array(connectivity, dtype=np.int64), cur.where())



def _skip_metadata(cur: _Cursor) -> None:
    """VTK 9 may add METADATA blocks after an array; they end at a blank line."""
    while cur.i < len(cur.lines) and cur.lines[cur.i].strip():
        cur.i += 1


def _legacy_arrays(cur: _Cursor, words: list[str], into: dict[str, np.ndarray], size: int) -> None:
    key = words[0].upper()
    if key == "FIELD":
        for _ in range(_int_word(words, 2, cur)):
            head = cur.next_words()
            if head[0].upper() == "METADATA":
                _skip_metadata(cur)
                head = cur.next_words()
            ncomp, ntuples = _int_word(head, 1, cur), _int_word(head, 2, cur)
            _store(into, head[0], cur.numbers(ncomp * ntuples, head[0]), ncomp, ntuples, cur.where())
        return
    if len(words) < 3:
        raise ContactnetError(f"bad line {' '.join(words)!r}", cur.where(), fix=FIX_VTK)
    ncomp = 3 if key != "SCALARS" else (_int_word(words, 3, cur) if len(words) > 3 else 1)
    if key == "SCALARS" and cur.peek_word() == "LOOKUP_TABLE":
        cur.next_words()
    _store(into, words[1], cur.numbers(ncomp * size, words[1]), ncomp, size, cur.where())


def _store(into: dict[str, np.ndarray], name: str, values: np.ndarray, ncomp: int, n: int, where: str) -> None:
    if ncomp == 0 or len(values) != ncomp * n:
        raise ContactnetError(f"array '{name}' has {len(values)} values, not {ncomp}x{n}", where, fix=FIX_VTK)
    into[name] = values if ncomp == 1 else values.reshape(n, ncomp)


def _attach_lines(data: VtkData, cells: dict[str, np.ndarray]) -> None:
    """Keep the LINE cells; cell data rows are in VTK's order: vertices, then lines, then the rest."""
    vertices = len(cells.get("VERTICES", ()))
    if "LINES" in cells:
        data.lines = cells["LINES"]
        n_lines = len(data.lines)
        data.cell_data = {k: v[vertices:vertices + n_lines] for k, v in data.cell_data.items()}

