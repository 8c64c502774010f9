"""The results of integrated collisions kept on disk, so that a command repeating a case does not
import scipy.integrate (0.5-1.5 s of start-up on shared cores) to integrate them again.

A collision is a pure function of a few floats (every field of the law, the impact speed, the flags
and tolerance); the cache keeps the integrator's own numbers, keyed by those inputs exactly
(float.hex) and by what produced them: the source of collision.py and contact_law.py and the
versions of scipy and numpy (their version.py files, read without importing them). A changed
integrator, law or library therefore misses the cache instead of reusing old numbers, and a
hit gives the very floats a fresh integration gives (tests/test_collision_cache.py checks it).

One small JSON file per result, written atomically: concurrent runs (Slurm tasks of a study)
share the folder without locks. The folder is the `collisions` part of contactnet.user_cache
(~/.cache/contactnet/collisions; CONTACTNET_CACHE_DIR moves it, CONTACTNET_NO_CACHE=1 turns it
off: the test suite does, so every test integrates). A cache that cannot be read or written is
skipped: it only saves time, never changes a result.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
from pathlib import Path
from typing import Any

from contactnet.atomic import write_text_atomic
from contactnet.user_cache import CACHE_DIR_ENV, NO_CACHE_ENV, prune_oldest, user_cache_dir  # noqa: F401 (the names tests set)

_SOURCES = ("collision.py", "contact_law.py")


# entries kept (a few hundred bytes each; a case's check stores about ten): thousands of distinct
# cases before the oldest is integrated again, a few MB at most
KEEP_ENTRIES = 20_000
_pruned = False


def cache_dir() -> Path | None:
    """The folder of the cache, or None when CONTACTNET_NO_CACHE turns it off."""
    return user_cache_dir("collisions")


def _library_version_text(package: str) -> bytes:
    """The bytes of a package's version.py (version and build revision), found without importing it."""
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        return b"missing"
    try:
        return (Path(spec.origin).parent / "version.py").read_bytes()
    except OSError:
        return b"unknown"


@functools.cache
def _producer() -> str:
    """A digest of what determines an integrated collision's floats: our sources and the libraries."""
    digest = hashlib.sha256()
    here = Path(__file__).parent
    for name in _SOURCES:
        digest.update((here / name).read_bytes())
    for package in ("scipy", "numpy"):
        digest.update(_library_version_text(package))
    return digest.hexdigest()


def _key_text(kind: str, inputs: tuple) -> str:
    exact = [x.hex() if isinstance(x, float) else repr(x) for x in inputs]
    return json.dumps([kind, _producer(), exact])


def _path(folder: Path, key: str) -> Path:
    return folder / f"{hashlib.sha256(key.encode()).hexdigest()}.json"


def lookup(kind: str, inputs: tuple) -> list[float] | None:
    """The floats stored for a computation `kind` of `inputs`, or None (a miss, or no cache)."""
    folder = cache_dir()
    if folder is None:
        return None
    key = _key_text(kind, inputs)
    try:
        stored = json.loads(_path(folder, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(stored, dict) or stored.get("key") != key:
        return None
    return [float.fromhex(x) for x in stored["values"]]


def store(kind: str, inputs: tuple, values: list[float]) -> None:
    """Keep the floats of a computation (exactly: float.hex); a failure to write is ignored."""
    folder = cache_dir()
    if folder is None:
        return
    key = _key_text(kind, inputs)
    record: dict[str, Any] = {"key": key, "values": [float(v).hex() for v in values]}
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(_path(folder, key), json.dumps(record) + "\n")
    except OSError:
        return  # a read-only or full home: the next command integrates again, with the same result
    global _pruned
    if not _pruned:         # once per process: a listing of the folder costs milliseconds
        _pruned = True
        prune_oldest(folder, KEEP_ENTRIES)
