"""Writing a file so that a reader sees the old file or the whole new one, never a part.

Everything contactnet writes goes to a temporary sibling and is renamed onto its name when the
write has succeeded: an interrupted run or analysis leaves no half-written deck, dump, record
or figure behind, and a failed write leaves the previous file in place.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary sibling of `path`; rename it onto `path` only if the block succeeds.

    The temporary name keeps the suffix (".name.<pid>.tmp.png"), because meshio and matplotlib
    choose the format from it, and the process id, so two writers never share one.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename is None and exc.errno is not None:     # (an OSError("text") keeps its text)
            # a write through an open file (a full disk met by gzip, numpy or meshio) names no
            # file: name the one being written, so the message can say where
            exc.filename = str(path)
        raise
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Binary data (a pickled call or result), written as write_text_atomic writes text."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
