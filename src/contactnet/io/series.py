"""A reader object per dump series, in the manner of MDAnalysis's readers: its timesteps, its
length, indexing, `frame_at(step)` and lazy iteration, each frame parsed only when asked for.

The timesteps are known without parsing a frame: a series of several files numbered as
LIGGGHTS numbers `dump ... atoms_*.dump` takes them from the names (no file is opened); a
single file, or files without distinct numbers, from a scan of the frame headers. A frame
read through a name is checked against it, so a misnamed file is an error, never a wrong frame.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.formats import Format, detect, named
from contactnet.io.frames import ATOMS, CONTACTS, WALLS, AtomFrame, ContactFrame, PendingFrame
from contactnet.io.paths import PathsLike, describe, expand_paths
from contactnet.io.problems import TruncatedFrame
from contactnet.io.timestep_names import timestep_from_name

Frame = AtomFrame | ContactFrame
STEPS_FROM = ("auto", "names", "content")
_FIX_NAMES = ("name each file by the step of its one frame (as LIGGGHTS's `dump ... atoms_*.dump` does), "
              "or pass steps_from='content'")


@dataclass(frozen=True)
class _Entry:
    """One frame of the index: its timestep, its file, and how to read it again (None: the
    step came from the file's name, and the file's one frame is read and checked)."""

    timestep: int
    file: int
    reload: Callable[[], Frame] | None


class DumpSeries(Sequence):
    """The frames of a series of dump files of one kind ('atoms' or 'contacts'), in timestep order.

    paths: files or glob patterns (expand_paths). format: a registered format name that
    overrides the detection (formats.FORMATS). radius: the constant sphere radius of atom dumps
    without radius or diameter. keywords: the pair/gran/local keywords of contact dumps (None
    for dumps that name their columns, and VTK). skip_incomplete drops, with a warning, a
    truncated last frame of the last file; any other truncated frame is an error.
    steps_from: 'names', 'content' or 'auto' (names for several distinctly numbered files).
    detected: formats already detected by file (sort_by_kind's), so no file is sniffed twice.
    """

    def __init__(self, paths: PathsLike, kind: str = ATOMS, *, format: str | None = None,
                 radius: float | None = None, keywords: Sequence[str] | str | None = None,
                 skip_incomplete: bool = False, steps_from: str = "auto",
                 detected: Mapping[Path, Format] | None = None):
        if kind not in (ATOMS, CONTACTS, WALLS):
            raise ContactnetError(f"a dump series holds '{ATOMS}' or '{CONTACTS}' (or '{WALLS}'), not {kind!r}", "kind=")
        if steps_from not in STEPS_FROM:
            raise ContactnetError(f"steps_from must be one of {', '.join(STEPS_FROM)}, not {steps_from!r}",
                                  "steps_from=")
        self.kind = kind
        self.files = expand_paths(paths)
        self.skip_incomplete = skip_incomplete
        self._format = None if format is None else named(format, kind)
        self._option = check_radius(radius) if kind == ATOMS else keywords
        self._names = self._steps_in_names(steps_from)
        self._formats: dict[int, Format] = {k: detected[path] for k, path in enumerate(self.files)
                                             if path in (detected or {}) and detected[path].kind == kind}
        self._index: list[_Entry] | None = None

    def __repr__(self) -> str:
        return f"DumpSeries({self.kind}, {describe(self.files)})"

    # ------------------------------------------------------------ the index

    @property
    def timesteps(self) -> list[int]:
        """The timesteps of the frames, in order, known without parsing any frame."""
        return [entry.timestep for entry in self._entries()]

    def __len__(self) -> int:
        return len(self._entries())

    def __getitem__(self, index):
        """The frame at a position (negative counts from the end), or a list for a slice."""
        entries = self._entries()
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(entries)))]
        return self._read(entries[index])

    def frame_at(self, step: int) -> Frame:
        """The frame of a timestep; an error listing the available timesteps if there is none."""
        if self._names or self._index is not None:
            entry = next((e for e in self._entries() if e.timestep == step), None)
            if entry is not None and (frame := self._read(entry)) is not None:
                return frame
            if not self._names:
                self._absent(step, self.timesteps)
        # No index yet, or names that lack the step (a file may hold frames its name does not
        # say): scan the headers until the step, parsing only its frame.
        seen: list[int] = []
        for k in range(len(self.files)):
            for pending in self._scan(k):
                if pending.timestep == step and (frame := self._load(pending.load, k)) is not None:
                    return frame
                seen.append(pending.timestep)
        self._absent(step, seen)

    def _absent(self, step: int, available: Sequence[int]):
        raise ContactnetError(f"no frame with timestep {step}; available: {list_timesteps(available)}",
                              describe(self.files), fix="pick one of the available timesteps, or frame='last'")

    def _entries(self) -> list[_Entry]:
        if self._index is None:
            entries = self._index_from_names() if self._names else self._index_from_content()
            # A killed run's last frame may look whole to a scan (a name, a VTK file's name):
            # where it may be skipped, it is read once to know.
            if self.skip_incomplete and entries and self._read(entries[-1]) is None:
                entries.pop()
            self._index = entries
        return self._index

    def _steps_in_names(self, steps_from: str) -> bool:
        if steps_from == "content":
            return False
        steps = [timestep_from_name(path) for path in self.files]
        usable = None not in steps and len(set(steps)) == len(steps)
        if steps_from == "names" and not usable:
            raise ContactnetError("steps_from='names' needs a different number in the name of every file",
                                  describe(self.files), fix="pass steps_from='content' (or 'auto')")
        return usable and (steps_from == "names" or len(self.files) > 1)

    def _index_from_names(self) -> list[_Entry]:
        return [_Entry(timestep_from_name(path), k, None) for k, path in enumerate(self.files)]

    def _index_from_content(self) -> list[_Entry]:
        # Only each frame's way back is kept (a place in its file), not the rows the scan read.
        return [_Entry(pending.timestep, k, pending.reload)
                for k in range(len(self.files)) for pending in self._scan(k)]

    def _read(self, entry: _Entry) -> Frame | None:
        if entry.reload is not None:
            return self._load(entry.reload, entry.file)
        path = self.files[entry.file]
        scan = self._scan(entry.file)
        first = next(scan, None)
        if first is None:
            return None
        if first.timestep != entry.timestep:
            raise ContactnetError(f"the file's name gives timestep {entry.timestep}, but its frame is timestep "
                                  f"{first.timestep}", locate(path, timestep=first.timestep), fix=_FIX_NAMES)
        frame = self._load(first.load, entry.file)
        if (extra := next(scan, None)) is not None:
            raise ContactnetError(f"the file holds more than one frame (timestep {extra.timestep} after "
                                  f"{first.timestep}), so its name cannot give its timestep",
                                  str(path), fix=_FIX_NAMES)
        return frame

    # ------------------------------------------------------------ frames in order

    def __iter__(self) -> Iterator[Frame]:
        """The frames one at a time, each parsed when reached."""
        for k in range(len(self.files)):
            for pending in self._scan(k):
                if (frame := self._load(pending.load, k)) is not None:
                    yield frame

    def last(self) -> Frame:
        """The last complete frame, reading files from the last backwards: earlier files are not
        opened once a later one has a frame. A plain text file's last frame is read from its end
        (its format's `last`); otherwise, and whenever that cannot decide, the frames before the
        last are scanned, not parsed."""
        for k in range(len(self.files) - 1, -1, -1):
            if (frame := self._seek_last(k)) is not None:
                return frame
            last: PendingFrame | None = None
            for pending in self._scan(k):
                last = pending
            if last is not None and (frame := self._load(last.load, k)) is not None:
                return frame
        raise ContactnetError("no complete frame in the dump files", describe(self.files),
                              fix="the run wrote no complete frame yet; let it run longer")

    def select(self, frame: int | str) -> Frame:
        """frame='last' (the last complete frame) or a timestep (frame_at)."""
        wanted = frame_choice(frame)
        return self.last() if wanted == "last" else self.frame_at(wanted)

    # ------------------------------------------------------------ one file

    def _seek_last(self, k: int) -> Frame | None:
        """File k's last frame by its format's `last` (read from the end), or None: no such
        reader, or one that leaves the decision to the scan (which also meets a file too cut
        to sniff, and reports it as the scan does)."""
        try:
            seek = self.format_of(k).last
        except TruncatedFrame:
            return None
        return None if seek is None else seek(self.files[k], self._option)

    def format_of(self, k: int) -> Format:
        """The format of the k-th file: the one given, else detected from its content."""
        if self._format is not None:
            return self._format
        if k not in self._formats:
            self._formats[k] = detect(self.files[k], self.kind)
        return self._formats[k]

    def _may_skip(self, k: int) -> bool:
        return self.skip_incomplete and k == len(self.files) - 1

    def _scan(self, k: int) -> Iterator[PendingFrame]:
        """The pending frames of file k; a truncated end is dropped where skip_incomplete allows."""
        path = self.files[k]
        try:
            yield from self.format_of(k).scan(path, self._option)
        except TruncatedFrame as exc:
            if not _skippable(exc, self._may_skip(k)):
                raise

    def _load(self, load: Callable[[], Frame], k: int) -> Frame | None:
        try:
            return load()
        except TruncatedFrame as exc:
            if not _skippable(exc, self._may_skip(k)):
                raise
            return None


def _skippable(exc: TruncatedFrame, may_skip: bool) -> bool:
    """Whether to drop a truncated frame (warning about it): only the end of the last file."""
    if not (may_skip and exc.at_end):
        return False
    warnings.warn(f"skipped an incomplete last frame: {exc.what} ({exc.where})", stacklevel=5)
    return True


def frame_choice(frame: int | str) -> int | str:
    """'last' or a timestep from what a caller passed ('last', 20000, '20000'); else an error."""
    if isinstance(frame, str) and frame.strip().lower() == "last":
        return "last"
    if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool) and frame >= 0:
        return int(frame)
    if isinstance(frame, str) and frame.strip().isdigit():
        return int(frame)
    raise ContactnetError(f"frame must be 'last' or a timestep, not {frame!r}", fix="e.g. frame='last' or frame=20000")


def list_timesteps(seen: Sequence[int], limit: int = 12) -> str:
    """Timesteps for a message: all of them, or the first and last few and how many."""
    if not seen:
        return "none"
    if len(seen) <= limit:
        return " ".join(map(str, seen))
    half = limit // 2
    return f"{' '.join(map(str, seen[:half]))} ... {' '.join(map(str, seen[-half:]))} ({len(seen)} frames)"


def check_radius(radius: float | None) -> float | None:
    """A constant sphere radius as a positive finite float (None stays None); else an error."""
    if radius is None:
        return None
    try:
        value = float(radius)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ContactnetError(f"radius={radius!r} must be a positive number of metres", fix="e.g. radius=0.001")
    return value


@dataclass(frozen=True)
class SortedDumps:
    """Dump files sorted by what they hold, each with the format its content showed."""

    atoms: list[Path]
    contacts: list[Path]
    formats: dict[Path, Format]
    walls: list[Path] = field(default_factory=list)    # particle-wall contacts (io.wall_contacts)


def sort_by_kind(paths: PathsLike) -> SortedDumps:
    """Expand files and patterns and sort them into atom and contact dumps by their content."""
    formats = {path: detect(path) for path in expand_paths(paths)}
    return SortedDumps([p for p, f in formats.items() if f.kind == ATOMS],
                       [p for p, f in formats.items() if f.kind == CONTACTS], formats,
                       [p for p, f in formats.items() if f.kind == WALLS])
