"""The whole analysis of one frame, step by step, at growing particle counts: time and memory of
each step, and how they grow with N (1 is linear).

Run: .venv/bin/python benchmarks/bench_analysis_scaling.py [N1 N2 ...] [--million] [--repeats 5]
     [--large-repeats 3] [--large-from 1000000]
(default 3000 30000 300000; --million adds 1 000 000: tens of minutes on the shared machine, so
sizes from --large-from on are timed --large-repeats times, the others --repeats, at least 5; the
header of each size says how many rounds its figures come from)

Frames are jittered simple-cubic lattices of touching spheres in a cuboid (each sphere has about
six contacts, as in a packing), so every measure has work to do. After a warm-up on 1000
particles (compilation), each round runs, for every size in turn (interleaved, so that load
changes hit every size), the steps analyze_frames runs,
timed one by one (contacts, projection, coordination, packing profile, fabric and θ profile,
bootstrap of the map (200 resamples), bond order, Voronoi cells and their summary, the network
measures without their noise (which include bond order, not Voronoi) and with the noise of 200
resamples; "network noise" is the difference of the last two, round by round), then
analyze_frames itself with --voronoi off, writing every output but the figures (maps.npz,
summary.json, contacts.csv.gz, particles.vtu, contacts.vtu, container.vtu): each Voronoi is
timed once per round (at 1 M it takes minutes), and an analysis with it takes about the sum of
the two, as printed. Printed:
min and median of each step per size, the growth exponent of each step against the smallest
size, log(t/t0)/log(N/N0), and each step's peak of numpy memory (tracemalloc; what numba
allocates inside its kernels is not traced) and its growth exponent. Goal: 1 M under 15 s.
"""

from __future__ import annotations

import argparse
import math
import signal
import statistics
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from contactnet.analysis.contacts import build_contacts
from contactnet.analysis.measures import DEFAULT_WALL_LAYER_IN_DIAMETERS
from contactnet.analysis.order import NEIGHBOUR_CUTOFF_IN_DIAMETERS, bond_order, neighbours_within
from contactnet.analysis.pipeline import analyze_frames, frame_measures
from contactnet.analysis.projection import angles, binning, cells, project
from contactnet.analysis.stats import (ContactOwners, ContainerGeometry, bootstrap_noise, coordination, fabric,
                                       packing_profile, theta_profile)
from contactnet.analysis.voronoi import voronoi_summary
from contactnet.io.frames import AtomFrame

RADIUS = 0.001
RESAMPLES = 200


def lattice_frame(n: int, seed: int = 1) -> tuple[AtomFrame, ContainerGeometry]:
    side = round(n ** (1 / 3))
    g = np.arange(side, dtype=float)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    positions = (grid + 0.5) * (2 * RADIUS * 0.999) + rng.normal(scale=2e-6, size=grid.shape)
    half = side * RADIUS
    positions[:, :2] -= half
    frame = AtomFrame(0, np.arange(1, len(grid) + 1), positions, np.full(len(grid), RADIUS))
    return frame, ContainerGeometry.from_geometry("cuboid", half)


def steps(frame: AtomFrame, box: ContainerGeometry, out: Path) -> list[tuple[str, object]]:
    """The steps of analyze_frames as (name, callable), each using the results before it."""
    state: dict = {}

    def contacts():
        state["c"] = build_contacts(frame, None)

    def projection():
        c = state["c"]
        phi, theta = angles(c.normal)
        state["cells"] = cells(c.normal, binning(2.0), (phi, theta))
        state["map"] = project(c.normal, None, grid_cells=state["cells"])

    def bootstrap():
        c = state["c"]
        bootstrap_noise(state["cells"], RESAMPLES, 1, ContactOwners(c.index_i, c.index_j, frame.n))

    def order():
        bond_order(frame.n, *neighbours_within(frame.positions, NEIGHBOUR_CUTOFF_IN_DIAMETERS * 2 * RADIUS))

    def voronoi():
        top = float(np.max(frame.positions[:, 2] + frame.radii))
        voronoi_summary(frame.positions, frame.radii, box, top, DEFAULT_WALL_LAYER_IN_DIAMETERS * 2 * RADIUS)

    return [("contacts", contacts), ("projection", projection),
            ("coordination", lambda: coordination(state["c"], frame.n)),
            ("packing profile", lambda: packing_profile(frame, box)),
            ("fabric + θ profile", lambda: (fabric(state["c"].normal),
                                            theta_profile(state["map"].probability, binning(2.0)))),
            (f"map bootstrap ({RESAMPLES})", bootstrap),
            ("bond order q4 q6 w4 w6", order),
            ("Voronoi", voronoi),
            ("network measures, no noise", lambda: frame_measures(frame, None, state["c"], box, voronoi=False)),
            (f"network measures + noise ({RESAMPLES})",
             lambda: frame_measures(frame, None, state["c"], box, RESAMPLES, 1, voronoi=False)),
            (ANALYZE, lambda: analyze_frames(
                frame, None, out, container=box, bootstrap=RESAMPLES, figures=False, progress=lambda _m: None,
                voronoi="off"))]


ANALYZE = "analyze_frames, all but Voronoi"
NOISE = f"network noise ({RESAMPLES}) = difference"
MILLION = 1_000_000


def _stop(_signal, _frame) -> None:
    raise KeyboardInterrupt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[3000, 30000, 300000])
    parser.add_argument("--million", action="store_true", help="add 1 000 000 particles")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--large-repeats", type=int, default=3,
                        help="timed rounds of sizes >= --large-from (3 or more for a figure; 1 is one measurement)")
    parser.add_argument("--large-from", type=int, default=MILLION)
    args = parser.parse_args()
    sizes = args.sizes + ([MILLION] if args.million else [])
    repeats = {n: max(args.large_repeats, 1) if n >= args.large_from else max(args.repeats, 5) for n in sizes}
    warm, warm_box = lattice_frame(1000)
    with tempfile.TemporaryDirectory(prefix="bench_scaling_warm_") as tmp:
        for _name, step in steps(warm, warm_box, Path(tmp)):    # compilation and imports, the same at every size
            step()
    frames = {n: lattice_frame(n) for n in sizes}
    times: dict[int, dict[str, list[float]]] = {n: {} for n in sizes}
    memory: dict[int, dict[str, int]] = {n: {} for n in sizes}
    timed_rounds = max(repeats.values())
    signal.signal(signal.SIGTERM, _stop)     # kill PID: the same as Ctrl-C (a background job ignores SIGINT)
    try:
        with tempfile.TemporaryDirectory(prefix="bench_scaling_") as tmp:
            # one timed round of every size, the memory round (tracemalloc slows Python), then
            # the other timed rounds: a run stopped early (Ctrl-C, kill) still prints what it timed
            for round_ in [0, "memory", *range(1, timed_rounds)]:
                for n in sizes:
                    if round_ != "memory" and round_ >= repeats[n]:
                        continue
                    frame, box = frames[n]
                    for name, step in steps(frame, box, Path(tmp) / str(n)):
                        trace = round_ == "memory"
                        if trace:
                            tracemalloc.start()
                        t0 = time.perf_counter()
                        step()
                        elapsed = time.perf_counter() - t0
                        if trace:
                            memory[n][name] = tracemalloc.get_traced_memory()[1]
                            tracemalloc.stop()
                        else:
                            times[n].setdefault(name, []).append(elapsed)
                        print(f"  N={n} round {round_} {name}: {elapsed:.3f} s"
                              + (f", peak {memory[n][name] / 1e6:.1f} MB" if trace else ""), flush=True)
                print(f"round {round_} done ({time.strftime('%H:%M:%S')})", flush=True)
    except KeyboardInterrupt:
        tracemalloc.stop()
        print("stopped: the table holds the rounds finished so far", flush=True)
        sizes = [n for n in sizes if times[n].get(ANALYZE)]
        for n in sizes:      # whole rounds only
            rounds = len(times[n][ANALYZE])
            times[n] = {k: v[:rounds] for k, v in times[n].items()}
    for n in sizes:
        with_noise, without = times[n][f"network measures + noise ({RESAMPLES})"], times[n]["network measures, no noise"]
        times[n][NOISE] = [a - b for a, b in zip(with_noise, without)]
    n0 = sizes[0]
    names = list(times[n0])
    for n in sizes:
        print(f"\nN = {frames[n][0].n:,}, {len(times[n][ANALYZE])} timed rounds")
        print(f"  {'step':<40} {'min s':>8} {'median s':>9} {'time growth':>11} {'peak MB':>8} {'mem growth':>10}")
        ratio = math.log(frames[n][0].n / frames[n0][0].n)
        for name in names:
            best, median = min(times[n][name]), statistics.median(times[n][name])
            growth = math.log(max(best, 1e-9) / max(min(times[n0][name]), 1e-9)) / ratio if n != n0 else float("nan")
            line = f"  {name:<40} {best:>8.3f} {median:>9.3f} {growth:>11.2f}"
            if name in memory[n] and name in memory[n0]:
                mem = memory[n][name] / 1e6
                mem_growth = (math.log(memory[n][name] / max(memory[n0][name], 1)) / ratio
                              if n != n0 else float("nan"))
                line += f" {mem:>8.1f} {mem_growth:>10.2f}"
            print(line)
        total, cells = statistics.median(times[n][ANALYZE]), statistics.median(times[n]["Voronoi"])
        print(f"  every output but figures: median {total:.1f} s without Voronoi, about {total + cells:.1f} s "
              f"with it (+ the Voronoi step's median){' (goal < 15 s)' if n >= MILLION else ''}")


if __name__ == "__main__":
    main()
