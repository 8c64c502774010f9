"""Driver overhead of `run_case` over a bare `liggghts -in in.deck` on the same deck.

For each case the script runs run_case (deck rendering, streaming the output to log.liggghts,
parsing progress, run.json; analysis off), then the bare binary on a copy of the deck it wrote,
with the same launcher (mpirun for --np > 1) and its output redirected to a file by the shell,
and prints overhead = (wall(run_case) - wall(bare)) / wall(run_case). Goal: < 2 %. The runs
alternate `--repeat` times and the fastest of each are compared (the least disturbed by other
work on the shared cores; medians are printed too). It also prints the driver's own time,
run_case minus the wall time of the LIGGGHTS process it launched (run.json wall_time): deck
rendering, run.json and the checks, which load on the machine barely blurs; and the same
comparison in CPU seconds (the driver's own CPU plus its children's, against the bare run's
children), which other jobs on the shared cores disturb far less than wall time.

    .venv/bin/python benchmarks/bench_driver_overhead.py [--repeat 3] [--paper-np 2] [--paper-max-time 0.15]

The paper case (cases/paper/cylinder_in_volume.toml, 3000 spheres) is run with numerics.max_time
shortened to --paper-max-time seconds of simulated time (0 = the case's own, to settling): the
full run takes minutes on shared cores, and the overhead does not depend on how long it runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.liggghts import liggghts_command, require_liggghts

ROOT = Path(__file__).resolve().parents[1]


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _driver(case, out: Path, np: int, shortened: bool) -> tuple[float, float, float, float, Path]:
    """Wall time of run_case, of the LIGGGHTS process inside it, LIGGGHTS's loop time, and the
    CPU seconds of run_case (its own and its children's)."""
    cpu0, children0 = time.process_time(), _children_cpu()
    start = time.perf_counter()
    record = run_case(case, out, engine="liggghts", np=np, force=True, progress=False)
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu0 + _children_cpu() - children0
    if record.status != "settled" and not (shortened and record.status == "time_limit"):
        raise SystemExit(f"{case.name}: run ended {record.status}: {record.message}")
    return wall, record.wall_time or 0.0, record.engine_time or 0.0, cpu, out


def _bare(run_dir: Path, scratch: Path, np: int) -> tuple[float, float]:
    """Wall and CPU seconds of the same deck (and its data/mesh files), launched without the driver."""
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    (scratch / "post").mkdir()
    for name in ("in.deck", "initial.data", "insertion_face.stl"):
        if (run_dir / name).is_file():
            shutil.copy(run_dir / name, scratch / name)
    cmd = liggghts_command(require_liggghts(), np)
    with open(scratch / "log.bare", "w") as log:
        children0 = _children_cpu()
        start = time.perf_counter()
        subprocess.run(cmd, cwd=scratch, stdout=log, stderr=subprocess.STDOUT, check=True)
        return time.perf_counter() - start, _children_cpu() - children0


def measure(case_path: Path, np: int, repeat: int, work: Path, max_time: float = 0.0) -> None:
    case = load_case(case_path)
    if max_time > 0:
        case = dataclasses.replace(case, numerics=dataclasses.replace(case.numerics, max_time=max_time))
        print(f"{case_path.name}: numerics.max_time shortened to {max_time:g} s", flush=True)
    drivers, bares, own, driver_cpu, bare_cpu = [], [], [], [], []
    out = work / f"{case.name}_driver"
    for i in range(repeat):
        # alternate which goes first, so a drift in the machine's load favours neither
        if i % 2:
            b_wall, b_cpu = _bare(out, work / f"{case.name}_bare", np)
        wall, process, loop, cpu, out = _driver(case, out, np, max_time > 0)
        if not i % 2:
            b_wall, b_cpu = _bare(out, work / f"{case.name}_bare", np)
        drivers.append(wall)
        own.append(wall - process)
        driver_cpu.append(cpu)
        bares.append(b_wall)
        bare_cpu.append(b_cpu)
        print(f"  {case.name} np={np} run {i + 1}: run_case {wall:.3f} s wall / {cpu:.3f} s CPU (LIGGGHTS "
              f"process {process:.3f} s, loop time {loop:.3f} s), bare liggghts {b_wall:.3f} s wall / "
              f"{b_cpu:.3f} s CPU", flush=True)
    name = case_path.relative_to(ROOT)
    for label, pick in (("fastest", min), ("median", statistics.median)):
        d, b = pick(drivers), pick(bares)
        print(f"{name} np={np} {label} of {repeat}: run_case {d:.3f} s, bare {b:.3f} s -> driver overhead "
              f"(run_case - bare) / run_case = {(d - b) / d * 100:+.2f} %  (goal < 2 %)", flush=True)
    d, b = statistics.median(driver_cpu), statistics.median(bare_cpu)
    print(f"{name} np={np} CPU seconds, median of {repeat}: run_case {d:.3f} s, bare {b:.3f} s -> "
          f"CPU overhead {(d - b) / d * 100:+.2f} %", flush=True)
    print(f"{name} np={np}: driver's own work (run_case - its LIGGGHTS process) = {min(own) * 1000:.0f} ms "
          f"= {min(own) / min(drivers) * 100:.2f} % of run_case", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="alternating runs per case (medians compared)")
    parser.add_argument("--paper-repeat", type=int, default=1, help="runs of the paper case")
    parser.add_argument("--paper-np", type=int, default=2, help="MPI processes for the paper case")
    parser.add_argument("--paper-max-time", type=float, default=0.15,
                        help="simulated seconds of the paper case (0: run it to settling)")
    parser.add_argument("--skip-paper", action="store_true", help="only the smoke case")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_driver_") as tmp:
        work = Path(tmp)
        measure(ROOT / "cases/smoke/cylinder_in_volume.toml", 1, args.repeat, work)
        if not args.skip_paper:
            measure(ROOT / "cases/paper/cylinder_in_volume.toml", args.paper_np, args.paper_repeat, work,
                    args.paper_max_time)


if __name__ == "__main__":
    main()
