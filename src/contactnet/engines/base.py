"""The one protocol both engines implement, in the manner of ASE's FileIOCalculator:
check (before any file is touched), write the input, execute, read the results.

An engine only does its own work; the life cycle of a run (the folder, its lock, run.json
created "running" and finished on every exit path, the wall time, the error kinds) is shared,
in engines.lifecycle. An engine fills the facts it learns into `run.record` as it goes, so a
run that fails half-way still records its steps and particle counts.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from contactnet.case import Case
from contactnet.engines.run_folder import RunRecord
from contactnet.errors import ContactnetError, SetupError
from contactnet.physics.parameters import CaseParameters

# the engines a run can be made with, and what a user may ask for ("auto": LIGGGHTS when installed)
RUN_ENGINES = ("liggghts", "minidem")
ENGINES = ("auto", *RUN_ENGINES)


def check_engine_name(engine: str) -> None:
    """A ContactnetError for an engine name that is none of ENGINES."""
    if engine not in ENGINES:
        raise ContactnetError(f"unknown engine {engine!r}", "--engine", f"use one of {', '.join(ENGINES)}")


class KilledError(SetupError):
    """The engine was killed from outside (kill -9, the OOM killer, a scheduler's time-out):
    nothing was learnt about the case, so the run is recorded as interrupted and a study
    retries it, as for any set-up failure."""


@dataclass
class RunContext:
    """One run as the engine sees it: what to run, where, and the record it fills in."""

    case: Case
    params: CaseParameters
    folder: Path
    record: RunRecord
    np: int = 1
    initial: Any = None            # a dump path, or an AtomFrame (mini DEM)
    progress: bool = True
    work: Any = None               # the engine's own working values between its steps (its own dataclass)
    input_hash: str | None = None  # the hash of the input files the engine wrote (LIGGGHTS: its deck), for the fingerprint


@dataclass(frozen=True)
class Outcome:
    """How a run that ran to its end ended: 'settled' or 'time_limit', in words."""

    status: str
    message: str


class Engine(abc.ABC):
    """A DEM engine: the four steps of a run. Failures raise ContactnetError subclasses:
    SetupError when the run could not be made (binary, disk), RunError when the case failed."""

    name: ClassVar[str]        # "liggghts" or "minidem": the record's engine
    log_name: ClassVar[str]    # the log it writes into the run folder (recorded as extra["log"])

    @abc.abstractmethod
    def check(self, case: Case, params: CaseParameters, np: int) -> None:
        """Refuse what this engine cannot run (a missing binary, an unsupported effect) before
        the run folder is touched."""

    @abc.abstractmethod
    def describe(self, run: RunContext) -> None:
        """Fill the engine's part of the running record: command, version, requested particles, extra."""

    @abc.abstractmethod
    def write_input(self, run: RunContext) -> None:
        """Write the input files (deck and meshes, or the scene description) into run.folder."""

    @abc.abstractmethod
    def execute(self, run: RunContext) -> None:
        """Run the engine to its end, writing its log and dumps into run.folder."""

    @abc.abstractmethod
    def read_results(self, run: RunContext) -> Outcome:
        """Fill the outcome's facts into run.record and say how the run ended; raise RunError
        when the run did not give a usable packing."""
