"""VTK dumps of LIGGGHTS: `dump custom/vtk` (atoms) and `dump local/gran/vtk` (contacts).

Three containers, one intermediate (VtkData) and one conversion per frame kind:
- legacy `.vtk` ("# vtk DataFile Version 5.1" ASCII POLYDATA): our own parser, because
  meshio refuses POLYDATA;
- XML `.vtu`: meshio (its per-format reader, since meshio.read calls sys.exit on failure);
- XML `.vtp` (PolyData, which meshio 5.3 cannot read): a small ElementTree reader, ASCII only.

Which container a file is, and whether it holds particles or contacts, is read from its
content (container_of, kind_of), never from its name. A VTK file holds one frame; its timestep
is the last number in the file name. Points are
float32 in LIGGGHTS's VTK output, so positions carry about 7 significant digits.
local/gran/vtk writes the two particle centres of a contact as points and one LINE cell per
contact (three when the compute has `contactPoint`: i-j, i-cp, j-cp, collapsed here), with
cell data id1 id2 (only with the `id` keyword; otherwise ids are -1 and the analysis must
match pos_i/pos_j to atoms), force, force_normal, delta, ...
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.compression import DECOMPRESSION_ERRORS, is_gzip, open_binary, strip_gzip_suffix, unreadable
from contactnet.io.frame_build import RowLocator, build_atom_frame, build_contact_frame
from contactnet.io.frames import ATOMS, CONTACTS, AtomFrame, ContactFrame, PendingFrame
from contactnet.io.pair_keywords import PAIR_KEYWORD_COLUMNS
from contactnet.io.problems import TruncatedFrame
from contactnet.io.text_rows import token_problem
from contactnet.io.timestep_names import timestep_from_name

VTK_SUFFIXES = (".vtk", ".vtu", ".vtp")
_FIX_VTK = "the file is damaged or not a LIGGGHTS VTK dump; regenerate it"
_CELL_KINDS = ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS")

# local/gran/vtk cell-data names -> our column names (pair_keywords), checked with LIGGGHTS 3.8.0.
_CONTACT_ARRAYS: dict[str, tuple[str, ...]] = {
    "id1": ("id_i",), "id2": ("id_j",),
    "vel1": PAIR_KEYWORD_COLUMNS["vel"][:3], "vel2": PAIR_KEYWORD_COLUMNS["vel"][3:],
    "contact_area": ("contact_area",), "contactArea": ("contact_area",),
    "heat_flux": ("heat_flux",), "heatFlux": ("heat_flux",),
    **{kw: PAIR_KEYWORD_COLUMNS[kw] for kw in ("force", "force_normal", "force_tangential", "torque",
                                               "torque_normal", "torque_tangential", "delta", "history")},
}


def has_vtk_name(path: Path) -> bool:
    """True for .vtk/.vtu/.vtp names (also with .gz): only to leave LIGGGHTS's *_boundingBox_*
    companions out of patterns; what a file holds is told by its content."""
    return _suffix(path) in VTK_SUFFIXES


def _suffix(path: Path) -> str:
    return Path(strip_gzip_suffix(path.name.lower())).suffix


# ---------------------------------------------------------------- what a file holds, by content

LEGACY, VTU, VTP = "vtk", "vtu", "vtp"
_LEGACY_MAGIC = b"# vtk DataFile"
_XML_TYPE = re.compile(rb"<VTKFile\b[^>]*\btype=\"(\w+)\"")
_XML_CONTAINERS = {b"UnstructuredGrid": VTU, b"PolyData": VTP}
# The first section after POINTS says what a legacy file holds: particles are vertices with
# point data, contacts are lines with cell data.
_LEGACY_SECTION = re.compile(rb"^[ \t]*(VERTICES|LINES|POINT_DATA|CELL_DATA)\b", re.MULTILINE | re.IGNORECASE)
_LEGACY_KIND = {b"VERTICES": ATOMS, b"POINT_DATA": ATOMS, b"LINES": CONTACTS, b"CELL_DATA": CONTACTS}
_NO_POINTS = re.compile(rb"^[ \t]*POINTS[ \t]+0\b", re.MULTILINE | re.IGNORECASE)
# Particles carry their data (id, radius, ...) on the points; contacts on the line cells.
_XML_POINT_DATA = re.compile(rb"<PointData\s*/>|<PointData\b[^>]*>\s*(<DataArray|</PointData>)")
_SEARCH_CHUNK = 1 << 20
_SEARCH_OVERLAP = 256


def container_of(head: bytes) -> str | None:
    """'vtk' (legacy), 'vtu' or 'vtp' from a file's first (decompressed) bytes, or None."""
    start = head.lstrip()
    if start.startswith(_LEGACY_MAGIC):
        return LEGACY
    if start.startswith((b"<?xml", b"<VTKFile")) and (found := _XML_TYPE.search(head)):
        return _XML_CONTAINERS.get(found.group(1))
    return None


def _first_match(path: Path, pattern: re.Pattern, skip_lines: int = 0) -> re.Match | None:
    """The first match of pattern in the file's (decompressed) content after its first
    skip_lines lines, read in chunks that overlap by more than any match is long; a cut gzip
    stream ends the search."""
    tail, start = b"", None
    with open_binary(path) as stream:
        while True:
            try:
                chunk = stream.read(_SEARCH_CHUNK)
            except EOFError:
                chunk = b""
            except DECOMPRESSION_ERRORS as exc:
                raise unreadable(path, exc) from exc
            window = tail + chunk
            if start is None:  # the first window: step over the lines not to be searched
                start = 0
                for _ in range(skip_lines):
                    start = window.find(b"\n", start) + 1 or len(window)
            if (found := pattern.search(window, start)) is not None or not chunk:
                return found
            tail, start = window[-_SEARCH_OVERLAP:], 0


def kind_of(path: Path, container: str) -> str | None:
    """'atoms' or 'contacts' from what the file holds, or None when it shows neither (a cut
    or damaged file, whose reader then names the fault).

    Legacy: vertices or point data are particles, lines or cell data contacts; a file with
    POINTS 0 and nothing else is LIGGGHTS's local/gran/vtk output without contacts. XML:
    arrays on the points are particles, none (an empty PointData) contacts.
    """
    if container == LEGACY:  # the title, line 2, may hold any word
        found = _first_match(path, _LEGACY_SECTION, skip_lines=2)
        if found is not None:
            return _LEGACY_KIND[found.group(1).upper()]
        return CONTACTS if _first_match(path, _NO_POINTS) is not None else None
    found = _first_match(path, _XML_POINT_DATA)
    if found is None:
        return None
    return ATOMS if found.group(1) == b"<DataArray" else CONTACTS


@dataclass
class VtkData:
    """The parts of a VTK file the frames need.

    points: (P, 3) float64. lines: (L, 2) point indices of the LINE cells, or None if the
    file has none. point_data: (P,) or (P, k) arrays. cell_data: rows of the LINE cells.
    """

    path: Path
    points: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    lines: np.ndarray | None = None
    point_data: dict[str, np.ndarray] = field(default_factory=dict)
    cell_data: dict[str, np.ndarray] = field(default_factory=dict)


# ---------------------------------------------------------------- numbers with their lines

def parse_numbers(chunks: Sequence[bytes], count: int | None, where: str,
                  first_line: int | None = None) -> np.ndarray:
    """Whitespace-separated finite numbers from text chunks (lines), checked one by one on failure.

    count, when given, must match. first_line numbers the chunks for error messages.
    """
    joined = b" ".join(chunks)
    tokens = joined.split()
    if count is not None and len(tokens) != count:
        raise ContactnetError(f"expected {count} values, found {len(tokens)}", where, fix=_FIX_VTK)
    try:  # numpy takes Python's float syntax, which allows '1_0'; the token check refuses it
        values = None if b"_" in joined else np.array(tokens, dtype=np.float64)
    except ValueError:
        values = None
    if values is None or not np.isfinite(values).all():
        _raise_bad_token(chunks, where, first_line)
    return values


def _raise_bad_token(chunks: Sequence[bytes], where: str, first_line: int | None) -> None:
    for i, chunk in enumerate(chunks):
        for token in chunk.split():
            if problem := token_problem(token):
                at = where if first_line is None else f"{where}, line {first_line + i}"
                raise ContactnetError(problem, at, fix="every value must be a finite number; " + _FIX_VTK)
    raise ContactnetError("values could not be parsed as numbers", where, fix=_FIX_VTK)


# ---------------------------------------------------------------- legacy .vtk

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
                              cur.where(), fix=_FIX_VTK)
    return value


def read_legacy(path: Path) -> VtkData:
    """Parse an ASCII legacy VTK POLYDATA file (VTK 5.1 OFFSETS/CONNECTIVITY or older cell lists)."""
    with open_binary(path) as stream:
        try:
            content = stream.read()
        except (OSError, EOFError, zlib.error) as exc:
            raise ContactnetError(f"cannot read the file: {exc}", str(path), fix=_FIX_VTK) from exc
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
            raise ContactnetError(f"unexpected line {' '.join(words)[:60]!r}", cur.where(), fix=_FIX_VTK)
    for kind, cell in cells.items():  # vertices too: the frame does not use them, but they say the file is damaged
        if cell.size and (cell.max() >= len(data.points) or cell.min() < 0):
            raise ContactnetError(f"a cell refers to a point that does not exist ({kind})", str(path), fix=_FIX_VTK)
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
            raise ContactnetError("expected CONNECTIVITY after OFFSETS", cur.where(), fix=_FIX_VTK)
        connectivity = cur.numbers(size, "CONNECTIVITY").astype(np.int64)
        return _split_cells(offsets, connectivity, cur.where())
    flat = cur.numbers(size, words[0]).astype(np.int64)  # older layout: "k i1 .. ik" per cell
    offsets, connectivity, pos = [0], [], 0
    for _ in range(n):
        k = int(flat[pos]) if pos < len(flat) else -1
        if k < 0 or pos + 1 + k > len(flat):
            raise ContactnetError(f"{words[0]} cell list does not match its size {size}", cur.where(), fix=_FIX_VTK)
        connectivity.extend(flat[pos + 1:pos + 1 + k])
        pos += 1 + k
        offsets.append(len(connectivity))
    return _split_cells(np.array(offsets), np.array(connectivity, dtype=np.int64), cur.where())


def _split_cells(offsets: np.ndarray, connectivity: np.ndarray, where: str) -> np.ndarray:
    """(cells, 2) for two-point cells, (cells, 1) for vertices; other shapes are refused."""
    sizes = np.diff(offsets)
    if len(offsets) == 0 or offsets[0] != 0 or offsets[-1] != len(connectivity) or (sizes < 0).any():
        raise ContactnetError("OFFSETS do not match CONNECTIVITY", where, fix=_FIX_VTK)
    if len(sizes) == 0:
        return np.empty((0, 2), dtype=np.int64)
    if (sizes != sizes[0]).any() or sizes[0] not in (1, 2):
        raise ContactnetError("cells other than single points or two-point lines are not supported",
                              where, fix="give a LIGGGHTS custom/vtk or local/gran/vtk dump")
    return connectivity.reshape(len(sizes), int(sizes[0]))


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
        raise ContactnetError(f"bad line {' '.join(words)!r}", cur.where(), fix=_FIX_VTK)
    ncomp = 3 if key != "SCALARS" else (_int_word(words, 3, cur) if len(words) > 3 else 1)
    if key == "SCALARS" and cur.peek_word() == "LOOKUP_TABLE":
        cur.next_words()
    _store(into, words[1], cur.numbers(ncomp * size, words[1]), ncomp, size, cur.where())


def _store(into: dict[str, np.ndarray], name: str, values: np.ndarray, ncomp: int, n: int, where: str) -> None:
    if ncomp == 0 or len(values) != ncomp * n:
        raise ContactnetError(f"array '{name}' has {len(values)} values, not {ncomp}x{n}", where, fix=_FIX_VTK)
    into[name] = values if ncomp == 1 else values.reshape(n, ncomp)


def _attach_lines(data: VtkData, cells: dict[str, np.ndarray]) -> None:
    """Keep the LINE cells; cell data rows are in VTK's order: vertices, then lines, then the rest."""
    vertices = len(cells.get("VERTICES", ()))
    if "LINES" in cells:
        data.lines = cells["LINES"]
        n_lines = len(data.lines)
        data.cell_data = {k: v[vertices:vertices + n_lines] for k, v in data.cell_data.items()}


# ---------------------------------------------------------------- XML .vtu (meshio) and .vtp

def _xml_error(exc: Exception, path: Path) -> ContactnetError:
    text = str(exc)
    if "no element found" in text or "unclosed token" in text:
        return TruncatedFrame(f"the XML ends early ({text})", str(path), at_end=True)
    return ContactnetError(f"cannot read the XML VTK file: {text}", str(path), fix=_FIX_VTK)


def read_vtu(path: Path) -> VtkData:
    """Read an XML UnstructuredGrid with meshio (ASCII, binary or compressed)."""
    import meshio  # imported here: only .vtu needs it, and it is slow to import

    if _is_gzipped(path):
        raise ContactnetError("gzipped .vtu is not supported", str(path), fix="gunzip the file first")
    try:
        mesh = meshio.vtu.read(str(path))
    except Exception as exc:  # meshio raises many types (ReadError, KeyError, ValueError) on bad input
        if not _ends_like_vtk_xml(path):  # meshio hides the XML error, so look at the end ourselves
            raise TruncatedFrame("the XML ends early (no closing </VTKFile>)", str(path), at_end=True) from exc
        raise ContactnetError(f"meshio cannot read the file: {exc or type(exc).__name__}", str(path),
                              fix=_FIX_VTK) from exc
    data = VtkData(path, points=np.asarray(mesh.points, dtype=np.float64).reshape(-1, 3),
                   point_data={k: np.asarray(v) for k, v in mesh.point_data.items()})
    blocks = [i for i, block in enumerate(mesh.cells) if block.type == "line"]
    if blocks:
        data.lines = np.concatenate([mesh.cells[i].data for i in blocks]).astype(np.int64)
        data.cell_data = {k: np.concatenate([np.asarray(v[i]) for i in blocks]) for k, v in mesh.cell_data.items()}
    _check_finite(data)
    return data


def _is_gzipped(path: Path) -> bool:
    with open(path, "rb") as stream:
        return is_gzip(stream.read(2))


def _ends_like_vtk_xml(path: Path) -> bool:
    with open(path, "rb") as stream:
        stream.seek(max(0, path.stat().st_size - 256))
        return stream.read().rstrip().endswith(b"</VTKFile>")


def _as_rows(values: np.ndarray) -> np.ndarray:
    """(n,) or (n, k) as (n, k) (reshape(n, -1) fails when n is 0)."""
    return values[:, None] if values.ndim == 1 else values


def _check_finite(data: VtkData) -> None:
    arrays = {"points": data.points, **data.point_data, **data.cell_data}
    for name, values in arrays.items():
        if not np.issubdtype(values.dtype, np.number):
            raise ContactnetError(f"array '{name}' is not numeric", str(data.path), fix=_FIX_VTK)
        bad = np.flatnonzero(~np.isfinite(_as_rows(values)).all(axis=1))
        if len(bad):
            raise ContactnetError(f"NaN or inf in array '{name}' at row {int(bad[0])}", str(data.path), fix=_FIX_VTK)


def read_vtp(path: Path) -> VtkData:
    """Read an ASCII XML PolyData file (LIGGGHTS local/gran/vtk or custom/vtk with .vtp)."""
    with open_binary(path) as stream:
        try:
            root = ET.parse(stream).getroot()
        except ET.ParseError as exc:
            raise _xml_error(exc, path) from exc
        except (OSError, EOFError, zlib.error) as exc:
            raise ContactnetError(f"cannot read the file: {exc}", str(path), fix=_FIX_VTK) from exc
    piece = root.find("PolyData/Piece")
    if root.tag != "VTKFile" or root.get("type") != "PolyData" or piece is None:
        raise ContactnetError("not a VTK PolyData (.vtp) file", str(path), fix=_FIX_VTK)
    n_points = _xml_count(piece, "NumberOfPoints", path)
    points = piece.find("Points/DataArray")
    data = VtkData(path, points=np.empty((0, 3)) if points is None and n_points == 0
                   else _xml_array(points, path, "Points", n_points).reshape(n_points, 3))
    data.point_data = _xml_arrays(piece.findall("PointData/DataArray"), path, n_points)
    lines = piece.find("Lines")
    n_lines = _xml_count(piece, "NumberOfLines", path)
    if lines is not None or n_lines:
        data.lines = _xml_lines(lines, path, n_lines)
        n_verts = _xml_count(piece, "NumberOfVerts", path)
        cell_data = _xml_arrays(piece.findall("CellData/DataArray"), path, n_verts + n_lines)
        data.cell_data = {k: v[n_verts:] for k, v in cell_data.items()}
    return data


def _xml_count(piece: ET.Element, attribute: str, path: Path) -> int:
    try:
        value = int(piece.get(attribute, "0"))
    except ValueError:
        value = -1
    if value < 0:
        raise ContactnetError(f"bad {attribute}={piece.get(attribute)!r}", str(path), fix=_FIX_VTK)
    return value


def _xml_array(element: ET.Element | None, path: Path, name: str, n: int) -> np.ndarray:
    if element is None:
        raise ContactnetError(f"missing DataArray '{name}'", str(path), fix=_FIX_VTK)
    if element.get("format", "ascii") != "ascii":
        raise ContactnetError(f"DataArray '{name}' is {element.get('format')}; only ASCII .vtp is supported",
                              str(path), fix="write the .vtp as ASCII (the LIGGGHTS default) or use .vtu")
    try:
        ncomp = int(element.get("NumberOfComponents", "1"))
    except ValueError:
        ncomp = 0
    values = parse_numbers([(element.text or "").encode("latin-1", "replace")], None,
                           f"{path}, DataArray '{name}'")
    if element.get("type") == "Float32":  # as meshio does: the declared precision is the data's
        with np.errstate(over="ignore"):
            values = values.astype(np.float32).astype(np.float64)
        if not np.isfinite(values).all():
            raise ContactnetError(f"DataArray '{name}' overflows Float32", str(path), fix=_FIX_VTK)
    if ncomp < 1 or len(values) != ncomp * n:
        raise ContactnetError(f"DataArray '{name}' has {len(values)} values, not {ncomp}x{n}", str(path),
                              fix=_FIX_VTK)
    return values if ncomp == 1 or name == "Points" else values.reshape(n, ncomp)


def _xml_arrays(elements: list[ET.Element], path: Path, n: int) -> dict[str, np.ndarray]:
    return {(name := e.get("Name", f"array{i}")): _xml_array(e, path, name, n) for i, e in enumerate(elements)}


def _xml_lines(lines: ET.Element | None, path: Path, n_lines: int) -> np.ndarray:
    if lines is None:
        raise ContactnetError("NumberOfLines > 0 but no <Lines>", str(path), fix=_FIX_VTK)
    arrays = {e.get("Name"): e for e in lines.findall("DataArray")}
    offsets = _xml_array(arrays.get("offsets"), path, "offsets", n_lines).astype(np.int64)
    connectivity_el = arrays.get("connectivity")
    n_conn = int(offsets[-1]) if n_lines else 0
    connectivity = _xml_array(connectivity_el, path, "connectivity", n_conn).astype(np.int64)
    # XML offsets are cell ends; legacy-style offsets start with 0.
    return _split_cells(np.concatenate(([0], offsets)), connectivity, str(path))


# ---------------------------------------------------------------- frames

def read_vtk_data(path: Path, container: str) -> VtkData:
    """Parse a file of one of the three containers ('vtk', 'vtu', 'vtp': container_of)."""
    reader = {LEGACY: read_legacy, VTU: read_vtu, VTP: read_vtp}[container]
    data = reader(path)
    if data.lines is not None and len(data.lines) and data.lines.max() >= len(data.points):
        raise ContactnetError("a cell refers to a point that does not exist", str(path), fix=_FIX_VTK)
    return data


def _split_components(name: str, values: np.ndarray, axes: Sequence[str]) -> dict[str, np.ndarray]:
    """'v' (N, 3) -> vx vy vz: LIGGGHTS merges a dump's x/y/z triplets into one VTK array."""
    if values.ndim == 1:
        return {name: values}
    if values.shape[1] == len(axes):
        return {name + axis: values[:, k] for k, axis in enumerate(axes)}
    return {f"{name}[{k + 1}]": values[:, k] for k in range(values.shape[1])}


def atoms_from_vtk(path: Path, timestep: int, radius: float | None = None, *, container: str) -> AtomFrame:
    """AtomFrame from a custom/vtk file: points plus point data id, type, v, radius, ..."""
    data = read_vtk_data(path, container)
    rows = RowLocator(path, timestep, unit="point")
    if "id" not in data.point_data and data.lines is not None:
        raise ContactnetError("this VTK file holds contacts (LINE cells, no point data 'id')", rows.where(),
                              fix="read it with read_contacts / iter_contact_frames")
    named = {axis: data.points[:, k] for k, axis in enumerate("xyz")}
    for name, values in data.point_data.items():
        if len(values) != len(data.points):
            raise ContactnetError(f"point data '{name}' has {len(values)} rows for {len(data.points)} points",
                                  rows.where(), fix=_FIX_VTK)
        named.update(_split_components(name, values, ("x", "y", "z")))
    return build_atom_frame(named, timestep=timestep, path=path, box=None, radius=radius, rows=rows)


def contacts_from_vtk(path: Path, timestep: int, *, container: str) -> ContactFrame:
    """ContactFrame from a local/gran/vtk file: LINE cells between the two particle centres."""
    data = read_vtk_data(path, container)
    rows = RowLocator(path, timestep, unit="cell")
    if data.lines is None:
        if len(data.points):
            raise ContactnetError("this VTK file has no LINE cells: not a local/gran/vtk contact dump",
                                  rows.where(), fix="read atom dumps with read_atoms / iter_atom_frames")
        data.lines = np.empty((0, 2), dtype=np.int64)  # LIGGGHTS writes only POINTS 0 without contacts
    lines, cell_data, contact_points = _collapse_contact_point_triples(data.lines, data.cell_data)
    if lines.shape[1] != 2:
        raise ContactnetError("contact cells must be two-point lines", rows.where(), fix=_FIX_VTK)
    named: dict[str, np.ndarray] = {}
    for end, cols in ((0, PAIR_KEYWORD_COLUMNS["pos"][:3]), (1, PAIR_KEYWORD_COLUMNS["pos"][3:])):
        named.update(zip(cols, data.points[lines[:, end]].T))
    if contact_points is not None:
        named.update(zip(PAIR_KEYWORD_COLUMNS["contactPoint"], data.points[contact_points].T))
    for name, values in cell_data.items():
        if len(values) != len(lines):
            raise ContactnetError(f"cell data '{name}' has {len(values)} rows for {len(lines)} contacts",
                                  rows.where(), fix=_FIX_VTK)
        named.update(_contact_columns(name, values))
    return build_contact_frame(named, timestep=timestep, path=path, count=len(lines), rows=rows)


def _contact_columns(name: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """Cell data of local/gran/vtk under our column names; unknown arrays keep their own."""
    table = _as_rows(values)
    cols = _CONTACT_ARRAYS.get(name)
    if cols and table.shape[1] == len(cols):
        return dict(zip(cols, table.T))
    return _split_components(name, values, ("x", "y", "z"))


def _collapse_contact_point_triples(lines: np.ndarray, cell_data: dict[str, np.ndarray]):
    """With `contactPoint`, local/gran/vtk writes each contact as three lines (i-j, i-cp, j-cp)
    carrying the same data; keep one line per contact and the contact point's index."""
    if len(lines) == 0 or len(lines) % 3 or lines.shape[1] != 2:
        return lines, cell_data, None
    a, b, c = lines[0::3], lines[1::3], lines[2::3]
    pattern = (a[:, 0] == b[:, 0]).all() and (a[:, 1] == c[:, 0]).all() and (b[:, 1] == c[:, 1]).all()
    same = all((v[0::3] == v[1::3]).all() and (v[0::3] == v[2::3]).all() for v in cell_data.values())
    if not (pattern and same):
        return lines, cell_data, None
    return a, {k: v[0::3] for k, v in cell_data.items()}, b[:, 1]


def _timestep(path: Path) -> int:
    timestep = timestep_from_name(path)
    if timestep is None:
        raise ContactnetError("a VTK dump's timestep comes from its file name, which has no number",
                              str(path), fix=f"rename it with the timestep, e.g. {Path(path).stem}_1000{_suffix(path)}")
    return timestep


def _pending(timestep: int, load) -> PendingFrame:
    return PendingFrame(timestep, load, load)  # nothing is held between scan and load: reload is load


def scan_atom_frames(path: Path, radius: float | None = None, *, container: str) -> Iterator[PendingFrame]:
    """The one frame of a custom/vtk file, parsed when loaded."""
    timestep = _timestep(path)
    yield _pending(timestep, partial(atoms_from_vtk, path, timestep, radius, container=container))


def scan_contact_frames(path: Path, keywords: Sequence[str] | str | None = None, *,
                        container: str) -> Iterator[PendingFrame]:
    """The one frame of a local/gran/vtk file, parsed when loaded (its arrays are named, so
    keywords are not needed and are ignored)."""
    timestep = _timestep(path)
    yield _pending(timestep, partial(contacts_from_vtk, path, timestep, container=container))
