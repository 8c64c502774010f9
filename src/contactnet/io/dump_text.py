"""LAMMPS/LIGGGHTS text dumps: `dump custom` atoms and `dump local` entries, plain or gzipped.

The pieces, one module each: compression (opening, gzip by its magic bytes), text_lines
(whole lines in big chunks), text_scan (frame headers, rows kept unparsed, frame places),
text_rows (rows to a float64 table) and frame_build (named columns to frames, shared with
the VTK readers). This module joins them into the two text formats and their sniffer.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from functools import partial
from pathlib import Path

from contactnet.io.frame_build import CONTACT_ID_NAMES, build_atom_frame, build_contact_frame, unique_names
from contactnet.io.frames import AtomFrame, ContactFrame, PendingFrame
from contactnet.io.pair_keywords import resolve_entry_names
from contactnet.io.text_rows import parse_table, refuse_g_rounded_ids
from contactnet.errors import ContactnetError
from contactnet.io.compression import GZIP_MAGIC
from contactnet.parallel import read_ahead
from contactnet.io.text_scan import FramePlace, RawFrame, frame_offsets_from_end, read_frame_at, read_last_frame, scan_frames

ATOMS_SECTION, ENTRIES_SECTION = "ATOMS", "ENTRIES"


def atoms_from_raw(frame: RawFrame, radius: float | None = None) -> AtomFrame:
    """Parse one `dump custom` frame into an AtomFrame."""
    names = unique_names(frame.names)
    table, canonical = parse_table(frame)
    refuse_g_rounded_ids(frame, table, canonical, names, frozenset({"id"}))
    named = {name: table[:, k] for k, name in enumerate(names)}
    return build_atom_frame(named, timestep=frame.timestep, path=frame.path, box=frame.box,
                            radius=radius, rows=frame.rows)


def contacts_from_raw(frame: RawFrame, keywords: Sequence[str] | str | None) -> ContactFrame:
    """Parse one `dump local` frame of compute pair/gran/local into a ContactFrame."""
    names = resolve_entry_names(frame.names, keywords, frame.where_names())
    table, canonical = parse_table(frame)
    refuse_g_rounded_ids(frame, table, canonical, names, CONTACT_ID_NAMES)
    named = {name: table[:, k] for k, name in enumerate(names)}
    return build_contact_frame(named, timestep=frame.timestep, path=frame.path, count=frame.count,
                               rows=frame.rows)


def _reparse(place: FramePlace, parse, option):
    return parse(read_frame_at(place), option)


def _scan(path: Path, section: str, parse, option) -> Iterator[PendingFrame]:
    # the next frame is scanned (read, its rows counted) while the consumer parses this one
    for raw in read_ahead(scan_frames(path, section)):
        yield PendingFrame(raw.timestep, partial(parse, raw, option),
                           partial(_reparse, FramePlace.of(raw, section), parse, option))


def scan_atom_frames(path: Path, radius: float | None = None) -> Iterator[PendingFrame]:
    """The frames of a `dump custom` text file, each parsed only when loaded."""
    return _scan(path, ATOMS_SECTION, atoms_from_raw, radius)


def scan_contact_frames(path: Path, keywords: Sequence[str] | str | None) -> Iterator[PendingFrame]:
    """The frames of a `dump local` text file, each parsed only when loaded."""
    return _scan(path, ENTRIES_SECTION, contacts_from_raw, keywords)


def _last(path: Path, section: str, parse, option):
    """The last frame of a plain text dump, read from the file's end (frame_offsets_from_end),
    or None where the careful scan must decide: a gzip file (a deflate stream cannot be read
    backwards: its last frame costs a decompression of the whole file), a last frame cut short,
    anything irregular, or a parse that raises (the scan gives the message its line numbers)."""
    with open(path, "rb") as stream:
        if stream.read(2) == GZIP_MAGIC:
            return None
    offset = next(frame_offsets_from_end(path), None)
    if offset is None or (raw := read_last_frame(path, section, offset)) is None:
        return None
    try:
        return parse(raw, option)
    except ContactnetError:
        return None


def last_atom_frame(path: Path, radius: float | None = None) -> AtomFrame | None:
    """The last frame of a plain `dump custom` file without scanning the frames before it (or None)."""
    return _last(path, ATOMS_SECTION, atoms_from_raw, radius)


def last_contact_frame(path: Path, keywords: Sequence[str] | str | None) -> ContactFrame | None:
    """The last frame of a plain `dump local` file without scanning the frames before it (or None)."""
    return _last(path, ENTRIES_SECTION, contacts_from_raw, keywords)


def section_of(head: bytes) -> str | None:
    """'ATOMS' or 'ENTRIES' from the first frame header in a text dump's first bytes (the
    NUMBER OF ATOMS/ENTRIES item, or the column line), or None if the head names neither:
    then it is no text dump, or a damaged one whose reader names the fault."""
    for raw in head.split(b"\n", 64)[:64]:
        line = raw.strip()
        for section in (ATOMS_SECTION, ENTRIES_SECTION):
            if line == b"ITEM: NUMBER OF " + section.encode() or line.startswith(b"ITEM: " + section.encode()):
                return section
    return None


def is_text_dump(head: bytes) -> bool:
    """Whether the content starts (after blank lines) with a dump's 'ITEM: TIMESTEP'."""
    return head.lstrip().startswith(b"ITEM: TIMESTEP")


def compute_columns(head: bytes) -> bool:
    """Whether the first 'ITEM: ENTRIES' line names compute columns (c_ID[k]), whose meaning
    only the compute's keywords give."""
    for raw in head.split(b"\n", 64)[:64]:
        if raw.startswith(b"ITEM: ENTRIES"):
            return b" c_" in raw
    return False
