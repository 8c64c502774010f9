"""Shared timing for the benchmarks: compared commands interleaved, repeated, min and median.

Every benchmark times its compared commands A B C A B C ... (a drift in the machine's load
hits each alike), `repeats` >= 5 times, and prints min and median of each and their ratio
against a reference. In-process timings record wall and CPU seconds of each block (CPU time
is what other jobs on shared cores disturb least); whole processes are timed from outside
(`run_process`), start-up included.
"""

from __future__ import annotations

import resource
import statistics
import subprocess
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

MIN_REPEATS = 5
BENCHENV_PYTHON = Path("/work/benchenv/bin/python")   # the benchmark-only venv with OVITO


@dataclass
class Samples:
    """Wall and CPU seconds of one compared command over the repeats."""

    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)

    def add(self, wall: float, cpu: float) -> None:
        self.wall.append(wall)
        self.cpu.append(cpu)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_block(fn: Callable[[], object]) -> tuple[float, float, object]:
    """Wall and CPU seconds (this process's threads and waited-for children) of one call, and its result."""
    cpu0, child0, t0 = time.process_time(), _children_cpu(), time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    return wall, time.process_time() - cpu0 + _children_cpu() - child0, out


def interleaved(commands: Mapping[str, Callable[[], object]], repeats: int = MIN_REPEATS,
                warmup: bool = True) -> tuple[dict[str, Samples], dict[str, object]]:
    """Run each command once per round, rounds `repeats` times (at least MIN_REPEATS), after one
    untimed warm-up round (compilation, caches); the order alternates between rounds. A command
    may return a `Measured` to report a time it measured itself (an anchor in another process)."""
    repeats = max(repeats, MIN_REPEATS)
    samples = {name: Samples() for name in commands}
    results: dict[str, object] = {}
    names = list(commands)
    if warmup:
        for name in names:
            results[name] = commands[name]()
    for k in range(repeats):
        for name in (names if k % 2 == 0 else names[::-1]):
            wall, cpu, out = time_block(commands[name])
            if isinstance(out, Measured):
                wall, cpu, out = out.wall, out.cpu, out.value
            samples[name].add(wall, cpu)
            results[name] = out
    return samples, results


@dataclass(frozen=True)
class Measured:
    """A time a command measured itself (e.g. inside an OVITO subprocess, start-up excluded)."""

    wall: float
    cpu: float
    value: object = None


def report(title: str, samples: Mapping[str, Samples], reference: str, goal: str = "") -> dict[str, float]:
    """Print min and median wall (and median CPU) of each command and the ratio of the reference's
    time to each (>1: the command is faster than the reference); returns the median ratios."""
    ref = samples[reference]
    print(f"{title}  ({len(ref.wall)} interleaved repeats)")
    print(f"  {'command':<46} {'min s':>9} {'median s':>9} {'med CPU s':>9} {'ratio min':>9} {'ratio med':>9}")
    ratios = {}
    for name, s in samples.items():
        r_min = min(ref.wall) / min(s.wall)
        r_med = statistics.median(ref.wall) / statistics.median(s.wall)
        ratios[name] = r_med
        print(f"  {name:<46} {min(s.wall):>9.4f} {statistics.median(s.wall):>9.4f} "
              f"{statistics.median(s.cpu):>9.4f} {r_min:>8.2f}x {r_med:>8.2f}x")
    print(f"  ratio = {reference} time / command time{'; ' + goal if goal else ''}", flush=True)
    return ratios


def run_process(argv: Sequence[str], cwd: Path | None = None, env: Mapping[str, str] | None = None,
                stdout=subprocess.DEVNULL, ok_status: Sequence[int] = (0,)) -> Measured:
    """A whole process timed from outside (start-up included): wall, and its CPU (user + system).
    An exit status outside ok_status is an error (CalledProcessError)."""
    child0, t0 = _children_cpu(), time.perf_counter()
    done = subprocess.run(list(argv), cwd=cwd, env=None if env is None else dict(env), stdout=stdout,
                          stderr=subprocess.STDOUT)
    if done.returncode not in ok_status:
        raise subprocess.CalledProcessError(done.returncode, list(argv))
    return Measured(time.perf_counter() - t0, _children_cpu() - child0)


def anchor_python() -> Path | None:
    """The benchmark-only venv's python when it exists and has OVITO, else None (printed as
    'anchor missing' by the caller): OVITO is never a dependency of contactnet."""
    if not BENCHENV_PYTHON.exists():
        return None
    probe = subprocess.run([str(BENCHENV_PYTHON), "-c", "import ovito"], capture_output=True)
    return BENCHENV_PYTHON if probe.returncode == 0 else None


def ovito(python: Path, *args: str) -> Measured:
    """One OVITO operation timed inside the anchor process (benchmarks/ovito_anchor.py)."""
    import json

    script = Path(__file__).with_name("ovito_anchor.py")
    done = subprocess.run([str(python), str(script), *map(str, args)], capture_output=True, text=True, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return Measured(result["wall"], result["cpu"], result["count"])
