"""Launch profiles: how an engine binary is started on N processes.

A profile turns the program's own command line (`liggghts -in in.deck ...`) into the command
that starts it: as it is (serial), under `mpirun -np N` with its flags, or under a scheduler's
launcher such as `srun -n N`. The runner asks a profile for the command instead of pasting
strings, so another launcher is one more profile, not an edit of the runner.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from typing import Protocol

from contactnet.errors import SetupError

# OpenMPI refuses to start as root without this flag, and more ranks than cores without the
# other one (LIGGGHTS.md, "Install and launch")
ALLOW_ROOT_FLAG = "--allow-run-as-root"
OVERSUBSCRIBE_FLAG = "--oversubscribe"


class LaunchProfile(Protocol):
    """Anything that can start a program on `np` processes."""

    name: str

    def command(self, program: list[str], np: int) -> list[str]:
        """The full command line that runs `program` on `np` processes."""
        ...

    def check(self, np: int) -> None:
        """Raise SetupError when the launcher cannot start `np` processes here (missing launcher)."""
        ...


def _find(executable: str, np: int, hint: str) -> str:
    found = shutil.which(executable)
    if found is None:
        raise SetupError(f"--np {np} needs {executable}, which was not found", f"PATH={os.environ.get('PATH', '')}",
                         hint)
    return found


@dataclass(frozen=True)
class Serial:
    """The program as it is, in one process."""

    name: str = "serial"

    def command(self, program: list[str], np: int) -> list[str]:
        if np > 1:
            raise SetupError(f"the serial launch profile runs one process, not {np}", "--np",
                             "use --np 1, or an mpirun or srun profile")
        return list(program)

    def check(self, np: int) -> None:
        if np > 1:
            self.command([], np)


@dataclass(frozen=True)
class Mpirun:
    """`mpirun -np N [flags] program`. As root OpenMPI needs --allow-run-as-root, and more ranks
    than cores need --oversubscribe: each is added when needed unless set to False (True
    forces it). `flags` are passed on as they are (e.g. ("--bind-to", "core"))."""

    executable: str = "mpirun"
    flags: tuple[str, ...] = ()
    allow_run_as_root: bool | None = None
    oversubscribe: bool | None = None
    name: str = "mpirun"

    def _launcher(self, np: int) -> str:
        return _find(self.executable, np, "install OpenMPI (apt-get install -y openmpi-bin) or run with --np 1")

    def command(self, program: list[str], np: int) -> list[str]:
        cmd = [self._launcher(np), "-np", str(np)]
        root = self.allow_run_as_root
        if root is None:
            root = hasattr(os, "geteuid") and os.geteuid() == 0
        over = self.oversubscribe
        if over is None:
            over = np > (os.cpu_count() or 1)
        cmd += list(self.flags) + ([ALLOW_ROOT_FLAG] if root else []) + ([OVERSUBSCRIBE_FLAG] if over else [])
        return cmd + list(program)

    def check(self, np: int) -> None:
        self._launcher(np)


@dataclass(frozen=True)
class Srun:
    """`srun -n N [flags] program`: a Slurm allocation's launcher."""

    executable: str = "srun"
    flags: tuple[str, ...] = field(default=())
    name: str = "srun"

    def command(self, program: list[str], np: int) -> list[str]:
        launcher = _find(self.executable, np, "run inside a Slurm allocation, or use the mpirun profile")
        return [launcher, "-n", str(np), *self.flags, *program]

    def check(self, np: int) -> None:
        _find(self.executable, np, "run inside a Slurm allocation, or use the mpirun profile")


# the profiles `contactnet run --launcher NAME` offers
LAUNCHERS: dict[str, type] = {"mpirun": Mpirun, "srun": Srun}


def default_profile(np: int) -> LaunchProfile:
    """Serial for one process, mpirun for more: what `contactnet run --np N` has always done."""
    return Serial() if np <= 1 else Mpirun()


def line_buffered(program: list[str]) -> list[str]:
    """`stdbuf -oL -eL program` when coreutils' stdbuf is installed, else the program as it is.

    LIGGGHTS writes to a pipe through C stdio, which buffers whole blocks: an ERROR followed by
    MPI_Abort or exit died in the buffer ("Too many atom sorting bins", an undefined variable,
    checked with LIGGGHTS 3.8.0). Line buffering makes every line reach the runner as it is written.
    """
    stdbuf = shutil.which("stdbuf")
    return [stdbuf, "-oL", "-eL", *program] if stdbuf else list(program)
