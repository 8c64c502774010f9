"""`contactnet analyze` of a 3000-sphere frame as whole processes (start-up included), with and
without figures, against the goals (< 1.5 s with figures, < 0.5 s without) and the bare
interpreter start.

Run: .venv/bin/python benchmarks/bench_analyze_command.py [--repeats 5]

The frame: a jittered simple-cubic lattice of 3000 touching spheres written as a `dump custom`
file (in a temporary folder). Interleaved, >= 5 repeats each, min / median / ratio printed;
"import only" shows how much of a command is the start-up. "compiled path" is the same command
with every small-input bound moved below the frame (SMALL_TOKENS, SMALL_LINES, SMALL_SPHERES,
SMALL_DRAWS, SMALL_CONTACTS, SMALL_ROWS), so it loads numba and scipy as before the small path;
the last lines give each command's time over its goal.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from timing import interleaved, report, run_process

from bench_analysis_scaling import lattice_frame
from contactnet.io import write_atom_dump

ROOT = Path(__file__).resolve().parents[1]
GOALS = {"analyze 3000, no figures": 0.5, "analyze 3000, with figures": 1.5}
# the command line's main with every small-input bound below any frame: the compiled kernels
COMPILED = ("import sys\n"
            "from contactnet.analysis import measure_noise, resample, touching\n"
            "from contactnet.io import csv_text, text_lines, text_rows\n"
            "for module, bound in ((text_rows, 'SMALL_TOKENS'), (text_lines, 'SMALL_LINES'), (touching, 'SMALL_SPHERES'),"
            " (resample, 'SMALL_DRAWS'), (measure_noise, 'SMALL_CONTACTS'), (csv_text, 'SMALL_ROWS')):\n"
            "    setattr(module, bound, -1)\n"
            "from contactnet.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    with tempfile.TemporaryDirectory(prefix="bench_analyze_") as tmp:
        dump = Path(tmp) / "atoms.dump"
        frame, _ = lattice_frame(3000)
        write_atom_dump(dump, frame, columns=("id", "x", "y", "z", "radius"))
        cli = [sys.executable, "-m", "contactnet.cli", "analyze", str(dump)]
        samples, _ = interleaved({
            "analyze 3000, no figures": lambda: run_process(cli + ["-o", f"{tmp}/a", "--no-figures"], env=env),
            "analyze 3000, with figures": lambda: run_process(cli + ["-o", f"{tmp}/b"], env=env),
            "analyze 3000, no figures, compiled path": lambda: run_process(
                [sys.executable, "-c", COMPILED, "analyze", str(dump), "-o", f"{tmp}/c", "--no-figures"], env=env),
            "import contactnet.analysis.pipeline only": lambda: run_process(
                [sys.executable, "-c", "import contactnet.analysis.pipeline"], env=env),
            "python -c pass": lambda: run_process([sys.executable, "-c", "pass"], env=env),
        }, args.repeats)
        report(f"contactnet analyze of {frame.n} spheres, whole processes", samples, "analyze 3000, no figures",
               "goals: no figures < 0.5 s, with figures < 1.5 s")
        for name, goal in GOALS.items():
            wall = samples[name].wall
            print(f"  {name}: min {min(wall) / goal:.2f}x, median {statistics.median(wall) / goal:.2f}x "
                  f"its goal of {goal:g} s")
        print(f"  load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
