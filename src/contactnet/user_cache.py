"""The folder where contactnet keeps what it can compute again but need not: integrated
collisions (physics.collision_cache) and compiled deck templates (engines.liggghts.deck).

$CONTACTNET_CACHE_DIR, else $XDG_CACHE_HOME/contactnet, else ~/.cache/contactnet; each user of
it takes a subfolder. CONTACTNET_NO_CACHE=1 turns every cache off. What is kept there only
saves time: a cache that is missing, damaged or unwritable changes no result. A part that adds a
file per computation keeps itself bounded (prune_oldest).
"""

from __future__ import annotations

import os
from pathlib import Path

NO_CACHE_ENV = "CONTACTNET_NO_CACHE"
CACHE_DIR_ENV = "CONTACTNET_CACHE_DIR"


def user_cache_dir(part: str) -> Path | None:
    """The subfolder `part` of the cache (not created here), or None when the cache is off."""
    if os.environ.get(NO_CACHE_ENV, "") not in ("", "0"):
        return None
    if os.environ.get(CACHE_DIR_ENV):
        return Path(os.environ[CACHE_DIR_ENV]) / part
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "contactnet" / part


def prune_oldest(folder: Path, keep: int, pattern: str = "*.json") -> int:
    """Remove the least recently written files matching `pattern` in `folder` beyond the newest
    `keep` (a cache must not grow without bound over years of cases); the number removed.
    Failures are ignored: another process may be pruning the same folder."""
    try:
        entries = [(e.stat().st_mtime, e.path) for e in os.scandir(folder)
                   if e.is_file() and Path(e.name).match(pattern)]
    except OSError:
        return 0
    if len(entries) <= keep:
        return 0
    entries.sort()
    removed = 0
    for _, path in entries[:len(entries) - keep]:
        try:
            os.unlink(path)
            removed += 1
        except OSError:
            pass
    return removed
