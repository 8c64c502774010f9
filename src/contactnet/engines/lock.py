"""One run at a time in a run folder: an fcntl lock on a lock file inside it.

Two runs into one folder would delete and overwrite each other's dumps. The first run holds an
exclusive lock on `.contactnet.lock` (with its pid written in it) for as long as it runs; a
second run finds the lock held and is refused with a SetupError naming the holder's pid. The
kernel drops the lock when the holder dies, however it dies, so a killed run never leaves a
folder locked for good.
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from contactnet.engines.faults import setup_error
from contactnet.errors import SetupError

LOCK_NAME = ".contactnet.lock"


class RunFolderLock:
    """The lock of one run folder; `acquire` takes it or raises SetupError, `release` gives it up."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def _holder(self) -> str:
        try:
            text = self.path.read_text(encoding="utf-8").strip()
        except OSError:
            text = ""
        return text or "unknown"

    def acquire(self) -> "RunFolderLock":
        """Take the lock, or raise SetupError when another process holds it (or the folder is
        not writable). A lock file that its holder removed while we waited is opened again."""
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise setup_error(exc, "lock the run folder") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                pid = self._holder()
                raise SetupError(f"the run folder {self.folder} is in use by another contactnet run (pid {pid})",
                                 str(self.path),
                                 f"wait for process {pid} to finish (or stop it), or choose another -o folder") from None
            # the holder unlinks the file when it is done: a lock on an unlinked file locks nothing
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError:
            pass        # a full disk: the lock holds all the same, only its pid is not on record
        self._fd = fd
        return self

    def held(self) -> bool:
        """Whether a live process holds the lock now (read-only: creates and removes nothing)."""
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return False            # no lock file: every holder keeps one while it runs
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            return exc.errno in (errno.EAGAIN, errno.EACCES)
        finally:
            os.close(fd)            # closing drops a lock we took
        return False

    def release(self) -> None:
        """Give the lock up and remove the lock file (removed before unlocking, so a waiter
        that opened it sees the change and opens the new one)."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass        # a folder made read-only during the run: the lock file stays, unlocked
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "RunFolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
