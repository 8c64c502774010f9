"""Operating-system failures as set-up errors: a full disk, a read-only or unwritable folder,
a binary that cannot be started. None of them says anything about the case, so they are
SetupErrors (a study retries them) with the file, the cause in words and the fix."""

from __future__ import annotations

import errno
from pathlib import Path

from contactnet.errors import SetupError

_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_DENIED = (errno.EACCES, errno.EPERM, errno.EROFS)


def setup_error(exc: OSError, action: str, where: str | Path | None = None, then: str = "run again") -> SetupError:
    """The SetupError of an OSError met while trying to `action` (e.g. "write the deck"):
    what failed and why, the file (the error's own, else `where`), and what to do about it
    (ending with `then`: what to do once the disk or path is mended)."""
    path = exc.filename or where or "the file being written (the system did not say which)"
    reason = exc.strerror or str(exc)
    if exc.errno in _FULL:
        fix = f"free space on the disk that holds {path} (or choose an -o folder on another disk), then {then}"
        what = f"cannot {action}: the disk is full ({reason})"
    elif exc.errno in _DENIED:
        fix = f"make {Path(str(path)).parent if exc.filename else path} writable, or choose another -o folder, then {then}"
        what = f"cannot {action}: {reason}"
    else:
        fix = f"check the path and the file system, then {then}"
        what = f"cannot {action}: {reason}"
    return SetupError(what, str(path), fix)
