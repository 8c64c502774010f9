"""What a VTK file is, from its content: which container (legacy, .vtu, .vtp) and whether it
holds particles or contacts. Never from its name."""

from __future__ import annotations

import re
from pathlib import Path

from contactnet.io.compression import DECOMPRESSION_ERRORS, open_binary, unreadable
from contactnet.io.frames import ATOMS, CONTACTS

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
