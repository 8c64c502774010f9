"""LAMMPS/LIGGGHTS text dumps: `dump custom` atoms and `dump local` entries, plain or gzipped.

One frame scanner serves both kinds: it reads a frame's header and the bytes of its rows
without parsing them (so picking the last frame of a big file costs a scan, not a parse),
and flags truncated frames. Rows are parsed in one compiled pass (fastparse: numba, values
bit-identical to float(); pandas' C tokenizer where numba is missing); only when that fast
path meets something irregular does a per-line pass run, to either normalise the
whitespace or name the exact line and token that is wrong.

The helpers that turn named columns into AtomFrame/ContactFrame are shared with the VTK
readers (vtk.py), so both formats apply the same checks.
"""

from __future__ import annotations

import csv
import functools
import gzip
import importlib.util
import io
import math
import re
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import BinaryIO

import numpy as np
import pandas as pd

from contactnet.errors import ContactnetError, locate
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.io.pair_keywords import INTEGER_KEYWORDS, PAIR_KEYWORD_COLUMNS, resolve_entry_names

GZIP_MAGIC = b"\x1f\x8b"
_CHUNK = 1 << 22
# No dump line comes near this; a longer one means the file is not a text dump, and
# buffering it further would only grow memory.
_MAX_LINE = 1 << 24
_ROW_BATCH = 1 << 16
# float64 holds every integer exactly up to 2**53; beyond that an id could be off by one.
_MAX_EXACT_INT = 2.0**53
# LIGGGHTS prints with %g (6 significant digits): integers from 1e6 on come out rounded in
# exponent form, e.g. 1234567 -> 1.23457e+06.
_G_ROUNDING_START = 1e6

# The compiled row parser (fastparse); False (no numba) falls back to pandas, as tests do to
# cover it. fastparse is imported at the first parse, so importing the package does not
# import numba (~0.7 s).
_USE_FASTPARSE = importlib.util.find_spec("numba") is not None

_FLOAT_TOKEN = re.compile(rb"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE_TOKEN = re.compile(rb"[+-]?(?:nan|inf|infinity)(?:\(.*\))?", re.IGNORECASE)

_FIX_TRUNCATED = ("the run was probably killed while writing; pass skip_incomplete=True "
                  "(--skip-incomplete) to drop an incomplete last frame, or rerun")
_FIX_CORRUPT = "the file is damaged or not a LAMMPS/LIGGGHTS text dump; regenerate it"
_FIX_IDS = ("add `dump_modify <dump-ID> format ...` with %d for the id columns "
            "(LIGGGHTS prints %g, which rounds ids of 1e6 and more), or keep ids below 1e6")

_SECTION_COUNT_ITEM = {"ATOMS": "NUMBER OF ATOMS", "ENTRIES": "NUMBER OF ENTRIES"}
_SECTION_READER = {"ATOMS": "read_atoms / iter_atom_frames", "ENTRIES": "read_contacts / iter_contact_frames"}


class TruncatedFrame(ContactnetError):
    """A frame with fewer rows (or header lines) than announced.

    at_end is True when the file ends inside the frame: the state a killed run leaves, which
    skip_incomplete may skip. A truncated frame followed by another frame is never skipped.
    """

    def __init__(self, what: str, where: str, *, at_end: bool, fix: str = _FIX_TRUNCATED):
        super().__init__(what, where, fix)
        self.at_end = at_end


@dataclass(frozen=True)
class PendingFrame:
    """A frame found in a file but not parsed yet: its timestep, and how to parse it."""

    timestep: int
    load: Callable[[], AtomFrame | ContactFrame]


@dataclass(frozen=True)
class RowLocator:
    """Names the place of a row in error messages: a file line for text, a point for VTK."""

    path: Path
    timestep: int | None
    first_line: int | None = None
    unit: str = "row"

    def label(self, row: int) -> str:
        if self.first_line is not None:
            return f"line {self.first_line + row}"
        return f"{self.unit} {row}"

    def where(self, row: int | None = None) -> str:
        """The row's place; without a row, the frame (for text: its column-names line)."""
        if self.first_line is not None:
            line = self.first_line - 1 if row is None else self.first_line + row
            return locate(self.path, line=line, timestep=self.timestep)
        base = locate(self.path, timestep=self.timestep)
        return base if row is None else f"{base}, {self.unit} {row}"


@dataclass(frozen=True)
class Box:
    """BOX BOUNDS of a frame: (3, 2) bounds as printed, tilt (xy, xz, yz) or None, flags."""

    bounds: np.ndarray
    tilt: np.ndarray | None
    flags: str


@dataclass
class RawFrame:
    """One frame's header and the unparsed bytes of its rows."""

    path: Path
    timestep: int
    count: int
    box: Box | None
    names: list[str]
    data: bytes
    header_line: int
    data_line: int

    @property
    def rows(self) -> RowLocator:
        return RowLocator(self.path, self.timestep, first_line=self.data_line)

    def where_header(self) -> str:
        return locate(self.path, line=self.header_line, timestep=self.timestep)

    def where_names(self) -> str:
        """The ITEM: ATOMS / ITEM: ENTRIES line, just before the rows."""
        return locate(self.path, line=self.data_line - 1, timestep=self.timestep)


# ---------------------------------------------------------------- files and lines

def open_binary(path: Path) -> BinaryIO:
    """Open a file for reading bytes, gunzipping transparently when it starts like gzip."""
    try:
        stream = open(path, "rb")
        magic = stream.read(2)
    except OSError as exc:
        raise ContactnetError(f"cannot open the file: {exc.strerror or exc}", str(path),
                              fix="check the path and the permissions") from exc
    if magic == GZIP_MAGIC:
        stream.close()
        return gzip.open(path, "rb")
    stream.seek(0)
    return stream


def timestep_from_name(path: Path) -> int | None:
    """The last run of digits in a file name, ignoring .gz and a textual extension."""
    name = path.name[:-3] if path.name.lower().endswith(".gz") else path.name
    stem, dot, ext = name.rpartition(".")
    if dot and stem and not ext.isdigit():
        name = stem
    digits = re.findall(r"\d+", name)
    return int(digits[-1]) if digits else None


class LineReader:
    """Reads whole lines, one or n at a time, from a binary stream in big chunks.

    The chunks go into one reused buffer (readinto: no fresh multi-megabyte allocation, and so
    no page faults, per chunk). Newlines are searched only as far as the lines asked for: one
    line is a memchr, n lines one compiled count (fastparse.newline_end; numpy without numba),
    so the rows of a frame cost one pass over their bytes, not a list of every newline's offset.
    Counts the lines consumed, for error messages.
    """

    def __init__(self, stream: BinaryIO, path: Path, chunk_size: int = _CHUNK):
        self._stream = stream
        self._path = path
        self._chunk = chunk_size
        self._buf = bytearray(chunk_size)
        self._view = np.frombuffer(self._buf, dtype=np.uint8)  # the same bytes, for the counters
        self._size = 0  # valid bytes in _buf
        self._pos = 0
        fastparse = _fastparse() if _USE_FASTPARSE else None
        self._newline_end = None if fastparse is None else fastparse.newline_end
        self.lines_read = 0

    def readline(self) -> bytes | None:
        data, got = self.take(1)
        return data if got else None

    def take(self, n: int) -> tuple[bytes, int]:
        """Up to n lines with their newlines, and how many; fewer only at the end of the file."""
        pieces: list[bytes] = []
        got = 0
        while got < n:
            end, found = self._newlines(n - got)
            if found:
                pieces.append(self._consume(end))
                got += found
                if got == n:
                    break
            if not self._fill():
                if self._pos < self._size:
                    pieces.append(self._consume(self._size))
                    got += 1
                break
        self.lines_read += got
        return b"".join(pieces), got

    def _newlines(self, n: int) -> tuple[int, int]:
        """Up to n newlines in the buffer from _pos: how many, and the offset just past the last."""
        pos, size = self._pos, self._size
        if n == 1:
            end = self._buf.find(b"\n", pos, size)
            return (end + 1, 1) if end >= 0 else (pos, 0)
        if self._newline_end is not None:
            end, found = self._newline_end(self._view, pos, size, n)
            if found < n:
                end = self._buf.rfind(b"\n", pos, size) + 1 if found else pos
            return int(end), int(found)
        end, found, window = pos, 0, max(1 << 12, n << 7)
        while pos < size:  # windows that double: a take costs the bytes of its lines
            stop = min(size, pos + window)
            offsets = np.flatnonzero(self._view[pos:stop] == 10)
            if found + len(offsets) >= n:
                return pos + int(offsets[n - found - 1]) + 1, n
            if len(offsets):
                end = pos + int(offsets[-1]) + 1
            found, pos, window = found + len(offsets), stop, 2 * window
        return end, found

    def _consume(self, end: int) -> bytes:
        piece = self._view[self._pos:end].tobytes()
        self._pos = end
        return piece

    def _fill(self) -> bool:
        """Keep the unfinished line, read the next chunk after it."""
        rest = self._size - self._pos
        if rest > _MAX_LINE:
            raise ContactnetError(f"line longer than {_MAX_LINE >> 20} MiB: not a text dump",
                                  locate(self._path, line=self.lines_read + 1), fix=_FIX_CORRUPT)
        if rest:
            self._view[:rest] = self._view[self._pos:self._size]
        if len(self._buf) < rest + self._chunk:
            self._view = None  # a bytearray with an exported buffer cannot grow
            self._buf.extend(bytes(rest + self._chunk - len(self._buf)))
            self._view = np.frombuffer(self._buf, dtype=np.uint8)
        read = self._read_chunk(memoryview(self._buf)[rest:rest + self._chunk])
        self._size, self._pos = rest + read, 0
        return read > 0

    def _read_chunk(self, into: memoryview) -> int:
        where = locate(self._path, line=self.lines_read + 1)
        try:
            return self._stream.readinto(into) or 0
        except EOFError as exc:  # gzip stream cut short: the frames before the cut are whole
            raise TruncatedFrame(f"the compressed file ends early ({exc})", where, at_end=True) from exc
        except (OSError, zlib.error) as exc:
            raise ContactnetError(f"cannot read the file: {exc}", where,
                                  fix="check the file; if it is gzipped, compress it again") from exc


# ---------------------------------------------------------------- frame scanner

def scan_frames(path: Path, section: str) -> Iterator[RawFrame]:
    """Yield the frames of a text dump, header parsed and rows unparsed, one at a time.

    section is "ATOMS" (dump custom) or "ENTRIES" (dump local). Raises TruncatedFrame for a
    frame with fewer rows than announced and ContactnetError for anything malformed.
    """
    with open_binary(path) as stream:
        lines = LineReader(stream, path)
        previous: RawFrame | None = None
        while (frame := _read_frame(lines, path, section, previous)) is not None:
            yield frame
            previous = frame


def _read_frame(lines: LineReader, path: Path, section: str, previous: RawFrame | None) -> RawFrame | None:
    first = lines.readline()
    while first is not None and not first.strip():  # blank lines between frames hold nothing
        first = lines.readline()
    if first is None:
        if previous is None:
            raise TruncatedFrame("empty file: no frame in it", str(path), at_end=True,
                                 fix="check that the run wrote this dump; " + _FIX_TRUNCATED)
        return None
    header_line = lines.lines_read
    _expect_timestep_item(_decode(first), path, header_line, previous)
    timestep = _int_value(_next_header_line(lines, path, None), "timestep", path, lines.lines_read, None)
    count, box, names = _read_items(lines, path, section, timestep)
    data_line = lines.lines_read + 1
    data, got = _take_rows(lines, count)
    frame = RawFrame(path, timestep, count, box, names, data, header_line, data_line)
    _check_complete(frame, got)
    return frame


def _take_rows(lines: LineReader, count: int) -> tuple[bytes, int]:
    """The frame's rows, read in batches that stop at a next frame's header, so a damaged
    count (say 10**12) cannot pull the rest of a big file into memory."""
    pieces: list[bytes] = []
    got = 0
    while got < count:
        wanted = min(count - got, _ROW_BATCH)
        data, taken = lines.take(wanted)
        pieces.append(data)
        got += taken
        if taken < wanted or (got < count and _find_item(data) >= 0):  # _check_complete searches the end
            break
    return b"".join(pieces), got


def _find_item(data: bytes) -> int:
    """Offset of the first 'ITEM:' in rows, or -1. Rows hold no capital I, and a one-byte
    search is a memchr, several times faster than a search for the whole word."""
    first = data.find(b"I")
    return -1 if first < 0 else data.find(b"ITEM:", first)


def _decode(line: bytes) -> str:
    return line.decode("latin-1").strip()


def _show(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _next_header_line(lines: LineReader, path: Path, timestep: int | None) -> str:
    line = lines.readline()
    if line is None:
        raise TruncatedFrame("the file ends inside a frame header",
                             locate(path, line=lines.lines_read + 1, timestep=timestep), at_end=True)
    return _decode(line)


def _expect_timestep_item(text: str, path: Path, line: int, previous: RawFrame | None) -> None:
    if text == "ITEM: TIMESTEP":
        return
    if previous is None:
        raise ContactnetError(f"not a LAMMPS/LIGGGHTS text dump: the first line is {_show(text)}, "
                              "not 'ITEM: TIMESTEP'", locate(path, line=line),
                              fix="give a dump custom / dump local text file (or .gz, .vtk, .vtu, .vtp)")
    raise ContactnetError(
        f"expected 'ITEM: TIMESTEP' (the next frame) but found {_show(text)}: the frame before has "
        f"more rows than the {previous.count} its header announces, or the file is damaged",
        locate(path, line=line, timestep=previous.timestep), fix=_FIX_CORRUPT)


def _int_value(text: str, what: str, path: Path, line: int, timestep: int | None) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise ContactnetError(f"the {what} must be a non-negative integer, found {_show(text)}",
                              locate(path, line=line, timestep=timestep), fix=_FIX_CORRUPT)
    return value


def _read_items(lines: LineReader, path: Path, section: str,
                timestep: int) -> tuple[int, Box | None, list[str]]:
    """Read the ITEM blocks after TIMESTEP up to and including the ATOMS/ENTRIES line."""
    count: int | None = None
    box: Box | None = None
    while True:
        text = _next_header_line(lines, path, timestep)
        line = lines.lines_read
        item = text[5:].strip() if text.startswith("ITEM:") else None
        word = item.split()[0] if item else None
        if item == _SECTION_COUNT_ITEM[section]:
            count = _int_value(_next_header_line(lines, path, timestep), item.lower(), path,
                               lines.lines_read, timestep)
        elif item is not None and item.startswith("BOX BOUNDS"):
            box = _read_box(item, lines, path, timestep)
        elif item in ("TIME", "UNITS"):  # dump_modify time/units yes: one value line, not needed
            _next_header_line(lines, path, timestep)
        elif word == section:
            names = item.split()[1:]
            _check_section(count, names, section, locate(path, line=line, timestep=timestep))
            return count, box, names
        else:
            _refuse_item(text, item, section, locate(path, line=line, timestep=timestep))


def _check_section(count: int | None, names: list[str], section: str, where: str) -> None:
    if count is None:
        raise ContactnetError(f"no 'ITEM: {_SECTION_COUNT_ITEM[section]}' before 'ITEM: {section}'",
                              where, fix=_FIX_CORRUPT)
    if not names:
        raise ContactnetError(f"'ITEM: {section}' names no columns", where, fix=_FIX_CORRUPT)


def _refuse_item(text: str, item: str | None, section: str, where: str) -> None:
    other = {"ATOMS": "ENTRIES", "ENTRIES": "ATOMS"}[section]
    if item is not None and (item.startswith("NUMBER OF") or item.split()[:1] == [other]):
        kind = "dump local (contacts)" if other == "ENTRIES" else "dump custom (atoms)"
        raise ContactnetError(f"this is a {kind} file ({_show(text)})", where,
                              fix=f"read it with {_SECTION_READER[other]}")
    raise ContactnetError(f"unexpected line {_show(text)} in a frame header", where, fix=_FIX_CORRUPT)


def _read_box(item: str, lines: LineReader, path: Path, timestep: int) -> Box:
    words = item.split()[2:]
    triclinic = words[:3] == ["xy", "xz", "yz"]
    flags = " ".join(words[3:] if triclinic else words)
    values = []
    for _ in range(3):
        text = _next_header_line(lines, path, timestep)
        try:
            row = [float(v) for v in text.split()]
        except ValueError:
            row = []
        if len(row) != (3 if triclinic else 2) or not all(map(math.isfinite, row)):
            raise ContactnetError(f"bad BOX BOUNDS line {_show(text)}",
                                  locate(path, line=lines.lines_read, timestep=timestep), fix=_FIX_CORRUPT)
        values.append(row)
    table = np.array(values, dtype=np.float64)
    return Box(table[:, :2].copy(), table[:, 2].copy() if triclinic else None, flags)


def _check_complete(frame: RawFrame, got: int) -> None:
    marker = _find_item(frame.data)
    if marker >= 0:  # the next frame begins before this one has all its rows
        rows = frame.data.count(b"\n", 0, marker)
        raise TruncatedFrame(
            f"the frame has only {rows} of the {frame.count} rows its header announces "
            f"(the next frame starts at line {frame.data_line + rows})",
            frame.where_header(), at_end=False, fix=_FIX_CORRUPT)
    if got < frame.count:
        raise TruncatedFrame(f"the file ends after {got} of the {frame.count} rows the frame announces",
                             frame.rows.where(got), at_end=True)
    if frame.data and not frame.data.endswith(b"\n") and _last_row_cut(frame):
        raise TruncatedFrame("the file ends in the middle of the last row", frame.rows.where(got - 1),
                             at_end=True)


def _last_row_cut(frame: RawFrame) -> bool:
    """A final row without newline is whole only if it has all its values and, where the rows
    end in a space as LIGGGHTS writes them, its trailing space too."""
    head, _, last = frame.data.rpartition(b"\n")
    if len(last.split()) != len(frame.names):
        return True
    return head.endswith(b" ") and not last.endswith(b" ")


# ---------------------------------------------------------------- row parsing

def parse_table(frame: RawFrame) -> tuple[np.ndarray, bytes]:
    """Parse a frame's rows into a (count, ncol) float64 table, and the bytes it was parsed from.

    Every row must hold exactly one finite number per header column; otherwise the error
    names the line, the column and the offending text.
    """
    ncol = len(frame.names)
    table = _fast_table(frame.data, frame.count, ncol)
    if table is not None:
        return table, frame.data
    canonical = _canonical_rows(frame)
    table = _fast_table(canonical, frame.count, ncol)
    if table is None:
        _raise_bad_value(frame, canonical)
    return table, canonical


def _read_csv(data: bytes, ncol: int, **kwargs) -> pd.DataFrame:
    # One spare column takes the empty field after LIGGGHTS's trailing space. Only empty
    # fields become NaN (keep_default_na=False), so text such as 'nan' cannot pose as one.
    return pd.read_csv(io.BytesIO(data), sep=" ", header=None, names=range(ncol + 1), index_col=False,
                       engine="c", quoting=csv.QUOTE_NONE, skip_blank_lines=False,
                       keep_default_na=False, na_values=[""], **kwargs)


def _fast_table(data: bytes, count: int, ncol: int) -> np.ndarray | None:
    """The table if the rows are count rows of ncol finite numbers, else None.

    fastparse takes any runs of spaces, tabs or carriage returns between numbers; pandas
    only single spaces (the careful path then normalises the rest).
    """
    if count == 0:
        return np.empty((0, ncol), dtype=np.float64)
    if _USE_FASTPARSE and (fastparse := _fastparse()) is not None:
        return fastparse.parse_rows(data, count, ncol).table
    try:
        full = _read_csv(data, ncol, dtype=np.float64).to_numpy()
    except Exception:  # any tokenizer complaint only means: take the careful path
        return None
    if full.shape != (count, ncol + 1):
        return None
    table = full[:, :ncol]
    if not np.isfinite(table).all() or not np.isnan(full[:, ncol]).all():
        return None
    return table


@functools.cache
def _fastparse():
    """The fastparse module, or None if numba turns out not to be importable."""
    from contactnet.io import fastparse
    return fastparse if fastparse.AVAILABLE else None


def _canonical_rows(frame: RawFrame) -> bytes:
    """Rows re-joined with single spaces; raises on a row with the wrong number of values."""
    rows = frame.data.split(b"\n")
    if frame.data.endswith(b"\n"):
        rows.pop()
    ncol = len(frame.names)
    out = []
    for i, row in enumerate(rows):
        tokens = row.split()
        if len(tokens) != ncol:
            raise ContactnetError(
                f"the row has {len(tokens)} values, but the header names {ncol} columns "
                f"({' '.join(frame.names)})", frame.rows.where(i), fix=_FIX_CORRUPT)
        out.append(b" ".join(tokens))
    return b"\n".join(out) + b"\n"


def _raise_bad_value(frame: RawFrame, canonical: bytes) -> None:
    for i, row in enumerate(canonical.split(b"\n")[:frame.count]):
        for name, token in zip(frame.names, row.split(b" ")):
            problem = token_problem(token)
            if problem:
                raise ContactnetError(f"{problem} in column '{name}'", frame.rows.where(i),
                                      fix="every value must be a finite number; " + _FIX_CORRUPT)
    raise ContactnetError("the rows could not be parsed as numbers", frame.where_header(), fix=_FIX_CORRUPT)


def token_problem(token: bytes) -> str | None:
    """Why a token is not a finite number ('NaN or inf ...', 'non-numeric text ...'), or None."""
    shown = token.decode("latin-1")[:40]
    if _FLOAT_TOKEN.fullmatch(token) is None:
        kind = "NaN or inf" if _NONFINITE_TOKEN.fullmatch(token) else "non-numeric text"
        return f"{kind} {shown!r}"
    if not math.isfinite(float(token)):
        return f"NaN or inf: {shown!r} overflows to inf"
    return None


def _refuse_g_rounded_ids(frame: RawFrame, table: np.ndarray, canonical: bytes,
                          names: Sequence[str], id_names: frozenset[str]) -> None:
    """Refuse ids at or above 1e6 printed in exponent form: %g has rounded them."""
    for k, name in enumerate(names):
        if name not in id_names:
            continue
        big = np.flatnonzero(np.abs(table[:, k]) >= _G_ROUNDING_START)
        if big.size == 0:
            continue
        found = _first_exponent_token(canonical, len(table), len(names), k, big)
        if found is not None:
            row, text = found
            raise ContactnetError(f"ambiguous id {text!r} in column '{name}': printed "
                                  "with %g, it is rounded to 6 digits and names no atom for sure",
                                  frame.rows.where(row), fix=_FIX_IDS)


def _first_exponent_token(canonical: bytes, count: int, ncol: int, k: int,
                          rows: np.ndarray) -> tuple[int, str] | None:
    """Of the given rows, the first whose column k is printed with an exponent, and its text."""
    if _USE_FASTPARSE and (fastparse := _fastparse()) is not None:  # rows it accepted: any whitespace
        starts, ends, has_exponent = fastparse.column_tokens(canonical, count, ncol, k)
        hits = rows[has_exponent[rows]]
        if hits.size == 0:
            return None
        row = int(hits[0])
        return row, canonical[starts[row]:ends[row]].decode("latin-1")
    text = _read_csv(canonical, ncol, usecols=[k], dtype=str).iloc[:, 0].to_numpy()[rows]
    exponent = np.flatnonzero(pd.Series(text).str.contains("[eE]", regex=True).to_numpy())
    return (int(rows[exponent[0]]), text[exponent[0]]) if exponent.size else None


# ---------------------------------------------------------------- shared frame building

def as_integers(values: np.ndarray, name: str, rows: RowLocator) -> np.ndarray:
    """Values as int64, refusing any that are not whole numbers (ids are never rounded)."""
    with np.errstate(invalid="ignore"):  # NaN, inf and values beyond int64 cast to garbage...
        ints = values.astype(np.int64)
        bad = ints != values  # ...which differs from them, as a fraction does
    if bad.any() or (ints.size and max(int(ints.max()), -int(ints.min())) >= _MAX_EXACT_INT):
        with np.errstate(invalid="ignore"):
            bad |= np.abs(values) >= _MAX_EXACT_INT
        row = int(np.flatnonzero(bad)[0])
        raise ContactnetError(f"'{name}' value {values[row]:.17g} is not an integer: ids and flags "
                              "must be whole numbers and are never rounded", rows.where(row), fix=_FIX_IDS)
    return ints


_COORDINATE_SETS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
_VELOCITY = ("vx", "vy", "vz")
_INTEGER_COLUMNS = frozenset({"type", "mol", "ix", "iy", "iz", "proc"})


def unique_names(names: Sequence[str]) -> list[str]:
    """Header names with repeats renamed name#2, name#3 (LIGGGHTS allows `type type`)."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def build_atom_frame(named: Mapping[str, np.ndarray], *, timestep: int, path: Path, box: Box | None,
                     radius: float | None, rows: RowLocator) -> AtomFrame:
    """AtomFrame from per-atom columns by dump name (id, x y z or xs.. / xu.., radius or diameter).

    Columns not used for ids, positions, radii and velocities go to AtomFrame.columns.
    """
    coords = next((axes for axes in _COORDINATE_SETS if all(a in named for a in axes)), None)
    radius_name = next((n for n in ("radius", "diameter") if n in named), None)
    if "id" not in named or coords is None or (radius_name is None and radius is None):
        _raise_missing(named, coords, radius_name, radius, rows)
    ids = as_integers(named["id"], "id", rows)
    _refuse_duplicate_ids(ids, rows)
    positions = _positions(named, coords, box, rows)
    radii = _radii(named, radius_name, radius, rows)
    velocities = np.column_stack([named[v] for v in _VELOCITY]) if all(v in named for v in _VELOCITY) else None
    used = {"id", *coords, *([radius_name] if radius_name else []), *(_VELOCITY if velocities is not None else ())}
    columns = {name: as_integers(values, name, rows) if name in _INTEGER_COLUMNS else values
               for name, values in named.items() if name not in used}
    return AtomFrame(timestep=timestep, ids=ids, positions=positions, radii=radii, velocities=velocities,
                     box=None if box is None else box.bounds, columns=columns, source=path)


def _raise_missing(named: Mapping[str, np.ndarray], coords, radius_name, radius, rows: RowLocator) -> None:
    missing = [what for what, ok in (("id", "id" in named),
                                     ("x y z (or xs ys zs, xu yu zu, xsu ysu zsu)", coords is not None),
                                     ("radius or diameter (or pass radius=)", radius_name or radius is not None))
               if not ok]
    raise ContactnetError(f"missing required column(s): {'; '.join(missing)}. The dump has: "
                          f"{' '.join(named) or 'no columns'}", rows.where(),
                          fix="write them, e.g. `dump d all custom N file id type x y z vx vy vz radius`, "
                              "or give a constant radius (radius=, --radius) when all spheres are alike")


def _refuse_duplicate_ids(ids: np.ndarray, rows: RowLocator) -> None:
    if ids.size and _ids_dense_and_unique(ids):  # the usual case, in O(n) instead of a sort
        return
    order = np.argsort(ids, kind="stable")
    repeated = np.flatnonzero(ids[order][1:] == ids[order][:-1])
    if repeated.size:
        first, second = int(order[repeated[0]]), int(order[repeated[0] + 1])
        raise ContactnetError(f"duplicate atom id {ids[first]} (first at {rows.label(first)})",
                              rows.where(second), fix="atom ids must be unique in a frame; " + _FIX_CORRUPT)


def _ids_dense_and_unique(ids: np.ndarray) -> bool:
    """True if the ids span a range at most a few times their number and none repeats."""
    low, high = int(ids.min()), int(ids.max())
    if high - low > 4 * ids.size + 1024:
        return False
    return int(np.bincount(ids - low).max()) <= 1


def _positions(named: Mapping[str, np.ndarray], coords: tuple[str, str, str], box: Box | None,
               rows: RowLocator) -> np.ndarray:
    raw = np.column_stack([named[a] for a in coords])
    if not coords[0].startswith("xs"):
        return raw
    if box is None:
        raise ContactnetError("scaled coordinates (xs ys zs) need the BOX BOUNDS, which this frame lacks",
                              rows.where(), fix="dump x y z instead of xs ys zs")
    return unscale(raw, box)


def unscale(scaled: np.ndarray, box: Box) -> np.ndarray:
    """x = lo + s·L (plus tilt terms for a triclinic box, whose printed bounds enclose the tilt)."""
    lo, hi = box.bounds[:, 0].copy(), box.bounds[:, 1].copy()
    xy, xz, yz = box.tilt if box.tilt is not None else (0.0, 0.0, 0.0)
    lo[0] -= min(0.0, xy, xz, xy + xz)
    hi[0] -= max(0.0, xy, xz, xy + xz)
    lo[1] -= min(0.0, yz)
    hi[1] -= max(0.0, yz)
    length = hi - lo
    out = lo + scaled * length
    out[:, 0] += scaled[:, 1] * xy + scaled[:, 2] * xz
    out[:, 1] += scaled[:, 2] * yz
    return out


def _radii(named: Mapping[str, np.ndarray], radius_name: str | None, radius: float | None,
           rows: RowLocator) -> np.ndarray:
    n = len(named["id"])
    if radius_name is None:
        if not (math.isfinite(radius) and radius > 0):
            raise ContactnetError(f"radius={radius!r} must be a positive number", rows.where(),
                                  fix="pass the sphere radius in metres")
        return np.full(n, float(radius))
    radii = named[radius_name] / 2.0 if radius_name == "diameter" else np.asarray(named[radius_name])
    bad = np.flatnonzero(~(radii > 0))
    if bad.size:
        row = int(bad[0])
        raise ContactnetError(f"{radius_name} {named[radius_name][row]:.17g} is not positive",
                              rows.where(row), fix=_FIX_CORRUPT)
    return radii


_CONTACT_ID_NAMES = frozenset(c for kw in INTEGER_KEYWORDS for c in PAIR_KEYWORD_COLUMNS[kw])


def build_contact_frame(named: Mapping[str, np.ndarray], *, timestep: int, path: Path, count: int,
                        rows: RowLocator) -> ContactFrame:
    """ContactFrame from per-contact columns named as in PAIR_KEYWORD_COLUMNS.

    Ids absent (no `id` keyword, or a VTK file without them) become -1. columns holds each
    complete keyword by name ((M,) or (M, k)); names outside any keyword go by their own name.
    """
    ints = {name: as_integers(values, name, rows) for name, values in named.items() if name in _CONTACT_ID_NAMES}
    values = {**named, **ints}
    unknown = np.full(count, -1, dtype=np.int64)
    columns: dict[str, np.ndarray] = {}
    consumed = {"id_i", "id_j"}
    for keyword, cols in PAIR_KEYWORD_COLUMNS.items():
        if all(c in values for c in cols):
            columns[keyword] = values[cols[0]] if len(cols) == 1 else np.column_stack([values[c] for c in cols])
            consumed.update(cols)
    columns.update({name: v for name, v in values.items() if name not in consumed})
    pos = columns.get("pos")
    return ContactFrame(timestep=timestep, id_i=values.get("id_i", unknown), id_j=values.get("id_j", unknown),
                        pos_i=None if pos is None else pos[:, :3], pos_j=None if pos is None else pos[:, 3:],
                        force=columns.get("force"), force_normal=columns.get("force_normal"),
                        delta=columns.get("delta"), columns=columns, source=path)


# ---------------------------------------------------------------- text frames

def atoms_from_raw(frame: RawFrame, radius: float | None = None) -> AtomFrame:
    """Parse one `dump custom` frame into an AtomFrame."""
    names = unique_names(frame.names)
    table, canonical = parse_table(frame)
    _refuse_g_rounded_ids(frame, table, canonical, names, frozenset({"id"}))
    named = {name: table[:, k] for k, name in enumerate(names)}
    return build_atom_frame(named, timestep=frame.timestep, path=frame.path, box=frame.box,
                            radius=radius, rows=frame.rows)


def contacts_from_raw(frame: RawFrame, keywords: Sequence[str] | str | None) -> ContactFrame:
    """Parse one `dump local` frame of compute pair/gran/local into a ContactFrame."""
    names = resolve_entry_names(frame.names, keywords, frame.where_names())
    table, canonical = parse_table(frame)
    _refuse_g_rounded_ids(frame, table, canonical, names, _CONTACT_ID_NAMES)
    named = {name: table[:, k] for k, name in enumerate(names)}
    return build_contact_frame(named, timestep=frame.timestep, path=frame.path, count=frame.count,
                               rows=frame.rows)


def scan_atom_frames(path: Path, radius: float | None = None) -> Iterator[PendingFrame]:
    """The frames of a `dump custom` text file, each parsed only when loaded."""
    for raw in scan_frames(path, "ATOMS"):
        yield PendingFrame(raw.timestep, partial(atoms_from_raw, raw, radius))


def scan_contact_frames(path: Path, keywords: Sequence[str] | str | None) -> Iterator[PendingFrame]:
    """The frames of a `dump local` text file, each parsed only when loaded."""
    for raw in scan_frames(path, "ENTRIES"):
        yield PendingFrame(raw.timestep, partial(contacts_from_raw, raw, keywords))
