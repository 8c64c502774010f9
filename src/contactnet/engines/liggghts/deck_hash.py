"""The hash of what a LIGGGHTS deck tells LIGGGHTS to do: the deck's commands and the files it
reads, without its comments.

A run's fingerprint holds this hash, not a hash of the template folder: an edit of a template
that leaves every deck the same (a comment, a reshuffled include) keeps finished runs reusable,
and a change in the Python that fills the templates (a number's format, a derived value), which a
template hash cannot see, makes them stale. The deck's `#` lines name the case file's path and
the contactnet version: the same run from another checkout or folder must hash the same (the
case's content and the version are in the fingerprint by themselves).
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any, Iterable

# the first line of a LIGGGHTS data file is its title, which LIGGGHTS skips (it names the dump
# the initial state came from: its content is the fingerprint's initial_hash)
_TITLED_FILES = ("initial.data",)


def _commands(text: str) -> bytes:
    """A deck's text without comment lines, blank lines and trailing blanks: the commands."""
    lines = (line.rstrip() for line in text.splitlines())
    return "\n".join(line for line in lines if line and not line.lstrip().startswith("#")).encode()


def deck_content_hash(files: Iterable[Path], root: Path) -> str:
    """SHA-256 (16 hex digits) of a rendered deck's files under `root`: each file's name relative
    to root and its content (the deck's commands only, a data file without its title line, a
    mesh as written), in name order."""
    root = Path(root).resolve()
    digest = hashlib.sha256()
    for path in sorted(Path(p).resolve() for p in files):
        name = path.relative_to(root).as_posix()
        data = path.read_bytes()
        if name.endswith(".deck"):
            content = _commands(data.decode("utf-8"))
        elif name in _TITLED_FILES:
            content = data.split(b"\n", 1)[-1]
        else:
            content = data
        digest.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    return digest.hexdigest()[:16]


def expected_deck_hash(case: Any, initial: Any = None) -> str:
    """The deck hash a LIGGGHTS run of `case` (from the particle set `initial`, if any) would
    record: its deck rendered now into a scratch folder and hashed. A case the deck refuses
    raises as rendering it does (a ContactnetError naming the key)."""
    from contactnet.engines.liggghts.deck import render_deck
    from contactnet.physics.parameters import derive

    with tempfile.TemporaryDirectory(prefix="contactnet-deck-") as scratch:
        rendered = render_deck(case, derive(case), scratch, initial=initial)
        return deck_content_hash(rendered.files, Path(scratch))
