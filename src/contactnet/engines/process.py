"""An engine binary as a child process: started in a process group of its own, its output
streamed line by line, and the whole tree stopped when the run ends early.

A LIGGGHTS under mpirun is a tree, and OpenMPI puts each rank into a process group of its own
(seen with OpenMPI 4 here: mpirun's group holds mpirun only). Stopping the run therefore kills
the child's group and every descendant found under it in /proc, with SIGKILL: LIGGGHTS answers
SIGTERM by running on to "the next occasion" and writing a restart file, which an interrupted
run has no use for.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Callable

from contactnet.engines.interrupt import check_interrupt
from contactnet.errors import SetupError


def _parent_of(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # the command name (field 2) may hold spaces and parentheses: fields after the last ')'
    return int(stat[stat.rindex(")") + 2:].split()[1])


def descendants(pid: int) -> list[int]:
    """Every live process below pid (children, their children, ...), read from /proc."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            parent = _parent_of(int(entry))
            if parent is not None:
                children.setdefault(parent, []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _kill(pid: int, group: bool = False) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        (os.killpg if group else os.kill)(pid, signal.SIGKILL)


def stop_tree(proc: subprocess.Popen) -> None:
    """Kill the child, its process group and all its descendants (SIGKILL), and reap it."""
    tree = descendants(proc.pid) if proc.poll() is None else []
    _kill(proc.pid, group=True)
    for pid in tree:
        _kill(pid)
    proc.wait()


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child before exec: receive SIGTERM when contactnet dies, even by SIGKILL, which
    leaves it no chance to stop the tree itself (mpirun then stops its ranks; the setting
    survives exec, not fork, so it reaches the launcher, not its ranks)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def run_streaming(cmd: list[str], cwd: Path, on_line: Callable[[str], None], label: str) -> int:
    """Run cmd in cwd in a new session and process group, pass each line of its output (stdout
    and stderr merged) to on_line, and return its exit status (negative: killed by that signal).

    A command that cannot be started is a SetupError. Whatever ends the streaming early (an
    exception of on_line, Ctrl-C, a signal turned into Interrupted) stops the whole tree
    before it propagates.
    """
    try:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, text=True, errors="replace", start_new_session=True,
                                preexec_fn=_die_with_parent if sys.platform == "linux" else None)
    except OSError as exc:
        raise SetupError(f"cannot start {label}: {exc.strerror or exc}", str(exc.filename or cmd[0]),
                         f"check that {cmd[0]} is an executable program (chmod +x), or reinstall it") from None
    assert proc.stdout is not None
    try:
        for line in proc.stdout:
            on_line(line)
            # a signal whose Interrupted was swallowed in a finaliser is raised here, at the next
            # line, rather than lost while the engine runs to its end
            check_interrupt()
        return proc.wait()
    except BaseException:
        stop_tree(proc)
        raise
    finally:
        with contextlib.suppress(OSError):
            proc.stdout.close()
