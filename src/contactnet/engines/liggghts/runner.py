"""The LIGGGHTS engine: write the deck, launch the binary through a launch profile (serial,
mpirun, srun), stream its output to log.liggghts while following the progress, and read the
outcome from what it printed.

Like ASE's FileIOCalculator: write input, execute, read results (engines.base.Engine); the
run's record and folder are handled by the shared life cycle (engines.lifecycle). A failure of
the binary becomes a RunError that carries every ERROR LIGGGHTS printed, the deck line that
caused the first and the log path; a binary that cannot start, or a run killed from outside,
is a SetupError.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from contactnet.case import Case
from contactnet.engines.base import Engine, KilledError, Outcome, RunContext
from contactnet.engines.faults import setup_error
from contactnet.engines.interrupt import signal_name
from contactnet.engines.launch import LaunchProfile, default_profile, line_buffered
from contactnet.engines.lifecycle import execute_run
from contactnet.engines.liggghts.binary import (BINARY_ENV, INSTALL_HINT, find_liggghts, liggghts_version,
                                                require_liggghts)
from contactnet.engines.liggghts.deck import RenderedDeck, render_deck
from contactnet.engines.liggghts.deck_hash import deck_content_hash
from contactnet.engines.liggghts.log_scan import LogScan, deck_line_numbers
from contactnet.engines.liggghts.meshes import deck_meshes
from contactnet.engines.process import run_streaming
from contactnet.engines.progress import RunProgress, estimated_steps
from contactnet.engines.run_folder import PAIR_KEYWORDS, POST_DIR, WALLS_PATTERN, RunRecord, wall_contacts_dumped
from contactnet.errors import ContactnetError, RunError, SetupError, locate
from contactnet.physics.parameters import CaseParameters
from contactnet.physics.runaway import RUNAWAY_FIX

__all__ = ["BINARY_ENV", "INSTALL_HINT", "LOG_NAME", "LiggghtsEngine", "find_liggghts", "liggghts_command",
           "liggghts_version", "require_liggghts", "run"]

LOG_NAME = "log.liggghts"
# signals that mean "stopped from outside" (kill, the OOM killer, a scheduler), not a crash of the case
OUTSIDE_SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT)
# LIGGGHTS ERRORs about files, not about the case: a full disk or an unwritable folder
_FILE_ERRORS = ("Cannot open", "Could not open", "No space left")
# exit statuses of a launcher that could not start its program (stdbuf, srun: 126 and 127)
_NOT_STARTED = (126, 127)


def program(binary: str, deck: str = "in.deck") -> list[str]:
    """LIGGGHTS's own command line: everything it prints (commands echoed, thermo, errors) goes
    to stdout, line-buffered, which the runner copies to log.liggghts; under mpirun the same
    stream arrives."""
    return line_buffered([binary, "-in", deck, "-echo", "screen", "-log", "none"])


def liggghts_command(binary: str, np: int = 1, deck: str = "in.deck",
                     profile: LaunchProfile | None = None) -> list[str]:
    """The command line that runs `deck` on np processes with a launch profile (default: serial
    for one process, mpirun for more)."""
    return (profile or default_profile(np)).command(program(binary, deck), np)


@dataclass
class DeckRun:
    """A LIGGGHTS run between its steps: the deck written, and what its output has told so far."""

    rendered: RenderedDeck
    scan: LogScan


def deck_record_fields(case, params, rendered: RenderedDeck) -> dict:
    """What run.json's extra says about a rendered deck, for the analysis of its run (by
    `contactnet run`, or by hand after `contactnet generate`): the deck, the files written with
    it and, where the deck dumps wall contacts, their files, keywords and mesh sizes."""
    fields = {"deck": rendered.path.name, "files": [p.name for p in rendered.files]}
    if wall_contacts_dumped(case):
        fields.update(walls_pattern=WALLS_PATTERN, wall_keywords=list(PAIR_KEYWORDS),
                      wall_mesh_triangles=[int(m.mesh.triangles.shape[0]) for m in deck_meshes(case, params.geometry)])
    return fields


class LiggghtsEngine(Engine):
    """LIGGGHTS as an Engine: check the binary and launcher, render the deck, run it, read its output."""

    name = "liggghts"
    log_name = LOG_NAME

    def __init__(self, profile: LaunchProfile | None = None):
        self.profile = profile

    def _profile(self, np: int) -> LaunchProfile:
        return self.profile or default_profile(np)

    def check(self, case: Case, params: CaseParameters, np: int) -> None:
        require_liggghts()
        self._profile(np).check(np)

    def describe(self, run: RunContext) -> None:
        binary = require_liggghts()
        run.record.command = liggghts_command(binary, run.np, profile=self._profile(run.np))
        run.record.extra.update(np=run.np, launch=self._profile(run.np).name,
                                initial=str(run.initial) if run.initial is not None else None)

    def write_input(self, run: RunContext) -> None:
        rendered = render_deck(run.case, run.params, run.folder, initial=run.initial)
        run.work = DeckRun(rendered, LogScan(deck_line_numbers(rendered.text)))
        run.input_hash = deck_content_hash(rendered.files, run.folder)
        run.record.particles_requested = rendered.particles
        run.record.extra.update(deck_record_fields(run.case, run.params, rendered))

    def execute(self, run: RunContext) -> None:
        rendered, scan = run.work.rendered, run.work.scan
        log_path = run.folder / LOG_NAME
        bar = RunProgress(estimated_steps(run.case, run.params), rendered.particles, f"liggghts {run.case.name}",
                          enabled=run.progress)
        try:
            # line-buffered: the log can be followed (tail -f) while LIGGGHTS runs
            with open(log_path, "w", encoding="utf-8", buffering=1) as log:
                run.record.exit_code = run_streaming(run.record.command, run.folder,
                                                     lambda line: _take_line(line, log, scan, bar),
                                                     f"LIGGGHTS ({run.record.command[0]})")
        except OSError as exc:
            raise setup_error(exc, f"write {LOG_NAME}", log_path) from None
        finally:
            bar.close()

    def read_results(self, run: RunContext) -> Outcome:
        scan: LogScan = run.work.scan
        _record_scan(run.record, scan, run.params)
        refuse_full_disk(run.folder)
        problem = outcome_problem(run.case, scan, run.record.exit_code, run.record.particles_requested or 0,
                                  run.work.rendered.path, run.folder / LOG_NAME, run.folder)
        if problem is not None:
            raise problem
        if scan.outcome == "time_limit":
            num = run.case.numerics
            return Outcome("time_limit", f"not settled after {num.max_time:g} s of simulated time: the fastest "
                           f"particle still moves at {scan.max_speed:.3g} m/s (criterion {num.settle_max_speed:g} m/s)")
        return Outcome("settled", f"settled after {run.record.simulated_time:.4g} s of simulated time")


def _take_line(line: str, log: TextIO, scan: LogScan, bar: RunProgress) -> None:
    log.write(line)
    if scan.feed(line):
        bar.update(scan.step, scan.inserted)


def _record_scan(record: RunRecord, scan: LogScan, params: CaseParameters) -> None:
    """The facts of LIGGGHTS's output into the record: version, loop time, steps, particles, speeds."""
    record.engine_version = scan.version
    record.engine_time = scan.loop_time
    record.steps = scan.step
    record.simulated_time = scan.step * params.timestep
    # a run that lost every particle dies before its next marker: the thermo rows saw them
    record.particles_inserted = max(scan.inserted, scan.most_atoms)
    record.particles_final = scan.atoms
    record.max_speed = scan.max_speed
    if scan.ke_per_particle is not None:
        record.kinetic_energy = scan.ke_per_particle * scan.atoms
        record.extra["kinetic_energy_per_particle"] = scan.ke_per_particle
    record.extra["warnings"] = scan.warnings
    if len(scan.errors) > 1:
        record.extra["errors"] = scan.errors


def refuse_full_disk(folder: Path) -> None:
    """A SetupError when the run folder's disk has no block left for this user: LIGGGHTS does
    not check its writes, so a disk that filled up during the run leaves truncated dumps that
    look finished. (Root may write into the blocks reserved for it; others may not.)"""
    try:
        fs = os.statvfs(folder)
    except OSError:
        return
    free = fs.f_bfree if os.geteuid() == 0 else fs.f_bavail
    if free == 0:
        raise SetupError("the disk filled up during the run: LIGGGHTS's dumps may be truncated", str(folder),
                         f"free space on the disk that holds {folder} (or choose an -o folder on another disk), "
                         "then run again with --force")


def _killed(scan: LogScan, exit_code: int | None, log: Path) -> KilledError | None:
    """LIGGGHTS (or one of its MPI ranks) killed by a signal from outside, or None."""
    signum = -exit_code if exit_code is not None and exit_code < 0 else scan.rank_signal
    if signum is None or signum not in OUTSIDE_SIGNALS:
        return None
    return KilledError(f"LIGGGHTS was killed by {signal_name(signum)} (signal {signum}) at step {scan.step}",
                       f"log: {log}", "nothing is wrong with the case: run it again (with --force); if the OOM killer "
                       "ended it, lower the particle count or the number of processes")


def _crashed(scan: LogScan, exit_code: int | None, log: Path) -> RunError | None:
    """LIGGGHTS ended by a signal of its own (a crash), or None."""
    signum = -exit_code if exit_code is not None and exit_code < 0 else scan.rank_signal
    if signum is None:
        return None
    return RunError(f"LIGGGHTS crashed with {signal_name(signum)} (signal {signum}) at step {scan.step}",
                    f"log: {log}", "coincident or deeply overlapping spheres crash LIGGGHTS: check an --initial "
                    "set; otherwise lower numerics.timestep_rayleigh_fraction")


def _lost(scan: LogScan, log: Path, requested: int, detail: str | None = None) -> RunError | None:
    lost = scan.particles_lost(requested)
    if lost is None:
        return None
    before, after = lost
    return RunError(f"{before - after} of {before} particles left the simulation box and were lost "
                    f"(final count {after})", f"log: {log}",
                    "particles escape when the time step is too large (lower numerics.timestep_rayleigh_fraction) "
                    "or bounce over the open top (raise container.height_in_diameters)", detail)


def _liggghts_error(scan: LogScan, deck: Path, log: Path) -> ContactnetError:
    where = locate(deck, scan.error_command[0]) if scan.error_command else str(deck)
    lines = [f"  deck:  {scan.error_command[1]}"] if scan.error_command else []
    lines += [f"  also:  ERROR: {e}" for e in scan.errors[1:]]
    kind = SetupError if any(scan.error.startswith(p) for p in _FILE_ERRORS) else RunError
    fix = ("check the disk space and the permissions of the run folder" if kind is SetupError
           else "correct the case (or the deck command shown) and run again")
    return kind(f"LIGGGHTS stopped with an error: {scan.error}", f"{where}; log: {log}", fix, "\n".join(lines) or None)


def _not_finished(scan: LogScan, log: Path, exit_code: int | None) -> ContactnetError:
    if exit_code in _NOT_STARTED and scan.version == "unknown":
        return SetupError(f"the LIGGGHTS binary could not be started (exit status {exit_code})", f"log: {log}",
                          f"read the log; check that the binary is an executable LIGGGHTS ({INSTALL_HINT})")
    return RunError(f"LIGGGHTS ended (exit status {exit_code}) before the settled state was written",
                    f"log: {log}", "read the end of the log; the run may have been killed or run out of memory")


def _runaway(scan: LogScan, log: Path) -> RunError:
    """The deck stopped itself on physics.runaway's bounds: say which one was passed."""
    step, atoms, inserted, vmax, fastest, bound, energy, limit = scan.runaway
    lost = int(float(inserted)) - int(atoms)
    if lost > 0:
        what = (f"{lost} of {int(float(inserted))} particles left the simulation box and were lost "
                f"(final count {atoms})")
    elif float(vmax) > float(bound):
        what = f"particle id {int(float(fastest))} moves at {float(vmax):.3g} m/s, above the physical bound {bound} m/s"
    else:
        what = (f"the mechanical energy grew to {float(energy):.4g} J with no source (the particles can have "
                f"brought at most {float(limit):.4g} J)")
    return RunError(f"{what}: the run was stopped at step {step}", f"log: {log}", RUNAWAY_FIX)


def outcome_problem(case: Case, scan: LogScan, exit_code: int | None, requested: int,
                    deck: Path, log: Path, out_dir: Path) -> ContactnetError | None:
    """The reason a finished LIGGGHTS run is not a usable packing, or None. A loss of particles
    comes before the ERROR it causes: when every particle has left the box LIGGGHTS stops with
    "Atom types must start from 1", which is not what went wrong."""
    if scan.runaway is not None:
        return _runaway(scan, log)
    if exit_code != 0 or scan.error is not None or scan.outcome is None or not scan.done:
        killed = _killed(scan, exit_code, log)
        if killed is not None:
            return killed
        lost = _lost(scan, log, requested, f"  LIGGGHTS then stopped: {scan.error}" if scan.error else None)
        if lost is not None:
            return lost
        if scan.error is not None:
            return _liggghts_error(scan, deck, log)
        return _crashed(scan, exit_code, log) or _not_finished(scan, log, exit_code)
    if scan.inserted < requested:
        return RunError(
            f"LIGGGHTS inserted only {scan.inserted} of the {requested} particles requested "
            f"(by step {scan.step})", f"{locate(case.source or '<case>', key='filling')}; log: {log}",
            "the insertion region is too crowded: lower filling.rate, raise filling.initial_speed or "
            "enlarge the region (fill/drop height); or raise numerics.max_time if insertion was cut short",
            "\n".join(scan.warnings[:5]) or None)
    lost = _lost(scan, log, requested)
    if lost is not None:
        return lost
    for kind in ("atoms", "pairs"):
        if kind in case.output.dumps and not (out_dir / POST_DIR / f"{kind}_{scan.step}.dump").is_file():
            return SetupError(f"the final {kind} dump {POST_DIR}/{kind}_{scan.step}.dump was not written",
                              f"log: {log}", "check the disk space and the permissions of the run folder")
    return None


def run(case: Case, params: CaseParameters, out_dir: str | Path, *, np: int = 1,
        initial: str | Path | None = None, progress: bool = True, force: bool = False,
        profile: LaunchProfile | None = None) -> RunRecord:
    """Run a case in LIGGGHTS in out_dir through the shared life cycle and return its record.

    run.json is written at the start (status running) and at the end: settled, time_limit,
    failed or interrupted. A LIGGGHTS error, a short insertion or lost particles raise a RunError
    after run.json says failed; a time limit is returned for the caller to report.
    """
    return execute_run(LiggghtsEngine(profile), case, params, out_dir, np=np, initial=initial,
                       force=force, progress=progress)
