"""Speed and memory of the mini DEM against LIGGGHTS on one core, at 300, 3k, 10k and 30k spheres.

The case is the paper's cylinder in-volume fill (cases/paper/cylinder_in_volume.toml) with the
container scaled by (N/3000)^(1/3) in every direction and the fill height set to a volume
fraction of 0.2 (a shorter fall than the paper's 0.12, so that the beds settle sooner). Two
windows are timed at each size, each from its own start file, written once and read afresh by
every run (no run can advance the state another run starts from):

  free fall:   the in-volume set right after insertion, at rest: the spheres fall, few touch;
  settled bed: the final state of a mini DEM run of the same case to its settling criterion
               (made once and kept in --beds, keyed by size and case).

Both engines get the same particles, the same time step, the same neighbour skin and check
(the deck's `neighbor <skin> bin` / `neigh_modify delay 0`), the same effects, and no output
during the window. Each engine's time is its own loop time (LIGGGHTS's "Loop time" of a deck
rendered by contactnet, serial, `-log none`; the mini DEM's step loop, counted the same way: the
set-up and the final frame left out). Runs are interleaved (liggghts, minidem; minidem, liggghts; ...),
repeated (--repeats, at least 5), and min and median of each engine and their ratios are printed
(ratio = LIGGGHTS seconds / mini DEM seconds: above 1 the mini DEM is faster). Because loop
times are wall clock and this machine is shared, the CPU time per step of each engine is
printed as well (time_window says how), with its ratio.

The timing process runs in a session of its own, as the driver starts LIGGGHTS in one
(in_own_session says why). Peak memory is that of whole processes: one child per engine and size runs the settled window
once and reports its peak RSS (resource.getrusage), after an untimed child has run it (so that
numba's cache holds every kernel and the measured child does not compile): for the mini DEM the Python process that
steps it, for LIGGGHTS the liggghts process the driver starts.

    .venv/bin/python benchmarks/bench_minidem.py [--sizes 300,3000,10000,30000] [--steps 2000]
        [--repeats 5] [--beds ~/.cache/contactnet/bench_minidem]
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.minidem.insertion import Inserter
from contactnet.engines.minidem.output import atom_frame
from contactnet.engines.minidem.state import State
from contactnet.io import read_atoms, write_atom_dump
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
BASE_CASE = ROOT / "cases" / "paper" / "cylinder_in_volume.toml"
INITIAL_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius"]
ENGINES = ("liggghts", "minidem")
# Volume fraction of the in-volume fill (the case reader refuses more than about 0.3)
FILL_FRACTION = 0.2
# Each run does at least this many atom-steps, so that the 300-sphere runs last long enough to time
MIN_ATOM_STEPS = 6e6


def scaled_case(base, n: int):
    """The base case with n spheres, its container scaled by (n/base count)^(1/3) and the fill
    height giving FILL_FRACTION in the insertion cylinder (one diameter narrower than the container)."""
    scale = (n / base.particles.count) ** (1.0 / 3.0)
    width = base.container.width_in_diameters * scale
    # n (pi/6) d^3 = FILL_FRACTION (pi/4) (width - 1)^2 d^2 h
    fill = (2.0 * n / 3.0) / ((width - 1.0) ** 2 * FILL_FRACTION)
    return base.with_changes(
        name=f"{base.name}_{n}",
        particles=dataclasses.replace(base.particles, count=n),
        container=dataclasses.replace(base.container, width_in_diameters=width,
                                      height_in_diameters=max(base.container.height_in_diameters * scale, fill + 2.0)),
        filling=dataclasses.replace(base.filling, fill_height_in_diameters=fill))


def limited(case, steps: int):
    """The case stopped after `steps` steps (max_time = steps dt), never settling earlier, no frames."""
    dt = derive(case).timestep
    # max_steps = ceil(max_time/dt) and check_every = round(check_interval/dt) both come out as `steps`
    numerics = dataclasses.replace(case.numerics, max_time=steps * dt * (1.0 - 1e-9), settle_max_speed=1e-30,
                                   check_interval=steps * dt)
    return case.with_changes(numerics=numerics, output=dataclasses.replace(case.output, every=None))


def case_key(case) -> str:
    """A short hash of everything in the case that shapes its settled bed."""
    fields = {k: repr(getattr(case, k)) for k in ("seed", "particles", "walls", "container", "filling", "contact",
                                                   "numerics", "gravity")}
    fields["effects"] = sorted(case.effects)     # a frozenset's repr changes order from one process to the next
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def inserted_file(case, path: Path) -> Path:
    """The in-volume set of the case right after insertion (at rest), as a start file."""
    params = derive(case)
    state = State.empty()
    state.append(Inserter(case, params).due(0, state))
    write_atom_dump(path, atom_frame(state, np.array(params.geometry.box)), columns=INITIAL_COLUMNS)
    return path


def settled_file(case, beds: Path, work: Path) -> Path:
    """The final state of a mini DEM run of the case to its settling criterion, made once."""
    path = beds / f"settled_{case.particles.count}_{case_key(case)}.dump"
    if path.exists():
        return path
    print(f"  settling a bed of {case.particles.count} spheres with the mini DEM (once; kept in {beds})", flush=True)
    rec = run_case(case.with_changes(output=dataclasses.replace(case.output, every=None, dumps=("atoms",))),
                   work / f"settle_{case.particles.count}", engine="minidem", progress=False, force=True)
    if rec.status != "settled":
        print(f"  warning: the bed reached max_time before settling ({rec.steps} steps)", file=sys.stderr)
    frame = read_atoms(str(work / f"settle_{case.particles.count}" / rec.atoms_pattern))   # the last frame
    beds.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    write_atom_dump(tmp, frame, columns=INITIAL_COLUMNS)
    os.replace(tmp, path)
    return path


def warm_up(case) -> None:
    """Compile (or load from numba's cache) the mini DEM's loops before timing: LIGGGHTS's loop
    time leaves its start-up out too."""
    from contactnet.engines.minidem.scene import scene_from_case
    from contactnet.engines.minidem.simulation import Simulation
    r = case.particles.radius
    sc = scene_from_case(case, derive(case))
    Simulation(sc, State.spheres([[0, 0, r], [0, 0, 2.9 * r]], r, case.particles.material.density)).run(3)


def cpu_seconds(engine: str) -> float:
    """CPU time used so far by the engine: this process for the mini DEM, the finished children
    (the liggghts processes the driver started and waited for) for LIGGGHTS."""
    if engine == "minidem":
        return time.process_time()
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def engine_seconds(case, engine: str, initial: Path, work: Path) -> tuple[float, float]:
    """One run's loop time [s] (LIGGGHTS's Loop time, the mini DEM's step loop) and the CPU
    seconds of the whole run (start-up, reading and writing included)."""
    before = cpu_seconds(engine)
    rec = run_case(case, work / engine, engine=engine, initial=initial, progress=False, force=True)
    assert rec.engine_time, f"{engine} reported no loop time"
    return rec.engine_time, cpu_seconds(engine) - before


def time_window(case, title: str, initial: Path, steps: int, repeats: int, work: Path) -> dict:
    """Interleaved repeats of both engines on one start file; prints and returns the figures.

    On a shared machine the loop times (wall clock) swing with the load, so the CPU time of
    each run is printed too, as CPU seconds per step: (CPU of the run - CPU of a 1-step run of
    the same start file) / (steps - 1), the same subtraction for both engines, which takes out
    start-up, reading the start file and writing the final frame."""
    n = case.particles.count
    seconds = {e: [] for e in ENGINES}
    cpu = {e: [] for e in ENGINES}
    one_step = limited(case, 1)
    base_cpu = {e: [] for e in ENGINES}
    for k in range(repeats):
        # the order alternates between rounds (as timing.interleaved does): a drift in the load
        # within a round then favours neither engine
        for engine in (ENGINES if k % 2 == 0 else ENGINES[::-1]):
            loop, used = engine_seconds(case, engine, initial, work)
            seconds[engine].append(loop)
            cpu[engine].append(used)
    for _ in range(3):
        for engine in ENGINES:
            base_cpu[engine].append(engine_seconds(one_step, engine, initial, work)[1])
    ratios = {}
    print(f"  {title}: {n} spheres, {steps} steps, {repeats} interleaved repeats, one core")
    per_step = {}
    for engine in ENGINES:
        lo, med = min(seconds[engine]), statistics.median(seconds[engine])
        per_step[engine] = (min(cpu[engine]) - min(base_cpu[engine])) / (steps - 1)
        ratios[engine] = (lo, med)
        print(f"    {engine:9s} loop time min {lo:8.3f} s  median {med:8.3f} s  "
              f"({n * steps / lo:.3g} atom-steps/s, {steps / lo:.4g} steps/s at the min); "
              f"CPU {per_step[engine] * 1e6:.1f} us/step ({1.0 / per_step[engine]:.4g} steps/s)")
    out = {"min": ratios["liggghts"][0] / ratios["minidem"][0],
           "median": ratios["liggghts"][1] / ratios["minidem"][1],
           "cpu": per_step["liggghts"] / per_step["minidem"]}
    print(f"    speed minidem / LIGGGHTS: {out['min']:.3f} (loop time, min)  {out['median']:.3f} (median)  "
          f"{out['cpu']:.3f} (CPU per step)", flush=True)
    return out


_MEMORY_CHILD = """
import json, resource, sys
from pathlib import Path
from contactnet.case import load_case
from contactnet.engines import run_case
sys.path.insert(0, {bench_dir!r})
from bench_minidem import limited, scaled_case
case = limited(scaled_case(load_case({base!r}), {n}), {steps})
run_case(case, Path({work!r}), engine={engine!r}, initial=Path({initial!r}), progress=False, force=True)
print(json.dumps({{"self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                   "children": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}}))
"""


def peak_rss_mb(base: Path, n: int, steps: int, engine: str, initial: Path, work: Path) -> float:
    """Peak resident memory [MB] of the process that steps the engine, in a fresh child."""
    code = _MEMORY_CHILD.format(bench_dir=str(Path(__file__).parent), base=str(base), n=n, steps=steps,
                                work=str(work / f"memory_{engine}"), engine=engine, initial=str(initial))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    # once untimed first: a child that finds a kernel missing from numba's on-disk cache compiles
    # it, and LLVM's compilation then sets the peak (10k spheres: 295 MB with an empty cache
    # against 211 MB with a full one); LIGGGHTS's peak has no compiler in it either
    subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    usage = json.loads(out.stdout.strip().splitlines()[-1])
    # ru_maxrss is in kB on Linux; LIGGGHTS is the driver's child, the mini DEM the child itself
    return (usage["children"] if engine == "liggghts" else usage["self"]) / 1024.0


# Set in the benchmark's own re-started process (see in_own_session)
_SESSION_FLAG = "CONTACTNET_BENCH_MINIDEM_SESSION"


def in_own_session(argv: list[str]) -> int | None:
    """Re-run this benchmark in a session of its own and return its exit code (None: this is it).

    The driver starts LIGGGHTS in a new session (start_new_session), and with the kernel's
    autogroup scheduling (/proc/sys/kernel/sched_autogroup_enabled) every session gets its own
    fair share of the CPU: a LIGGGHTS run had a whole share while the mini DEM, stepping in this
    process, shared one with everything else started from the same shell. Under load that made
    LIGGGHTS's loop times 2-3x shorter than the mini DEM's for the same CPU time."""
    if os.environ.get(_SESSION_FLAG):
        return None
    env = dict(os.environ, **{_SESSION_FLAG: "1"})
    return subprocess.run([sys.executable, str(Path(__file__).resolve()), *argv], env=env,
                          start_new_session=True).returncode


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    code = in_own_session(argv)
    if code is not None:
        return code
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(BASE_CASE))
    ap.add_argument("--sizes", default="300,3000,10000,30000")
    ap.add_argument("--steps", type=int, default=2000, help="steps per run (more at small sizes: see MIN_ATOM_STEPS)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--beds", default=str(Path.home() / ".cache" / "contactnet" / "bench_minidem"),
                    help="where settled beds are kept between runs of the benchmark")
    ap.add_argument("--windows", default="fall,settled")
    args = ap.parse_args(argv)
    if shutil.which("liggghts") is None:
        print("LIGGGHTS is not installed: nothing to compare with", file=sys.stderr)
        return 1
    if args.repeats < 5:
        ap.error("--repeats must be at least 5: one sample per configuration cannot be trusted on a shared machine")
    base_path = Path(args.case).resolve()
    base = load_case(base_path)
    windows = args.windows.split(",")
    summary = []
    with tempfile.TemporaryDirectory(prefix="bench_minidem_") as tmp:
        work = Path(tmp)
        for n in (int(s) for s in args.sizes.split(",")):
            case = scaled_case(base, n)
            steps = max(args.steps, int(MIN_ATOM_STEPS / n))
            run = limited(case, steps)
            warm_up(run)
            print(f"case {case.name}: {n} spheres, dt = {derive(case).timestep:.4g} s, "
                  f"skin {case.numerics.skin_in_diameters:g} d", flush=True)
            starts = {}
            if "fall" in windows:
                starts["free fall after insertion"] = inserted_file(case, work / f"inserted_{n}.dump")
            if "settled" in windows:
                starts["settled bed"] = settled_file(case, Path(args.beds), work)
            for title, initial in starts.items():
                ratio = time_window(run, title, initial, steps, args.repeats, work)
                summary.append((n, title, ratio))
            memory_start = starts.get("settled bed") or next(iter(starts.values()))
            rss = {e: peak_rss_mb(base_path, n, steps, e, memory_start, work) for e in ENGINES}
            print(f"  peak RSS: LIGGGHTS {rss['liggghts']:.0f} MB, mini DEM {rss['minidem']:.0f} MB "
                  f"(mini DEM / LIGGGHTS {rss['minidem'] / rss['liggghts']:.2f})", flush=True)
            summary.append((n, "peak RSS minidem / LIGGGHTS", {"ratio": rss["minidem"] / rss["liggghts"]}))
    print("summary (speed: LIGGGHTS seconds / mini DEM seconds, by loop time min and median and by CPU per step; "
          "memory: mini DEM / LIGGGHTS)")
    for n, title, ratio in summary:
        print(f"  {n:6d}  {title:28s} " + "  ".join(f"{k} {v:.3f}" for k, v in ratio.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
