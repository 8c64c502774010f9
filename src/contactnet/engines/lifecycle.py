"""The life cycle of every run, whichever engine makes it.

    check ─> claim the folder (lock, refuse or clear) ─> run.json "running" ─> write input
          ─> execute (timed: wall_time) ─> read results ─> run.json settled | time_limit
and on every other exit path run.json says failed (a ContactnetError, an OSError, a bug) or
interrupted (Ctrl-C, SIGTERM, SIGHUP, the engine killed from outside), before the error goes
on. An OSError (full disk, read-only folder) leaves as a SetupError; Ctrl-C and the signals
leave as engines.interrupt.Interrupted naming the run folder.
"""

from __future__ import annotations

import signal
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from contactnet.case import Case
from contactnet.engines.base import Engine, KilledError, RunContext
from contactnet.engines.faults import setup_error
from contactnet.engines.fingerprint import RunFingerprint, run_fingerprint
from contactnet.engines.interrupt import Interrupted, signals_interrupt
from contactnet.engines.run_folder import RunRecord, claim_run_folder, write_final_record, write_record
from contactnet.errors import ContactnetError, SetupError
from contactnet.physics.parameters import CaseParameters

UNKNOWN_VERSION = "unknown"
# run.json extra key of a failed run: "run_error" (an outcome of the case) or "setup_error" (retry it)
FAILURE_KIND_KEY = "failure_kind"


def new_record(engine: Engine, case: Case, params: CaseParameters) -> RunRecord:
    """The part of a run's record every engine fills the same way."""
    return RunRecord(case_name=case.name, case_file=str(case.source) if case.source else None, case_text=case.text,
                     engine=engine.name, engine_version=UNKNOWN_VERSION, command=[], seed=case.seed,
                     parameters=params.to_dict(), extra={"log": engine.log_name})


def _fingerprint(run: RunContext, base: RunFingerprint) -> dict[str, Any]:
    version = run.record.engine_version
    return replace(base, engine_version=None if version == UNKNOWN_VERSION else version,
                   deck_hash=run.input_hash).to_json()


class _Timer:
    """wall_time of a run: the seconds its engine executed, also when it stopped early."""

    def __init__(self) -> None:
        self.started: float | None = None
        self.stopped: float | None = None

    def start(self) -> None:
        self.started = time.perf_counter()

    def stop(self) -> None:
        if self.started is not None and self.stopped is None:
            self.stopped = time.perf_counter()

    @property
    def seconds(self) -> float | None:
        if self.started is None:
            return None
        return (self.stopped if self.stopped is not None else time.perf_counter()) - self.started


def _finish(run: RunContext, base: RunFingerprint, timer: _Timer, status: str, message: str) -> ContactnetError | None:
    timer.stop()
    record = run.record
    record.status, record.message = status, message
    if timer.seconds is not None:
        record.wall_time = timer.seconds
    record.fingerprint = _fingerprint(run, base)
    return write_final_record(run.folder, record)


def execute_run(engine: Engine, case: Case, params: CaseParameters, out_dir: str | Path, *, np: int = 1,
                initial: Any = None, force: bool = False, progress: bool = True) -> RunRecord:
    """Run `case` with `engine` into out_dir through the whole life cycle and return the record
    (status settled or time_limit). Failures raise ContactnetError (SetupError, RunError) with
    run.json left failed or interrupted; Ctrl-C and SIGTERM/SIGHUP raise Interrupted."""
    engine.check(case, params, np)                   # before the folder is touched
    # the deck's hash is that of the deck the run writes (write_input), not rendered twice
    base = run_fingerprint(case, engine.name, np, initial=initial, engine_version=UNKNOWN_VERSION, with_deck=False)
    # the signals are handled here too, not only by the CLI: a run in a study's worker process
    # must stop its engine's tree on SIGTERM as well
    with claim_run_folder(out_dir, force) as folder, signals_interrupt():
        run = RunContext(case=case, params=params, folder=folder, record=new_record(engine, case, params),
                         np=np, initial=initial, progress=progress)
        return _run_phases(engine, run, base)


def _run_phases(engine: Engine, run: RunContext, base: RunFingerprint) -> RunRecord:
    """The engine's steps between run.json "running" and its final state, on every exit path."""
    folder, timer = run.folder, _Timer()
    try:
        engine.describe(run)
        run.record.fingerprint = _fingerprint(run, base)
        write_record(folder, run.record)
        engine.write_input(run)
        run.record.fingerprint = _fingerprint(run, base)
        write_record(folder, run.record)         # with the input files, their hash and the particles requested
        timer.start()
        try:
            engine.execute(run)
        finally:
            timer.stop()
        outcome = engine.read_results(run)
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        stopped = Interrupted(signum, where=str(folder))
        _finish(run, base, timer, "interrupted", f"{stopped.describe()} after {timer.seconds or 0:.1f} s")
        raise stopped from None
    except KilledError as exc:
        _finish(run, base, timer, "interrupted", exc.what)
        raise
    except ContactnetError as exc:
        # a study or reproduction keeps a run error as the case's answer and retries a set-up one
        run.record.extra[FAILURE_KIND_KEY] = "setup_error" if isinstance(exc, SetupError) else "run_error"
        _finish(run, base, timer, "failed", exc.what)
        raise
    except OSError as exc:
        error = setup_error(exc, "write the run's files", folder)
        run.record.extra[FAILURE_KIND_KEY] = "setup_error"
        _finish(run, base, timer, "failed", error.what)
        raise error from None
    except BaseException as exc:
        _finish(run, base, timer, "failed", f"{type(exc).__name__}: {exc}")
        raise
    problem = _finish(run, base, timer, outcome.status, outcome.message)
    if problem is not None:
        raise problem
    return run.record
