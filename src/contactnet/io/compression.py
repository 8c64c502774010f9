"""Opening dump files: plain or gzipped, recognised by their first bytes, never by their name.

Every failure to open or decompress becomes a ContactnetError naming the file, so a .gz file
that is cut or corrupt near its start reaches the user as a message, not a zlib traceback.
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path
from typing import BinaryIO

from contactnet.errors import ContactnetError
from contactnet.io.problems import TruncatedFrame

GZIP_MAGIC = b"\x1f\x8b"
GZIP_SUFFIX = ".gz"
# Errors a damaged gzip stream raises on read: BadGzipFile (an OSError) for a bad header,
# zlib.error for corrupt deflate data; EOFError (a stream cut short) is handled apart.
DECOMPRESSION_ERRORS = (OSError, zlib.error)
_FIX_GZIP = "the compressed file is damaged; compress the dump again (gzip FILE) or give the plain file"
_SNIFF_CHUNK = 1 << 13


def is_gzip(magic: bytes) -> bool:
    """Whether a file's first bytes are gzip's magic number."""
    return magic[:2] == GZIP_MAGIC


def open_binary(path: Path) -> BinaryIO:
    """Open a file for reading bytes, gunzipping transparently when it starts like gzip."""
    try:
        stream = open(path, "rb")
        magic = stream.read(2)
    except OSError as exc:
        raise ContactnetError(f"cannot open the file: {exc.strerror or exc}", str(path),
                              fix="check the path and the permissions") from exc
    if is_gzip(magic):
        stream.close()
        return gzip.open(path, "rb")
    stream.seek(0)
    return stream


def unreadable(path: Path, exc: BaseException, where: str | None = None) -> ContactnetError:
    """The error for a read that failed inside a (possibly compressed) file; where defaults to the file."""
    compressed = isinstance(exc, (zlib.error, gzip.BadGzipFile))
    return ContactnetError(f"cannot read the file: {'gzip data corrupt: ' if compressed else ''}{exc}",
                           where or str(path), fix=_FIX_GZIP if compressed else "check the file")


def read_head(path: Path, size: int) -> bytes:
    """Up to size bytes of the file's (decompressed) content, for sniffing its format; a
    ContactnetError naming the file when it cannot be opened or its gzip stream is corrupt. A
    gzip stream cut short gives the bytes before the cut: the reader reports the cut where
    it meets it."""
    pieces: list[bytes] = []
    got = 0
    with open_binary(path) as stream:
        while got < size:
            try:
                piece = stream.read(min(_SNIFF_CHUNK, size - got))
            except EOFError:  # a cut gzip stream: the bytes before the cut are still the file's
                if not pieces:
                    raise TruncatedFrame("the compressed file ends before its first frame", str(path),
                                         at_end=True) from None
                break
            except DECOMPRESSION_ERRORS as exc:
                raise unreadable(path, exc) from exc
            if not piece:
                break
            pieces.append(piece)
            got += len(piece)
    return b"".join(pieces)


def read_all(path: Path) -> bytes:
    """The whole (decompressed) content of a file; a gzip stream cut short is a TruncatedFrame
    at the end (skip_incomplete may skip it), any other failure a ContactnetError."""
    with open_binary(path) as stream:
        try:
            return stream.read()
        except EOFError as exc:
            raise TruncatedFrame(f"the compressed file ends early ({exc})", str(path), at_end=True) from exc
        except DECOMPRESSION_ERRORS as exc:
            raise unreadable(path, exc) from exc


def strip_gzip_suffix(name: str) -> str:
    """A file name without a final .gz (any case)."""
    return name[:-len(GZIP_SUFFIX)] if name.lower().endswith(GZIP_SUFFIX) else name
