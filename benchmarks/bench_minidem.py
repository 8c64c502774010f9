"""Speed of the mini DEM against LIGGGHTS (one core) on the paper's 3000-sphere in-volume
settling run, in atom-steps per second, with and without friction.

Both engines start from one in-volume particle set (written once as the initial file) and run
the same number of steps (the first STEPS after insertion: the spheres fall and the first
collisions at the floor begin). Engine time is each engine's own loop time (LIGGGHTS's "Loop
time", the mini DEM's time loop), so start-up and file writing are left out.

    .venv/bin/python benchmarks/bench_minidem.py [--steps 4000] [--case cases/paper/cylinder_in_volume.toml]
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.minidem.insertion import Inserter
from contactnet.engines.minidem.output import atom_frame
from contactnet.engines.minidem.state import State
from contactnet.io import write_atom_dump
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
INITIAL_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius"]


def limited(case, steps: int):
    """The case stopped after `steps` steps (max_time = steps dt), never settling earlier."""
    dt = derive(case).timestep
    # max_steps = ceil(max_time/dt) and check_every = round(check_interval/dt) both come out as `steps`
    numerics = dataclasses.replace(case.numerics, max_time=steps * dt * (1.0 - 1e-9), settle_max_speed=1e-30,
                                   check_interval=steps * dt)
    output = dataclasses.replace(case.output, every=None)
    return case.with_changes(numerics=numerics, output=output)


def atom_steps_per_second(case, engine: str, initial: Path, work: Path) -> tuple[float, int, float]:
    rec = run_case(case, work / f"{engine}_{'_'.join(sorted(case.effects))}", engine=engine, initial=initial,
                   progress=False, force=True)
    seconds = rec.engine_time or rec.wall_time
    return rec.particles_final * rec.steps / seconds, rec.steps, seconds


def warm_up(case) -> None:
    """Compile (or load from numba's cache) the mini DEM's loops before timing: LIGGGHTS's loop
    time leaves its start-up out too."""
    from contactnet.engines.minidem.scene import scene_from_case
    from contactnet.engines.minidem.simulation import Simulation
    params = derive(case)
    r = case.particles.radius
    for effects in (case.effects, case.effects - {"friction"}):
        sc = scene_from_case(case.with_changes(effects=frozenset(effects)), params)
        Simulation(sc, State.spheres([[0, 0, r], [0, 0, 2.9 * r]], r, case.particles.material.density)).run(3)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "paper" / "cylinder_in_volume.toml"))
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--dense-after", type=float, default=0.12,
                    help="also time a window starting this many seconds into the fall, when the bed "
                         "has formed and contacts dominate (0: skip)")
    args = ap.parse_args(argv)
    if shutil.which("liggghts") is None:
        print("LIGGGHTS is not installed: nothing to compare with", file=sys.stderr)
        return 1
    base = load_case(args.case)
    with tempfile.TemporaryDirectory(prefix="bench_minidem_") as tmp:
        work = Path(tmp)
        params = derive(base)
        state = State.empty()
        state.append(Inserter(base, params).due(0, state))
        box = np.array(params.geometry.box)
        warm_up(base)
        windows = [("after insertion", state)]
        if args.dense_after > 0:
            windows.append((f"from t = {args.dense_after:g} s", fallen(base, state, args.dense_after)))
        for title, start in windows:
            initial = work / f"initial_{len(title)}.dump"
            write_atom_dump(initial, atom_frame(start, box), columns=INITIAL_COLUMNS)
            compare(base, title, start.n, args.steps, initial, work)
    return 0


def fallen(case, state: State, seconds: float) -> State:
    """The in-volume set after `seconds` of falling and piling up (mini DEM), as a start state."""
    from contactnet.engines.minidem.scene import scene_from_case
    from contactnet.engines.minidem.simulation import Simulation
    params = derive(case)
    sim = Simulation(scene_from_case(case, params), state)
    sim.run(round(seconds / params.timestep))
    sim.state.step = 0
    return sim.state


def compare(base, title: str, n: int, steps: int, initial: Path, work: Path) -> None:
    """Time both engines with and without friction on one start state and print the ratios."""
    print(f"case {base.name}: {n} spheres, {steps} steps {title}, one core")
    rates = {}
    for label, effects in (("with friction", base.effects), ("friction off", base.effects - {"friction"})):
        case = limited(base.with_changes(effects=frozenset(effects)), steps)
        for engine in ("liggghts", "minidem"):
            rate, done, seconds = atom_steps_per_second(case, engine, initial, work)
            rates[(label, engine)] = rate
            print(f"  {label:14s} {engine:9s} {done} steps in {seconds:8.3f} s: {rate:12.4g} atom-steps/s")
    for label in ("with friction", "friction off"):
        print(f"  minidem / LIGGGHTS ({label}): {rates[(label, 'minidem')] / rates[(label, 'liggghts')]:.3f}")
    for engine in ("liggghts", "minidem"):
        print(f"  {engine}: friction off / with friction = "
              f"{rates[('friction off', engine)] / rates[('with friction', engine)]:.3f} (speed-up from skipping it)")


if __name__ == "__main__":
    sys.exit(main())
