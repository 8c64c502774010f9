"""Driver overhead of a whole `contactnet run` process over a bare `liggghts -in in.deck` process.

Both are whole processes timed from outside, start-up included (the ~1 s of imports a user
waits for is part of the driver's cost): A is `python -m contactnet.cli run CASE -o DIR --force
--no-analyze --no-progress --engine liggghts`, B is the LIGGGHTS binary (same launcher: mpirun
for --np > 1) on a copy of the deck A wrote, its output redirected to a file. A and B run in
turn, A B B A A B ... (`repeats` >= 5 each, after one untimed round), and the script prints
min and median wall and median CPU of each, the ratio B/A, and
overhead = (wall(A) - wall(B)) / wall(A) on the medians. Goal: < 2 % from 10 s runs up.

    .venv/bin/python benchmarks/bench_driver_overhead.py [--repeats 5] [--paper] [--paper-np 2] [--paper-max-time 0.15]
        [--cold] [--against /work/main/src] [--no-smoke]

The driver runs with the caches of contactnet.user_cache in the benchmark's folder, filled by
its first (untimed) run, as every run of a case after its first finds them; --cold adds the
run with them off, --against the same run from another source tree, in the same rounds.

The paper case (cases/paper/cylinder_in_volume.toml, 3000 spheres; --paper) runs with
numerics.max_time shortened to --paper-max-time seconds of simulated time (0 = the case's own):
the full run takes minutes on shared cores, and the overhead does not depend on how long it runs.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

from timing import interleaved, report, run_process

from contactnet.engines.liggghts import liggghts_command, require_liggghts

ROOT = Path(__file__).resolve().parents[1]
DECK_FILES = ("in.deck", "initial.data", "insertion_face.stl")


def shortened_case(case_path: Path, max_time: float, work: Path) -> Path:
    """A copy of the case file with numerics.max_time replaced (0: the case file itself)."""
    if max_time <= 0:
        return case_path
    text, n = re.subn(r"(?m)^max_time\s*=.*$", f"max_time = {max_time!r}", case_path.read_text())
    if n != 1:
        raise SystemExit(f"{case_path}: expected one 'max_time =' line under [numerics], found {n}")
    copy = work / case_path.name
    copy.write_text(text)
    return copy


def measure(case_path: Path, np: int, repeats: int, work: Path, max_time: float = 0.0,
            cold: bool = False, against: str = "") -> None:
    case_file = shortened_case(case_path, max_time, work)
    out = work / f"{case_path.parent.name}_{case_path.stem}_driver"
    # the caches of contactnet.user_cache (integrated collisions, compiled templates) in a
    # folder of this benchmark, filled by the first run: what every run of a case after its first finds
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "CONTACTNET_CACHE_DIR": str(work / "cache")}
    env.pop("CONTACTNET_NO_CACHE", None)
    driver = [sys.executable, "-m", "contactnet.cli", "run", str(case_file), "-o", str(out), "--force",
              "--no-analyze", "--no-progress", "--engine", "liggghts", "--np", str(np)]
    # a run shortened by max_time ends 'time_limit', which `contactnet run` reports with exit status 1
    ok = (0, 1) if max_time > 0 else (0,)
    run_process(driver, env=env, ok_status=ok)             # writes the deck the bare run copies
    extra = {}
    if cold:     # a case never run before: caches off, collisions integrated, templates compiled
        extra["contactnet run, caches off"] = lambda: run_process(driver, env={**env, "CONTACTNET_NO_CACHE": "1"},
                                                                  ok_status=ok)
    if against:  # the same command from another source tree (e.g. the code before a change)
        other = [*driver[:6], str(work / f"{case_path.parent.name}_{case_path.stem}_against"), *driver[7:]]
        extra[f"contactnet run [{against}]"] = lambda: run_process(other, env={**env, "PYTHONPATH": against},
                                                                   ok_status=ok)
    scratch = work / f"{case_path.parent.name}_{case_path.stem}_bare"
    scratch.mkdir()
    (scratch / "post").mkdir()
    for name in DECK_FILES:
        if (out / name).is_file():
            shutil.copy(out / name, scratch / name)
    bare = liggghts_command(require_liggghts(), np)

    def bare_run():
        with open(scratch / "log.bare", "w") as log:
            return run_process(bare, cwd=scratch, stdout=log)

    samples, _ = interleaved({"contactnet run (whole process)": lambda: run_process(driver, env=env, ok_status=ok),
                              "bare liggghts (whole process)": bare_run, **extra}, repeats)
    label = f"{case_path.relative_to(ROOT)} np={np}" + (f", max_time {max_time:g} s" if max_time > 0 else "")
    report(label, samples, "contactnet run (whole process)")
    a = statistics.median(samples["contactnet run (whole process)"].wall)
    b = statistics.median(samples["bare liggghts (whole process)"].wall)
    a_min = min(samples["contactnet run (whole process)"].wall)
    b_min = min(samples["bare liggghts (whole process)"].wall)
    print(f"  driver overhead (A - B) / A: median {(a - b) / a * 100:+.2f} %, min {(a_min - b_min) / a_min * 100:+.2f} % "
          f"({a - b:.3f} s a run; goal < 2 % from 10 s runs up)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each command (at least 5)")
    parser.add_argument("--paper", action="store_true", help="also the paper case (minutes)")
    parser.add_argument("--paper-np", type=int, default=2, help="MPI processes for the paper case")
    parser.add_argument("--paper-max-time", type=float, default=0.15,
                        help="simulated seconds of the paper case (0: run it to settling)")
    parser.add_argument("--cold", action="store_true", help="also the run with the caches off (a case never run)")
    parser.add_argument("--against", default="", help="also the run from another source tree (PYTHONPATH)")
    parser.add_argument("--no-smoke", action="store_true", help="only the paper case")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_driver_") as tmp:
        work = Path(tmp)
        if not args.no_smoke:
            measure(ROOT / "cases/smoke/cylinder_in_volume.toml", 1, args.repeats, work,
                    cold=args.cold, against=args.against)
        if args.paper:
            measure(ROOT / "cases/paper/cylinder_in_volume.toml", args.paper_np, args.repeats, work,
                    args.paper_max_time, cold=args.cold, against=args.against)


if __name__ == "__main__":
    main()
