"""Reading whole lines of a (possibly gzipped) text dump in big chunks, counting them for messages."""

from __future__ import annotations

from pathlib import Path
from typing import BinaryIO

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.compression import DECOMPRESSION_ERRORS, unreadable
from contactnet.io.fast_path import fastparse_module
from contactnet.io.problems import FIX_CORRUPT, TruncatedFrame

_CHUNK = 1 << 22
# No dump line comes near this; a longer one means the file is not a text dump, and
# buffering it further would only grow memory.
_MAX_LINE = 1 << 24
# Up to this many lines at once are counted by numpy, above by fastparse.newline_end. Measured
# (whole takes of 110-byte rows, loaded machine): 3000 lines 0.10 ms numpy / 0.05 ms compiled,
# 20 000 lines 0.6 / 0.2 ms, 100 000 lines 15 / 2 ms; the compiled count's first call in a
# process loads numba (~1 s), which a small frame's analysis avoids altogether. The same
# bound as text_rows.SMALL_TOKENS in rows of 5 columns, so a frame takes one path or the other.
SMALL_LINES = 20_000


class LineReader:
    """Reads whole lines, one or n at a time, from a binary stream in big chunks.

    The chunks go into one reused buffer (readinto: no fresh multi-megabyte allocation, and so
    no page faults, per chunk). Newlines are searched only as far as the lines asked for: one
    line is a memchr, n lines one compiled count (fastparse.newline_end; numpy for few lines or without numba),
    so the rows of a frame cost one pass over their bytes, not a list of every newline's offset.
    Counts the lines and bytes consumed (for error messages, and for where a frame starts);
    a reader over a stream already moved to a frame's start is told that frame's place.
    """

    def __init__(self, stream: BinaryIO, path: Path, chunk_size: int = _CHUNK, *,
                 lines_before: int = 0, bytes_before: int = 0):
        self._stream = stream
        self._path = path
        self._chunk = chunk_size
        self._buf = bytearray(chunk_size)
        self._view = np.frombuffer(self._buf, dtype=np.uint8)  # the same bytes, for the counters
        self._size = 0  # valid bytes in _buf
        self._pos = 0
        self.lines_read = lines_before
        self.bytes_read = bytes_before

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
        if n > SMALL_LINES and (fastparse := fastparse_module()) is not None:
            end, found = fastparse.newline_end(self._view, pos, size, n)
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
        self.bytes_read += end - self._pos
        self._pos = end
        return piece

    def _fill(self) -> bool:
        """Keep the unfinished line, read the next chunk after it."""
        rest = self._size - self._pos
        if rest > _MAX_LINE:
            raise ContactnetError(f"line longer than {_MAX_LINE >> 20} MiB: not a text dump",
                                  locate(self._path, line=self.lines_read + 1), fix=FIX_CORRUPT)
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
        except DECOMPRESSION_ERRORS as exc:
            raise unreadable(self._path, exc, where) from exc

