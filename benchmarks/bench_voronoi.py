"""Voronoi cell volumes of a packing in its container: voro++ through pyvoro2 (what
analysis.voronoi uses) against scipy.spatial.Voronoi (Qhull) with the walls made by mirror
images and each cell's volume from a convex hull, the do-it-yourself alternative.

Run: .venv/bin/python benchmarks/bench_voronoi.py [--repeats R] [N1 N2 ...]   (default 3 repeats, 3000 100000)
Frames are jittered simple-cubic lattices of spheres in a cuboid, and the same lattice cut to a
cylinder (pyvoro2 + the polygonal wall clipping). Each method runs `repeats` times, interleaved;
the script prints min and median, and checks that both methods give the same volumes.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull, Voronoi

from contactnet.analysis.stats import ContainerGeometry
from contactnet.analysis.voronoi import voronoi_cells

D = 0.002


def packing(n: int, seed: int = 1) -> tuple[np.ndarray, float, float]:
    """A jittered lattice of about n spheres of diameter D in a square box [-h, h]² x [0, top]."""
    side = round(n ** (1 / 3))
    grid = np.array([[i, j, k] for i in range(side) for j in range(side) for k in range(side)], float)
    rng = np.random.default_rng(seed)
    points = (grid + 0.5) * D + rng.normal(scale=0.05 * D, size=grid.shape)
    half = side * D / 2
    points[:, :2] -= half
    return points, half, side * D


def scipy_box_volumes(points: np.ndarray, half: float, top: float) -> np.ndarray:
    """Cell volumes in the box by Qhull: mirror every point in the six walls (the bisector of a
    point and its image is the wall), then a convex hull per real cell."""
    lo, hi = np.array([-half, -half, 0.0]), np.array([half, half, top])
    images = [points]
    for axis in range(3):
        for wall in (lo[axis], hi[axis]):
            mirrored = points.copy()
            mirrored[:, axis] = 2 * wall - mirrored[:, axis]
            images.append(mirrored)
    vor = Voronoi(np.concatenate(images))
    volumes = np.empty(len(points))
    for i in range(len(points)):
        region = vor.regions[vor.point_region[i]]
        volumes[i] = ConvexHull(vor.vertices[region]).volume
    return volumes


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main(sizes: list[int], repeats: int = 3) -> None:
    print(f"{'N':>8} {'method':<34} {'min s':>8} {'median s':>9} {'µs/cell':>8}")
    for n in sizes:
        points, half, top = packing(n)
        radii = np.full(len(points), D / 2)
        box = ContainerGeometry.from_geometry("cuboid", half)
        cylinder = ContainerGeometry.from_geometry("cylinder", half)
        in_cylinder = np.hypot(points[:, 0], points[:, 1]) < half - D / 2
        methods = {
            "pyvoro2, cuboid": lambda: voronoi_cells(points, radii, box, top).cell_volume,
            "scipy Voronoi + mirrors + hulls": lambda: scipy_box_volumes(points, half, top),
            "pyvoro2, cylinder (clipped)": lambda: voronoi_cells(points[in_cylinder], radii[in_cylinder],
                                                                 cylinder, top).cell_volume,
        }
        times: dict[str, list[float]] = {k: [] for k in methods}
        results = {}
        for _ in range(repeats):
            for name, fn in methods.items():        # interleaved, so that load changes hit every method
                t, results[name] = _timed(fn)
                times[name].append(t)
        same = np.allclose(results["pyvoro2, cuboid"], results["scipy Voronoi + mirrors + hulls"], rtol=1e-8)
        for name in methods:
            cells = len(results[name])
            best, median = min(times[name]), statistics.median(times[name])
            print(f"{len(points):>8} {name:<34} {best:>8.3f} {median:>9.3f} {1e6 * best / cells:>8.1f}")
        ratio = min(times["scipy Voronoi + mirrors + hulls"]) / min(times["pyvoro2, cuboid"])
        print(f"{'':>8} scipy / pyvoro2 (cuboid): {ratio:.1f}x; same volumes: {same}")
        cyl = results["pyvoro2, cylinder (clipped)"]
        print(f"{'':>8} cylinder: {len(cyl)} cells, sum / (π R² H) - 1 = "
              f"{cyl.sum() / (math.pi * half ** 2 * top) - 1:.1e}")


if __name__ == "__main__":
    args = sys.argv[1:]
    repeats = 3
    if args[:1] == ["--repeats"]:
        repeats, args = int(args[1]), args[2:]
    main([int(a) for a in args] or [3000, 100000], repeats)
