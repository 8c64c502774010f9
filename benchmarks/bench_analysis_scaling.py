"""The whole analysis of one frame (contacts, maps, statistics, bootstrap, every network measure;
figures and files off) at growing particle counts, and how its time grows with N.

Run: .venv/bin/python benchmarks/bench_analysis_scaling.py [N1 N2 ...]   (default 3000 30000 100000)
Frames are jittered simple-cubic lattices of touching spheres in a cuboid (each sphere has about
six contacts, as in a packing), so every measure has work to do. Each size runs `repeats` times,
interleaved with the others; the script prints min and median per size, the time per particle,
and each size's growth exponent against the smallest, log(t/t0)/log(N/N0) (1 is linear).
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from contactnet.analysis.pipeline import analyze_frames
from contactnet.analysis.stats import ContainerGeometry
from contactnet.io.frames import AtomFrame

RADIUS = 0.001


def lattice_frame(n: int, seed: int = 1) -> tuple[AtomFrame, ContainerGeometry]:
    side = round(n ** (1 / 3))
    grid = np.array([[i, j, k] for i in range(side) for j in range(side) for k in range(side)], float)
    rng = np.random.default_rng(seed)
    positions = (grid + 0.5) * (2 * RADIUS * 0.999) + rng.normal(scale=2e-6, size=grid.shape)
    half = side * RADIUS
    positions[:, :2] -= half
    frame = AtomFrame(0, np.arange(1, len(grid) + 1), positions, np.full(len(grid), RADIUS))
    return frame, ContainerGeometry.from_geometry("cuboid", half)


def main(sizes: list[int], repeats: int = 3) -> None:
    frames = {n: lattice_frame(n) for n in sizes}
    times: dict[int, list[float]] = {n: [] for n in sizes}
    for _ in range(repeats):
        for n in sizes:                      # interleaved, so that load changes hit every size
            frame, box = frames[n]
            t0 = time.perf_counter()
            result = analyze_frames(frame, None, None, container=box, bootstrap=50, figures=False,
                                    progress=lambda _m: None)
            times[n].append(time.perf_counter() - t0)
            assert result.measures is not None
    n0 = sizes[0]
    t0 = min(times[n0])
    print(f"{'N':>8} {'contacts':>9} {'min s':>8} {'median s':>9} {'µs/particle':>12} {'growth vs N0':>13}")
    for n in sizes:
        frame, box = frames[n]
        best, median = min(times[n]), statistics.median(times[n])
        growth = math.log(best / t0) / math.log(frame.n / frames[n0][0].n) if n != n0 else float("nan")
        contacts = analyze_frames(frame, None, None, container=box, bootstrap=2, figures=False,
                                  progress=lambda _m: None).contacts.n
        print(f"{frame.n:>8} {contacts:>9} {best:>8.3f} {median:>9.3f} {1e6 * best / frame.n:>12.1f} {growth:>13.2f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [3000, 30000, 100000])
