"""The frames of a text dump: each header parsed, its rows kept as unparsed bytes.

Picking the last frame of a big file, or listing its timesteps, costs a scan, not a parse;
frames with fewer rows (or header lines) than announced are flagged as TruncatedFrame. Each
frame remembers where it starts (byte offset and line), so it can be read again alone.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.compression import open_binary
from contactnet.io.frame_build import Box, RowLocator
from contactnet.io.problems import FIX_CORRUPT, FIX_TRUNCATED, TruncatedFrame
from contactnet.io.text_lines import LineReader

_ROW_BATCH = 1 << 16
SECTION_COUNT_ITEM = {"ATOMS": "NUMBER OF ATOMS", "ENTRIES": "NUMBER OF ENTRIES"}
_SECTION_READER = {"ATOMS": "read_atoms / iter_atom_frames", "ENTRIES": "read_contacts / iter_contact_frames"}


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
    offset: int = 0  # bytes before its ITEM: TIMESTEP line (of the decompressed content)

    @property
    def rows(self) -> RowLocator:
        return RowLocator(self.path, self.timestep, first_line=self.data_line)

    def where_header(self) -> str:
        return locate(self.path, line=self.header_line, timestep=self.timestep)

    def where_names(self) -> str:
        """The ITEM: ATOMS / ITEM: ENTRIES line, just before the rows."""
        return locate(self.path, line=self.data_line - 1, timestep=self.timestep)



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


@dataclass(frozen=True)
class FramePlace:
    """Where a frame found by a scan starts: enough to read it again without the frames before."""

    path: Path
    section: str
    offset: int
    line: int  # of its ITEM: TIMESTEP line

    @classmethod
    def of(cls, frame: RawFrame, section: str) -> FramePlace:
        return cls(frame.path, section, frame.offset, frame.header_line)


def read_frame_at(place: FramePlace) -> RawFrame:
    """The one frame that starts at place (a gzip stream is decompressed up to it)."""
    with open_binary(place.path) as stream:
        stream.seek(place.offset)
        lines = LineReader(stream, place.path, lines_before=place.line - 1, bytes_before=place.offset)
        frame = _read_frame(lines, place.path, place.section, None)
    if frame is None or frame.header_line != place.line:  # the file changed since it was scanned
        raise ContactnetError("the dump changed while it was read: no frame where the scan found one",
                              locate(place.path, line=place.line), fix="read it again once the run has ended")
    return frame


_TIMESTEP_ITEM = b"ITEM: TIMESTEP"
_TAIL_BLOCK = 1 << 20


def frame_offsets_from_end(path: Path, block: int = _TAIL_BLOCK) -> Iterator[int]:
    """Byte offsets of the 'ITEM: TIMESTEP' lines of a plain (uncompressed) text dump, the last
    first, found by reading the file backwards in blocks: the last frame costs the bytes of the
    last frame, whatever the number of frames before it."""
    with open(path, "rb") as stream:
        pos = stream.seek(0, 2)
        carry = b""                  # the start of the block after: an item split across blocks
        while pos > 0:
            start = max(0, pos - block)
            stream.seek(max(0, start - 1))
            before = stream.read(1) if start > 0 else b"\n"   # the byte before the block
            data = stream.read(pos - start) + carry
            end = len(data)
            while (k := data.rfind(_TIMESTEP_ITEM, 0, end)) >= 0:
                if (data[k - 1:k] if k > 0 else before) == b"\n":
                    yield start + k
                end = k
            carry = data[:len(_TIMESTEP_ITEM) - 1]
            pos = start


def read_last_frame(path: Path, section: str, offset: int) -> RawFrame | None:
    """The frame whose 'ITEM: TIMESTEP' line starts at offset, if it is whole and only blank
    space follows it; else None (the careful scan then decides, and says where). Its line
    numbers count from the frame's start: it is for frames that parse without a message."""
    with open(path, "rb") as stream:
        stream.seek(offset)
        lines = LineReader(stream, path, bytes_before=offset)
        try:
            frame = _read_frame(lines, path, section, None)
        except ContactnetError:      # TruncatedFrame included
            return None
        rest = lines.readline()
        while rest is not None and not rest.strip():
            rest = lines.readline()
    return frame if frame is not None and rest is None else None


def _read_frame(lines: LineReader, path: Path, section: str, previous: RawFrame | None) -> RawFrame | None:
    offset = lines.bytes_read
    first = lines.readline()
    while first is not None and not first.strip():  # blank lines between frames hold nothing
        offset = lines.bytes_read
        first = lines.readline()
    if first is None:
        if previous is None:
            raise TruncatedFrame("empty file: no frame in it", str(path), at_end=True,
                                 fix="check that the run wrote this dump; " + FIX_TRUNCATED)
        return None
    header_line = lines.lines_read
    _expect_timestep_item(_decode(first), path, header_line, previous)
    timestep = _int_value(_next_header_line(lines, path, None), "timestep", path, lines.lines_read, None)
    count, box, names = _read_items(lines, path, section, timestep)
    data_line = lines.lines_read + 1
    data, got = _take_rows(lines, count)
    frame = RawFrame(path, timestep, count, box, names, data, header_line, data_line, offset)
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
        locate(path, line=line, timestep=previous.timestep), fix=FIX_CORRUPT)


def _int_value(text: str, what: str, path: Path, line: int, timestep: int | None) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise ContactnetError(f"the {what} must be a non-negative integer, found {_show(text)}",
                              locate(path, line=line, timestep=timestep), fix=FIX_CORRUPT)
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
        if item == SECTION_COUNT_ITEM[section]:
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
        raise ContactnetError(f"no 'ITEM: {SECTION_COUNT_ITEM[section]}' before 'ITEM: {section}'",
                              where, fix=FIX_CORRUPT)
    if not names:
        raise ContactnetError(f"'ITEM: {section}' names no columns", where, fix=FIX_CORRUPT)


def _refuse_item(text: str, item: str | None, section: str, where: str) -> None:
    other = {"ATOMS": "ENTRIES", "ENTRIES": "ATOMS"}[section]
    if item is not None and (item.startswith("NUMBER OF") or item.split()[:1] == [other]):
        kind = "dump local (contacts)" if other == "ENTRIES" else "dump custom (atoms)"
        raise ContactnetError(f"this is a {kind} file ({_show(text)})", where,
                              fix=f"read it with {_SECTION_READER[other]}")
    raise ContactnetError(f"unexpected line {_show(text)} in a frame header", where, fix=FIX_CORRUPT)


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
                                  locate(path, line=lines.lines_read, timestep=timestep), fix=FIX_CORRUPT)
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
            frame.where_header(), at_end=False, fix=FIX_CORRUPT)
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

