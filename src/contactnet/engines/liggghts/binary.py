"""Where the LIGGGHTS binary is, whether it can be started, and which version it is.

A missing or non-executable binary is a set-up failure (SetupError): nothing about the case
was learnt, so a study or reproduction retries it once the installation is fixed.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
from pathlib import Path

from contactnet.engines.process import stop_tree
from contactnet.errors import SetupError

BINARY_ENV = "CONTACTNET_LIGGGHTS"
INSTALL_HINT = "install it with `apt-get install -y liggghts` (Debian/Ubuntu), or set CONTACTNET_LIGGGHTS to the binary"
VERSION_LINE = re.compile(r"^LIGGGHTS \(Version (.+?),")
# `liggghts -h` prints its version and exits in well under a second (LIGGGHTS.md); a binary
# that takes longer than this is not answering and its version stays unknown
VERSION_PROBE_TIMEOUT = 10.0


def find_liggghts() -> str | None:
    """The LIGGGHTS binary: $CONTACTNET_LIGGGHTS (a path or a command name), else `liggghts` on PATH."""
    env = os.environ.get(BINARY_ENV)
    if env:
        return shutil.which(env)
    return shutil.which("liggghts")


def _where() -> str:
    env = os.environ.get(BINARY_ENV)
    return f"{BINARY_ENV}={env}" if env else f"PATH={os.environ.get('PATH', '')}"


def require_liggghts() -> str:
    """find_liggghts() or a SetupError saying how to install LIGGGHTS (or make it executable)."""
    binary = find_liggghts()
    if binary is not None:
        return binary
    env = os.environ.get(BINARY_ENV)
    if env and Path(env).is_file() and not os.access(env, os.X_OK):
        # shutil.which skips a file without the execute bit: say that, not "not found"
        raise SetupError(f"the LIGGGHTS binary {env} is not executable", f"{BINARY_ENV}={env}",
                         f"make it executable (chmod +x {env}) or point {BINARY_ENV} to the real binary")
    raise SetupError("the LIGGGHTS binary was not found", _where(), INSTALL_HINT)


@functools.lru_cache(maxsize=8)
def _probe_version(binary: str, mtime_ns: int) -> str | None:
    try:
        # -log none: without it LIGGGHTS writes log.liggghts into the user's current folder
        proc = subprocess.Popen([binary, "-log", "none", "-h"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                errors="replace", stdin=subprocess.DEVNULL, start_new_session=True)
    except OSError:
        return None
    try:
        out, _ = proc.communicate(timeout=VERSION_PROBE_TIMEOUT)
    except subprocess.TimeoutExpired:
        stop_tree(proc)          # the whole group: a child holding the pipe would block us
        return None
    for line in out.splitlines():
        if m := VERSION_LINE.match(line.strip()):
            return m.group(1)
    return None


def liggghts_version(binary: str | None = None) -> str | None:
    """The version LIGGGHTS prints in its banner ("LIGGGHTS-PUBLIC 3.8.0"), asked of the binary
    with `-h` once per binary file (cached on its path and modification time); None when there
    is no binary or it does not answer."""
    binary = binary or find_liggghts()
    if binary is None:
        return None
    try:
        mtime = os.stat(binary).st_mtime_ns
    except OSError:
        return None
    return _probe_version(binary, mtime)
