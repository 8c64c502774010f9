"""The fixed cost of the light commands as whole processes: `contactnet --help` and `contactnet
check CASE` (goal of issue 16: < 0.3 s each), against the bare interpreter start.

`check` integrates a few collisions (physics.collision); it runs once with the collision cache
warm (what every check or run of a case after its first pays) and once with it off
(CONTACTNET_NO_CACHE=1: a case never seen, scipy.integrate imported and the collisions
integrated). With --against SRC the same commands also run from another source tree (e.g.
/work/main/src, the code before a change), interleaved in the same rounds.

    .venv/bin/python benchmarks/bench_command_startup.py [--repeats 5] [--case cases/smoke/cylinder_in_volume.toml] [--against SRC]

Interleaved, >= 5 repeats each (one untimed round first, which also fills the cache), min /
median / ratio printed; the CPU column is the least disturbed by other jobs on shared cores.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from timing import interleaved, report, run_process

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--case", default=str(ROOT / "cases" / "smoke" / "cylinder_in_volume.toml"))
    parser.add_argument("--against", default="", help="another source tree to time the same commands from")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as cache:
        trees = {"": ROOT / "src"} | ({" [" + args.against + "]": Path(args.against)} if args.against else {})
        commands = {}
        for tag, src in trees.items():
            warm = {**os.environ, "PYTHONPATH": str(src), "CONTACTNET_CACHE_DIR": cache}
            warm.pop("CONTACTNET_NO_CACHE", None)
            cold = {**warm, "CONTACTNET_NO_CACHE": "1"}
            cli = [sys.executable, "-m", "contactnet"]
            commands[f"--help{tag}"] = lambda cli=cli, env=warm: run_process(cli + ["--help"], env=env)
            commands[f"check, cache warm{tag}"] = lambda cli=cli, env=warm: run_process(cli + ["check", args.case], env=env)
            commands[f"check, cache off{tag}"] = lambda cli=cli, env=cold: run_process(cli + ["check", args.case], env=env)
        commands["python -c pass"] = lambda: run_process([sys.executable, "-c", "pass"])
        samples, _ = interleaved(commands, args.repeats)
        report(f"fixed cost of light commands ({Path(args.case).name}), whole processes", samples,
               "check, cache warm", "goal: --help and check < 0.3 s")


if __name__ == "__main__":
    main()
