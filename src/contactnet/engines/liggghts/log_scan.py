"""Reading LIGGGHTS's output line by line: its version, the deck command being run, every
ERROR, lost atoms, the CONTACTNET_* markers of settle.j2, and mpirun's report of a rank killed
by a signal."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from contactnet.engines.liggghts.binary import VERSION_LINE

_LOOP = re.compile(r"^Loop time of (\S+) on")
_ERROR = re.compile(r"^ERROR(?: on proc (\d+))?: (.*?)(?: \(\S+:\d+\))?\s*$")
# thermo_modify lost warn (output.j2): "WARNING: Lost atoms: original 300 current 291 (../thermo.cpp:...)"
_LOST = re.compile(r"^WARNING: Lost atoms: original (\d+) current (\d+)")
# mpirun: "mpirun noticed that process rank 0 with PID 0 on node vm exited on signal 9 (Killed)."
_RANK_SIGNAL = re.compile(r"exited on signal (\d+)")
# written by settle.j2: CONTACTNET_<KIND> step S atoms N inserted I vmax V ke_per_particle K
_MARKER = re.compile(r"^CONTACTNET_(PROGRESS|SETTLED|TIME_LIMIT) step (\d+) atoms (\d+) inserted (\S+) "
                     r"vmax (\S+) ke_per_particle (\S+)")
# written by settle.j2 when the physical speed bound or the energy budget (physics.runaway) is passed
# or particles are lost: the deck stops the run there
_RUNAWAY = re.compile(r"^CONTACTNET_RUNAWAY step (\d+) atoms (\d+) inserted (\S+) vmax (\S+) fastest (\S+) bound (\S+)"
                      r" energy (\S+) energy_limit (\S+)")
# the thermo header of output.j2 (thermo_style custom step atoms ...), then rows of numbers
_THERMO_HEADER = re.compile(r"^Step\s+Atoms\b")
# LIGGGHTS's error when a run goes on with no atom left (properties.cpp: the largest type of no atoms is 0)
NO_ATOMS_LEFT_ERROR = "Atom types must start from 1"
MAX_WARNINGS = 20


def deck_line_numbers(text: str) -> dict[str, int]:
    """Map each command of a deck (continuation lines joined, as LIGGGHTS echoes them) to the
    line it starts on; a command that occurs twice keeps its first line."""
    out: dict[str, int] = {}
    pending, start = "", 0
    for number, raw in enumerate(text.splitlines(), start=1):
        if not pending:
            start = number
        line = raw.rstrip()
        if line.endswith("&"):
            pending += line[:-1]
            continue
        command = (pending + line).strip()
        pending = ""
        if command and not command.startswith("#"):
            out.setdefault(command, start)
    return out


@dataclass
class LogScan:
    """What the runner learns from LIGGGHTS's output, line by line."""

    commands: dict[str, int]
    version: str = "unknown"
    loop_time: float = 0.0
    last_command: tuple[int, str] | None = None
    errors: list[str] = field(default_factory=list)      # every distinct ERROR message, in order
    error_command: tuple[int, str] | None = None          # the deck command running at the first one
    error_in_order: bool = False          # error_command was read beside rank 0's echo, not another rank's
    outcome: str | None = None            # "settled" | "time_limit" once the loop has ended
    step: int = 0
    atoms: int = 0
    inserted: int = 0
    max_speed: float | None = None
    ke_per_particle: float | None = None
    lost: tuple[int, int] | None = None   # (atoms before, atoms after) of the last "Lost atoms" warning
    rank_signal: int | None = None        # the signal that killed an MPI rank, as mpirun reports it
    most_atoms: int = 0                   # the largest atom count a thermo row or marker showed
    in_thermo: bool = False
    done: bool = False
    warnings: list[str] = field(default_factory=list)
    runaway: tuple[str, ...] | None = None   # the fields of the CONTACTNET_RUNAWAY marker

    @property
    def error(self) -> str | None:
        """The first ERROR message, or None."""
        return self.errors[0] if self.errors else None

    def feed(self, line: str) -> bool:
        """Take one output line; True when it moved the progress (a marker line)."""
        text = line.strip()
        if text in self.commands:
            self.last_command = (self.commands[text], text)
            return False
        if self.in_thermo and self._thermo_row(text):
            return False
        if m := _MARKER.match(text):
            kind, step, atoms, inserted, vmax, ke = m.groups()
            self.step, self.atoms, self.inserted = int(step), int(atoms), int(float(inserted))
            self.most_atoms = max(self.most_atoms, self.atoms)
            self.max_speed, self.ke_per_particle = float(vmax), float(ke)
            if kind != "PROGRESS":
                self.outcome = "settled" if kind == "SETTLED" else "time_limit"
            return True
        if m := _RUNAWAY.match(text):
            self.runaway = m.groups()
        elif text == "CONTACTNET_DONE":
            self.done = True
        elif m := _LOOP.match(text):
            self.loop_time += float(m.group(1))
        elif m := _ERROR.match(text):
            self._error(m.group(2), m.group(1) in (None, "0"))
        elif m := _LOST.match(text):
            self.lost = (int(m.group(1)), int(m.group(2)))
            self._warning(text)
        elif text.startswith("WARNING"):
            self._warning(text)
        elif _THERMO_HEADER.match(text):
            self.in_thermo = True
        elif m := _RANK_SIGNAL.search(text):
            self.rank_signal = int(m.group(1))
        elif self.version == "unknown" and (m := VERSION_LINE.match(text)):
            self.version = m.group(1)
        return False

    def _thermo_row(self, text: str) -> bool:
        """Take a thermo row (step atoms ...); False, ending the table, for any other line."""
        fields = text.split()
        try:
            atoms = int(float(fields[1]))
            int(fields[0])
        except (IndexError, ValueError):
            self.in_thermo = False
            return False
        self.most_atoms = max(self.most_atoms, atoms)
        return True

    def _error(self, message: str, in_order: bool) -> None:
        # Rank 0 echoes the deck, so its ERROR follows the echo of the failing command; another
        # rank's ERROR comes through mpirun on a stream of its own and may overtake that echo.
        if not self.errors or (in_order and not self.error_in_order):
            self.error_command, self.error_in_order = self.last_command, in_order
        if message not in self.errors:
            self.errors.append(message)

    def _warning(self, text: str) -> None:
        if len(self.warnings) < MAX_WARNINGS and text not in self.warnings:
            self.warnings.append(text)

    def particles_lost(self, requested: int = 0) -> tuple[int, int] | None:
        """(particles that were in, particles left) when the run lost any: from the last
        progress marker, from LIGGGHTS's "Lost atoms" warning when the loss came between
        markers, or from the error LIGGGHTS stops with once no atom is left, which comes
        before any marker or warning could tell (then all were lost, `requested` if no count
        was seen)."""
        if self.error is not None and self.error.startswith(NO_ATOMS_LEFT_ERROR):
            return max(self.most_atoms, self.inserted) or requested, 0
        if self.inserted and self.atoms < self.inserted:
            return self.inserted, self.atoms
        if self.lost is not None and self.lost[1] < self.lost[0]:
            return self.lost
        return None
