"""The registry of dump formats, in the manner of meshio's `read`: each format is registered
once with its suffixes and a content sniffer, and every reader asks `detect` which one a file is.

A file's suffix only narrows the candidates (LIGGGHTS dump names are free, and `.vtk` holds
particles or contacts); the content decides. gzip is a layer under the formats, told by
its magic bytes (compression.py), so each is also read gzipped (but .vtu). An explicit
format= overrides the detection. A file that no format claims is a ContactnetError naming
the file and the known formats.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path
from typing import Any

from contactnet.errors import ContactnetError
from contactnet.io import dump_text, vtk
from contactnet.io.compression import GZIP_SUFFIX, read_head, strip_gzip_suffix
from contactnet.io.frames import ATOMS, CONTACTS, WALLS, PendingFrame
from contactnet.io.problems import TruncatedFrame

# Enough for the header of a text dump's first frame (about ten lines) and an XML file's
# opening tags, however long the lines of a damaged file.
HEAD_BYTES = 1 << 16
READERS = {ATOMS: "read_atoms / iter_atom_frames", CONTACTS: "read_contacts / iter_contact_frames",
           WALLS: "io.wall_contacts.read_wall_contacts"}
_KIND_WORDS = {ATOMS: "an atom dump", CONTACTS: "a contact (pair) dump", WALLS: "a particle-wall contact dump"}
# The compute name contactnet's decks give wall/gran/local: its columns tell a wall-contact dump
# from a pair dump (both are dump local ENTRIES); a dump of another compute name needs format=.
WALL_COMPUTE = "wall_contacts"


class Probe:
    """What the sniffers look at: a file's first bytes (decompressed) and, computed once,
    its VTK container and kind."""

    def __init__(self, path: Path):
        self.path = path

    @cached_property
    def head(self) -> bytes:
        return read_head(self.path, HEAD_BYTES)

    @cached_property
    def vtk_container(self) -> str | None:
        return vtk.container_of(self.head)

    @cached_property
    def vtk_kind(self) -> str | None:
        return None if self.vtk_container is None else vtk.kind_of(self.path, self.vtk_container)

    @cached_property
    def text_section(self) -> str | None:
        return dump_text.section_of(self.head) if dump_text.is_text_dump(self.head) else None


Scanner = Callable[[Path, Any], Iterator[PendingFrame]]


@dataclass(frozen=True)
class Format:
    """One dump format: what it holds, the suffixes it goes by, how to recognise its content
    and how to scan a file of it into pending frames.

    suffixes () means any name (LIGGGHTS text dumps are named freely). steps_in_names: the
    file holds one frame whose timestep only its name gives (VTK). gzipped: read gzipped too.
    """

    name: str
    kind: str
    suffixes: tuple[str, ...]
    description: str
    sniff: Callable[[Probe], bool]
    scan: Scanner
    steps_in_names: bool = False
    gzipped: bool = True
    # the last frame of a file read without the frames before it, or None where the scan decides
    last: Callable[[Path, Any], Any] | None = None


FORMATS: dict[str, Format] = {}


def register(fmt: Format) -> Format:
    """Add a format to the registry (a name is registered once)."""
    if fmt.name in FORMATS:
        raise ValueError(f"format {fmt.name!r} is registered already")
    FORMATS[fmt.name] = fmt
    return fmt


def _text_format(name: str, section: str, kind: str, description: str, scan: Scanner,
                 last: Callable[[Path, Any], Any]) -> Format:
    return Format(name, kind, (), description, lambda probe: probe.text_section == section, scan, last=last)


def _vtk_format(container: str, kind: str, description: str) -> Format:
    scan = partial(vtk.scan_atom_frames if kind == ATOMS else vtk.scan_contact_frames, container=container)
    return Format(f"{container}-{kind}", kind, (f".{container}",), description,
                  lambda probe: probe.vtk_container == container and probe.vtk_kind == kind, scan,
                  steps_in_names=True, gzipped=container != vtk.VTU)  # meshio reads .vtu from a path


register(_text_format("dump-atoms", dump_text.ATOMS_SECTION, ATOMS,
                      "a dump custom (atoms) text file", dump_text.scan_atom_frames,
                      dump_text.last_atom_frame))


def _names_wall_compute(probe: Probe) -> bool:
    return f"c_{WALL_COMPUTE}[".encode() in probe.head


register(Format("dump-local", CONTACTS, (), "a dump local (contacts) text file of compute pair/gran/local",
                lambda probe: probe.text_section == dump_text.ENTRIES_SECTION and not _names_wall_compute(probe),
                dump_text.scan_contact_frames, last=dump_text.last_contact_frame))
# wall contacts are read by timestep (the atoms' frame), so they need no last-frame shortcut
register(Format("dump-walls", WALLS, (), f"a dump local text file of compute wall/gran/local (c_{WALL_COMPUTE}[k])",
                lambda probe: probe.text_section == dump_text.ENTRIES_SECTION and _names_wall_compute(probe),
                dump_text.scan_contact_frames))
register(_vtk_format(vtk.LEGACY, ATOMS, "a legacy VTK file of particles (points with point data, no LINE cells)"))
register(_vtk_format(vtk.LEGACY, CONTACTS, "a legacy VTK file that holds contacts (LINE cells)"))
register(_vtk_format(vtk.VTU, ATOMS, "an XML VTK UnstructuredGrid (.vtu) of particles (point data)"))
register(_vtk_format(vtk.VTU, CONTACTS, "an XML VTK UnstructuredGrid (.vtu) that holds contacts (cell data)"))
register(_vtk_format(vtk.VTP, ATOMS, "an XML VTK PolyData (.vtp) of particles (point data)"))
register(_vtk_format(vtk.VTP, CONTACTS, "an XML VTK PolyData (.vtp) that holds contacts (LINE cells)"))


def known_formats(kind: str | None = None) -> str:
    """The registered formats (of one kind) for messages: 'dump-atoms[.gz], ..., vtu-atoms, ...'
    ([.gz]: also read gzipped)."""
    return ", ".join(f.name + (f"[{GZIP_SUFFIX}]" if f.gzipped else "")
                     for f in FORMATS.values() if kind is None or f.kind == kind)


def named(name: str, kind: str | None = None) -> Format:
    """The format registered under name, checked to hold kind (when given)."""
    fmt = FORMATS.get(str(name).strip().lower())
    if fmt is None:
        raise ContactnetError(f"unknown dump format {name!r}", "format=", fix=f"give one of: {known_formats(kind)}")
    if kind is not None and fmt.kind != kind:
        raise ContactnetError(f"format {fmt.name!r} holds {fmt.kind}, and {READERS[kind]} reads {kind}",
                              "format=", fix=f"give one of: {known_formats(kind)}, or read it with {READERS[fmt.kind]}")
    return fmt


def detect(path: Path, kind: str | None = None, format: str | None = None) -> Format:
    """The format of a file: format= when given, else the one whose sniffer claims the content.

    Formats whose suffix the name has are sniffed first, then all others. A file of the other
    kind is refused with the reader to use. If none claims the file, the reader (of the asked
    kind) that its suffix suggests reads its first frame, so a damaged file's error names its
    line; that error, or the one for a file nothing reads, names the known formats.
    """
    if format is not None:
        return named(format, kind)
    probe = Probe(path)
    suffix = Path(strip_gzip_suffix(path.name.lower())).suffix
    by_suffix = [f for f in FORMATS.values() if suffix in f.suffixes] or \
                [f for f in FORMATS.values() if not f.suffixes]
    others = [f for f in FORMATS.values() if f not in by_suffix]
    found = next((f for f in by_suffix + others if f.sniff(probe)), None)
    if found is not None:
        if kind is not None and found.kind != kind:
            raise ContactnetError(f"this is {found.description}, not {_KIND_WORDS[kind]}", str(path),
                                  fix=f"read it with {READERS[found.kind]} (or give format= if it is misread)")
        return found
    fallback = [f for f in by_suffix if kind is None or f.kind == kind]
    if fallback:
        _raise_what_the_reader_finds(fallback[0], path)
        if kind is not None and len(fallback) == 1:
            return fallback[0]
    start = probe.head.lstrip()[:40].decode("latin-1")
    shown = f"it starts {start.splitlines()[0]!r}" if start else "it is empty"
    raise ContactnetError(f"not a dump format contactnet reads ({shown})", str(path),
                          fix=f"give a file of one of: {known_formats(kind)}; or name its format with format=")


def _raise_what_the_reader_finds(fmt: Format, path: Path) -> None:
    """Read the first frame of a file no sniffer claims with the reader its name suggests, for
    that reader's located error (a damaged header names its line), told the known formats too;
    returns if the frame reads. A truncated file stays a TruncatedFrame, which skip_incomplete
    may skip."""
    try:
        pending = next(iter(fmt.scan(path, None)), None)
        if pending is not None:
            pending.load()
    except TruncatedFrame:
        raise
    except ContactnetError as exc:
        raise ContactnetError(exc.what, exc.where, f"{exc.fix}; contactnet reads {known_formats()}",
                              exc.details) from None
