"""Run a case in LIGGGHTS: write the deck, launch the binary (serially or under mpirun), stream
its output to log.liggghts while following the progress, and record the outcome in run.json.

Like ASE's FileIOCalculator: write input, execute, read results; a failure of the binary
becomes one ContactnetError that carries LIGGGHTS's message, the deck line that caused it
and the log path.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from contactnet.case import Case
from contactnet.engines.liggghts.deck import render_deck
from contactnet.errors import ContactnetError, locate
from contactnet.physics.parameters import CaseParameters
from contactnet.engines.fingerprint import run_fingerprint
from contactnet.engines.progress import RunProgress, estimated_steps
from contactnet.engines.run_folder import POST_DIR, RunRecord, write_record

BINARY_ENV = "CONTACTNET_LIGGGHTS"
LOG_NAME = "log.liggghts"
INSTALL_HINT = "install it with `apt-get install -y liggghts` (Debian/Ubuntu), or set CONTACTNET_LIGGGHTS to the binary"

_VERSION = re.compile(r"^LIGGGHTS \(Version (.+?),")
_LOOP = re.compile(r"^Loop time of (\S+) on")
_ERROR = re.compile(r"^ERROR(?: on proc \d+)?: (.*?)(?: \(\S+:\d+\))?\s*$")
# written by settle.j2: CONTACTNET_<KIND> step S atoms N inserted I vmax V ke_per_particle K
_MARKER = re.compile(r"^CONTACTNET_(PROGRESS|SETTLED|TIME_LIMIT) step (\d+) atoms (\d+) inserted (\S+) "
                     r"vmax (\S+) ke_per_particle (\S+)")


def find_liggghts() -> str | None:
    """The LIGGGHTS binary: $CONTACTNET_LIGGGHTS (a path or a command name), else `liggghts` on PATH."""
    env = os.environ.get(BINARY_ENV)
    if env:
        return shutil.which(env)
    return shutil.which("liggghts")


def require_liggghts() -> str:
    """find_liggghts() or a ContactnetError saying how to install LIGGGHTS."""
    binary = find_liggghts()
    if binary is None:
        env = os.environ.get(BINARY_ENV)
        where = f"{BINARY_ENV}={env}" if env else f"PATH={os.environ.get('PATH', '')}"
        raise ContactnetError("the LIGGGHTS binary was not found", where, INSTALL_HINT)
    return binary


def liggghts_command(binary: str, np: int = 1, deck: str = "in.deck") -> list[str]:
    """The command line: everything LIGGGHTS prints (commands echoed, thermo, errors) goes to
    stdout, which the runner copies to log.liggghts; under mpirun the same stream arrives."""
    cmd = [binary, "-in", deck, "-echo", "screen", "-log", "none"]
    if np <= 1:
        return cmd
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise ContactnetError(f"--np {np} needs mpirun, which was not found", f"PATH={os.environ.get('PATH', '')}",
                              "install OpenMPI (apt-get install -y openmpi-bin) or run with --np 1")
    launcher = [mpirun, "-np", str(np)]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        launcher.append("--allow-run-as-root")
    if np > (os.cpu_count() or 1):
        launcher.append("--oversubscribe")
    return launcher + cmd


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
    error: str | None = None
    error_command: tuple[int, str] | None = None
    outcome: str | None = None            # "settled" | "time_limit" once the loop has ended
    step: int = 0
    atoms: int = 0
    inserted: int = 0
    max_speed: float | None = None
    ke_per_particle: float | None = None
    done: bool = False
    warnings: list[str] = field(default_factory=list)

    def feed(self, line: str) -> bool:
        """Take one output line; True when it moved the progress (a marker line)."""
        text = line.strip()
        if text in self.commands:
            self.last_command = (self.commands[text], text)
            return False
        if m := _MARKER.match(text):
            kind, step, atoms, inserted, vmax, ke = m.groups()
            self.step, self.atoms, self.inserted = int(step), int(atoms), int(float(inserted))
            self.max_speed, self.ke_per_particle = float(vmax), float(ke)
            if kind != "PROGRESS":
                self.outcome = "settled" if kind == "SETTLED" else "time_limit"
            return True
        if text == "CONTACTNET_DONE":
            self.done = True
        elif m := _LOOP.match(text):
            self.loop_time += float(m.group(1))
        elif m := _ERROR.match(text):
            if self.error is None:
                self.error, self.error_command = m.group(1), self.last_command
        elif text.startswith("WARNING"):
            if len(self.warnings) < 20 and text not in self.warnings:
                self.warnings.append(text)
        elif self.version == "unknown" and (m := _VERSION.match(text)):
            self.version = m.group(1)
        return False


def _failure(scan: LogScan, deck: Path, log: Path, exit_code: int | None) -> ContactnetError:
    if scan.error is not None:
        where = locate(deck, scan.error_command[0]) if scan.error_command else str(deck)
        details = f"  deck:  {scan.error_command[1]}" if scan.error_command else None
        return ContactnetError(f"LIGGGHTS stopped with an error: {scan.error}", f"{where}; log: {log}",
                               "correct the case (or the deck command shown) and run again", details)
    return ContactnetError(f"LIGGGHTS ended (exit status {exit_code}) before the settled state was written",
                           f"log: {log}", "read the end of the log; the run may have been killed or run out of memory")


def run(case: Case, params: CaseParameters, out_dir: str | Path, *, np: int = 1,
        initial: str | Path | None = None, progress: bool = True) -> RunRecord:
    """Run a case in LIGGGHTS in out_dir (which the caller has prepared) and return its record.

    The record is written as run.json at the start (status running) and at the end: settled,
    time_limit, or failed. A LIGGGHTS error, a short insertion or lost particles raise a
    ContactnetError after run.json says failed; a time limit is returned for the caller to report.
    """
    out_dir = Path(out_dir)
    binary = require_liggghts()
    rendered = render_deck(case, params, out_dir, initial=initial)
    requested = rendered.particles
    cmd = liggghts_command(binary, np, rendered.path.name)
    record = RunRecord(case_name=case.name, case_file=str(case.source) if case.source else None,
                       case_text=case.text, engine="liggghts", engine_version="unknown", command=cmd,
                       seed=case.seed, parameters=params.to_dict(), particles_requested=requested,
                       extra={"np": np, "deck": rendered.path.name, "log": LOG_NAME,
                              "initial": str(initial) if initial is not None else None,
                              "files": [p.name for p in rendered.files]},
                       fingerprint=run_fingerprint(case, "liggghts", np, initial=initial, engine_version="unknown").to_json())
    write_record(out_dir, record)
    scan = LogScan(deck_line_numbers(rendered.text))
    log_path = out_dir / LOG_NAME
    started = time.perf_counter()
    exit_code: int | None = None
    bar = RunProgress(estimated_steps(case, params), requested, f"liggghts {case.name}", enabled=progress)
    try:
        with open(log_path, "w", encoding="utf-8") as log, \
                subprocess.Popen(cmd, cwd=out_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                 text=True, errors="replace") as proc:
            assert proc.stdout is not None
            try:
                for line in proc.stdout:
                    log.write(line)
                    if scan.feed(line):
                        bar.update(scan.step, scan.inserted)
                exit_code = proc.wait()
            except BaseException:
                proc.kill()
                raise
    except KeyboardInterrupt:
        record.status, record.message = "failed", "interrupted by the user"
        write_record(out_dir, record)
        raise
    finally:
        bar.close()
    record.wall_time = time.perf_counter() - started
    record.exit_code = exit_code
    record.engine_version = scan.version
    record.fingerprint = run_fingerprint(case, "liggghts", np, initial=initial, engine_version=scan.version).to_json()
    record.engine_time = scan.loop_time
    record.steps = scan.step
    record.simulated_time = scan.step * params.timestep
    record.particles_inserted = scan.inserted
    record.particles_final = scan.atoms
    record.max_speed = scan.max_speed
    if scan.ke_per_particle is not None:
        record.kinetic_energy = scan.ke_per_particle * scan.atoms
        record.extra["kinetic_energy_per_particle"] = scan.ke_per_particle
    record.extra["warnings"] = scan.warnings
    problem = _check_outcome(case, scan, exit_code, requested, rendered.path, log_path, out_dir)
    if problem is not None:
        record.status, record.message = "failed", problem.what
        write_record(out_dir, record)
        raise problem
    record.status = scan.outcome or "failed"
    if record.status == "time_limit":
        record.message = (f"not settled after {case.numerics.max_time:g} s of simulated time: the fastest particle "
                          f"still moves at {scan.max_speed:.3g} m/s (criterion {case.numerics.settle_max_speed:g} m/s)")
    else:
        record.message = f"settled after {record.simulated_time:.4g} s of simulated time"
    write_record(out_dir, record)
    return record


def _check_outcome(case: Case, scan: LogScan, exit_code: int | None, requested: int,
                   deck: Path, log: Path, out_dir: Path) -> ContactnetError | None:
    """The reason a finished run is not a usable packing, or None."""
    if exit_code != 0 or scan.error is not None or scan.outcome is None or not scan.done:
        return _failure(scan, deck, log, exit_code)
    if scan.inserted < requested:
        return ContactnetError(
            f"LIGGGHTS inserted only {scan.inserted} of the {requested} particles requested "
            f"(by step {scan.step})", f"{locate(case.source or '<case>', key='filling')}; log: {log}",
            "the insertion region is too crowded: lower filling.rate, raise filling.initial_speed or "
            "enlarge the region (fill/drop height); or raise numerics.max_time if insertion was cut short",
            "\n".join(scan.warnings[:5]) or None)
    if scan.atoms < scan.inserted:
        return ContactnetError(
            f"{scan.inserted - scan.atoms} of {scan.inserted} particles left the simulation box and were lost "
            f"(final count {scan.atoms})", f"log: {log}",
            "particles escape when the time step is too large (lower numerics.timestep_rayleigh_fraction) "
            "or bounce over the open top (raise container.height_in_diameters)")
    for kind in ("atoms", "pairs"):
        if kind in case.output.dumps and not (out_dir / POST_DIR / f"{kind}_{scan.step}.dump").is_file():
            return ContactnetError(f"the final {kind} dump {POST_DIR}/{kind}_{scan.step}.dump was not written",
                                   f"log: {log}", "check the disk space and the permissions of the run folder")
    return None
