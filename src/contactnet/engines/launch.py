"""Launch profiles: how an engine binary is started on N processes.

A profile turns the program's own command line (`liggghts -in in.deck ...`) into the command
that starts it: as it is (serial), under `mpirun -np N` with its flags, or under a scheduler's
launcher such as `srun -n N`. The runner asks a profile for the command instead of pasting
strings, so another launcher is one more profile, not an edit of the runner.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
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
    hostfile: Path | None = None
    name: str = "mpirun"

    def _launcher(self, np: int) -> str:
        return _find(self.executable, np, "install OpenMPI (apt-get install -y openmpi-bin) or run with --np 1")

    def _check_hostfile(self) -> None:
        """A hostfile that cannot be read would make mpirun fail with a message about hosts."""
        if self.hostfile is None:
            return
        path = Path(self.hostfile)
        if not path.is_file() or not os.access(path, os.R_OK):
            why = "does not exist" if not path.exists() else "is not a readable file"
            raise SetupError(f"the MPI hostfile {path} {why}", f"--hostfile {path}",
                             "give a readable file with one host a line (OpenMPI: 'node01 slots=4'), "
                             "or drop --hostfile to run on this machine")

    def command(self, program: list[str], np: int) -> list[str]:
        self._check_hostfile()
        cmd = [self._launcher(np), "-np", str(np)]
        if self.hostfile is not None:
            cmd += ["--hostfile", str(Path(self.hostfile).resolve())]
        root = self.allow_run_as_root
        if root is None:
            root = hasattr(os, "geteuid") and os.geteuid() == 0
        over = self.oversubscribe
        if over is None:
            over = np > (os.cpu_count() or 1)
        cmd += list(self.flags) + ([ALLOW_ROOT_FLAG] if root else []) + ([OVERSUBSCRIBE_FLAG] if over else [])
        return cmd + list(program)

    def check(self, np: int) -> None:
        self._check_hostfile()
        self._launcher(np)


@dataclass(frozen=True)
class Srun:
    """`srun -n N [flags] program`: a Slurm allocation's launcher. srun takes the nodes and
    CPUs from the allocation it runs in (the SLURM_* variables of the job), so N must fit in it:
    check() refuses more ranks than the allocation's tasks before anything starts."""

    executable: str = "srun"
    flags: tuple[str, ...] = field(default=())
    name: str = "srun"

    def command(self, program: list[str], np: int) -> list[str]:
        launcher = _find(self.executable, np, "run inside a Slurm allocation, or use the mpirun profile")
        return [launcher, "-n", str(np), *self.flags, *program]

    def check(self, np: int) -> None:
        _find(self.executable, np, "run inside a Slurm allocation, or use the mpirun profile")
        allocated = slurm_allocation_tasks()
        if allocated is not None and np > allocated:
            raise SetupError(f"--np {np} asks for more ranks than this Slurm allocation's {allocated} task(s)",
                             f"SLURM_JOB_ID={os.environ.get('SLURM_JOB_ID')}, SLURM_NTASKS={allocated}",
                             f"submit with --ntasks {np} (contactnet's Slurm executor asks for --np tasks), "
                             f"or give --np {allocated}")


def slurm_allocation_tasks() -> int | None:
    """The number of tasks of the Slurm allocation this process runs in (SLURM_NTASKS, else
    SLURM_NPROCS), None outside one."""
    if "SLURM_JOB_ID" not in os.environ:
        return None
    for name in ("SLURM_NTASKS", "SLURM_NPROCS"):
        value = os.environ.get(name, "")
        if value.isdigit():
            return int(value)
    return 1


# the profiles `contactnet run --launcher NAME` offers
LAUNCHERS: dict[str, type] = {"mpirun": Mpirun, "srun": Srun}


def default_profile(np: int) -> LaunchProfile:
    """Serial for one process, mpirun for more: what `contactnet run --np N` has always done.

    Inside a Slurm allocation (a task of the Slurm executor, which asks for --ntasks N) mpirun
    takes its slots and hosts from the allocation (OpenMPI reads SLURM_*) and starts its daemons
    with srun, which needs no PMI in Slurm. srun itself starts the ranks only with an MPI built
    with Slurm's PMI; Debian's OpenMPI is not (MPI_Init fails), so srun stays a choice
    (--launcher srun), not the default."""
    return Serial() if np <= 1 else Mpirun()


def line_buffered(program: list[str]) -> list[str]:
    """`stdbuf -oL -eL program` when coreutils' stdbuf is installed, else the program as it is.

    LIGGGHTS writes to a pipe through C stdio, which buffers whole blocks: an ERROR followed by
    MPI_Abort or exit died in the buffer ("Too many atom sorting bins", an undefined variable,
    checked with LIGGGHTS 3.8.0). Line buffering makes every line reach the runner as it is written.
    """
    stdbuf = shutil.which("stdbuf")
    return [stdbuf, "-oL", "-eL", *program] if stdbuf else list(program)
