"""`contactnet analyze --frames all` of a 50-frame run against 50 one-frame analyses
(`analyze --frame STEP`, figures off, the fewest bootstrap resamples the option takes: 2).

Run: .venv/bin/python benchmarks/bench_timeseries.py [N [FRAMES [REPEATS]]]   (default 3000 50 3)
The run is generated here: a multi-frame atom dump of N spheres on a jittered simple cubic
lattice whose jitter changes from frame to frame (each sphere has about six contacts, found
from positions). The two ways run `repeats` times, interleaved; the script prints the min and
median of each, per frame, and their ratio, after a warm-up of both (imports, numba compilation).
"""

from __future__ import annotations

import contextlib
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from contactnet.cli import main as cli
from contactnet.io import write_atom_dump
from contactnet.io.frames import AtomFrame

RADIUS = 0.001
STEPS_BETWEEN_FRAMES = 1000


def write_run(path: Path, n: int, frames: int, seed: int = 1) -> list[int]:
    """A multi-frame atom dump of a jittered lattice; returns its timesteps."""
    side = round(n ** (1 / 3))
    grid = np.array([[i, j, k] for i in range(side) for j in range(side) for k in range(side)], float)
    rng = np.random.default_rng(seed)
    base = (grid + 0.5) * (2 * RADIUS * 0.999)
    base[:, :2] -= side * RADIUS
    steps = [STEPS_BETWEEN_FRAMES * (f + 1) for f in range(frames)]
    for f, step in enumerate(steps):
        positions = base + rng.normal(scale=2e-6, size=base.shape)
        frame = AtomFrame(step, np.arange(1, len(grid) + 1), positions, np.full(len(grid), RADIUS),
                          velocities=np.zeros_like(positions))
        write_atom_dump(path, frame, columns=("id", "x", "y", "z", "vx", "vy", "vz", "radius"), append=f > 0)
    return steps


def _quiet_cli(args: list[str]) -> None:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert cli(args) == 0


def main(n: int = 3000, frames: int = 50, repeats: int = 3) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_timeseries_") as tmp:
        tmp = Path(tmp)
        dump = tmp / "atoms.dump"
        steps = write_run(dump, n, frames)
        ways = {
            "analyze --frames all": lambda: _quiet_cli(["analyze", str(dump), "--frames", "all", "-o",
                                                        str(tmp / "series"), "--no-figures"]),
            f"{frames} x analyze --frame STEP": lambda: [
                _quiet_cli(["analyze", str(dump), "--frame", str(step), "-o", str(tmp / "single"), "--no-figures",
                            "--bootstrap", "2"]) for step in steps],
        }
        # warm-up: imports and numba's compilation are paid once per process, not per way
        _quiet_cli(["analyze", str(dump), "--frames", f"{steps[0]}:{steps[1]}", "-o", str(tmp / "warm"),
                    "--no-figures"])
        _quiet_cli(["analyze", str(dump), "--frame", str(steps[0]), "-o", str(tmp / "warm"), "--no-figures",
                    "--bootstrap", "2"])
        times: dict[str, list[float]] = {k: [] for k in ways}
        for _ in range(repeats):
            for name, way in ways.items():       # interleaved, so that load changes hit both
                t0 = time.perf_counter()
                way()
                times[name].append(time.perf_counter() - t0)
    print(f"{len(steps)} frames of {n} particles ({repeats} interleaved repeats)")
    print(f"{'way':<28} {'min s':>8} {'median s':>9} {'s/frame (min)':>14}")
    for name, t in times.items():
        print(f"{name:<28} {min(t):>8.2f} {statistics.median(t):>9.2f} {min(t) / frames:>14.3f}")
    series, singles = (min(t) for t in times.values())
    print(f"series / {frames} single analyses: {series / singles:.2f}")


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:]]
    main(*args)
