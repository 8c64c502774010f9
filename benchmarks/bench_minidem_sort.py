"""What the spatial sort (Scene.sort_from) buys the mini DEM on a settled bed: the pair loop
alone, and whole compiled steps, with the particles in the bed's order (the order they came
in: in-volume spheres are placed at random, so neighbours in space are far apart in memory)
and in cell order. One core, in-process, interleaved (timing.interleaved), min and median.

The beds are those of bench_minidem.py (the final state of a mini DEM run of its scaled case to
the settling criterion), made once and kept in --beds; each command starts from its own copy.

    .venv/bin/python benchmarks/bench_minidem_sort.py [--sizes 10000,30000] [--repeats 5] [--steps 200]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from bench_minidem import BASE_CASE, scaled_case, settled_file
from timing import interleaved, report

from contactnet.case import load_case
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.initial_state import initial_state
from contactnet.engines.minidem.scene import scene_from_case
from contactnet.engines.minidem.simulation import Simulation
from contactnet.io import read_atoms
from contactnet.physics.parameters import derive


def simulation(case, params, frame, sort_from) -> Simulation:
    sim = Simulation(dataclasses.replace(scene_from_case(case, params), sort_from=sort_from),
                     initial_state(frame, case, params.geometry))
    sim.set_up()
    return sim


def pair_loop(sim: Simulation, dt: float):
    """One pass of the compiled pair loop over the listed pairs (on copies of the history and
    forces, so that repeats do the same work)."""
    s, p = sim.state, sim.neighbors.pairs
    _, constants, buffers = sim.pair_term.compiled_arrays(s)
    shear, force, torque = p.shear.copy(), s.force.copy(), s.torque.copy()
    tangential, damping = sim.pair_term.switches()
    return lambda: kernels._pair_loop(s.x, s.v, s.omega, s.radius, p.i, p.j, *constants, shear, force, torque,
                                      sim.pair_term.limit_force, tangential, damping, dt, *buffers, False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,30000")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200, help="compiled steps per whole-step sample")
    ap.add_argument("--beds", default=str(Path.home() / ".cache" / "contactnet" / "bench_minidem"))
    args = ap.parse_args(argv)
    base = load_case(BASE_CASE)
    with tempfile.TemporaryDirectory(prefix="bench_minidem_sort_") as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            case = scaled_case(base, n)
            params = derive(case)
            frame = read_atoms(str(settled_file(case, Path(args.beds), Path(tmp))))
            sims = {order: simulation(case, params, frame, sort_from)
                    for order, sort_from in (("bed order", None), ("cell order", 0))}
            print(f"{n} spheres: {sims['bed order'].neighbors.pairs.n} listed pairs, "
                  f"{sims['bed order'].pair_term.last.i.size} contacts", flush=True)
            samples, _ = interleaved({f"pair loop, {k}": pair_loop(sim, params.timestep) for k, sim in sims.items()},
                                     args.repeats)
            report(f"  pair loop, {n} spheres", {k: dataclasses.replace(v, wall=v.cpu) for k, v in samples.items()},
                   "pair loop, bed order", "CPU seconds (the machine is shared); >1: cell order is faster")
            # whole steps: each sample advances a fresh simulation from the bed
            steps = {k: (lambda sf=sf: simulation(case, params, frame, sf).advance(args.steps))
                     for k, sf in ((f"{args.steps} steps, bed order", None), (f"{args.steps} steps, cell order", 0))}
            samples, _ = interleaved(steps, args.repeats)
            report(f"  set-up + {args.steps} steps, {n} spheres", {k: dataclasses.replace(v, wall=v.cpu)
                                                                  for k, v in samples.items()},
                   f"{args.steps} steps, bed order", "CPU seconds; >1: cell order is faster")
    return 0


if __name__ == "__main__":
    sys.exit(main())
