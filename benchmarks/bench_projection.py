"""Projection + binning of 10 million contact normals vs numpy.histogram2d on the same angles.

Run: .venv/bin/python benchmarks/bench_projection.py [N]
Prints the wall times and their ratios (goal: contactnet ≥ 3× faster than histogram2d).
Two comparisons: (1) contactnet's whole path from normals (angles, cells of n, one np.bincount,
the -n half added as the mirrored map) against histogram2d given the φ, θ of n and -n already computed;
(2) binning only, both given the same angles.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from contactnet.analysis.projection import angles, binning, cells, counts_map, project


def best_of(repeats: int, fn) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(n: int = 10_000_000, repeats: int = 3) -> None:
    rng = np.random.default_rng(2024)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    grid = binning(2.0)
    phi, theta = angles(normals)
    # -n's angles for histogram2d: φ+π mod 2π, π-θ
    phi_both = np.concatenate([phi, np.mod(phi + math.pi, 2 * math.pi)])
    theta_both = np.concatenate([theta, math.pi - theta])

    t_full, cmap = best_of(repeats, lambda: project(normals, bins_deg=2.0))

    def bin_only():
        return counts_map(cells(normals, grid, (phi, theta)).index, grid)

    t_bin, counts = best_of(repeats, bin_only)
    t_hist, hist = best_of(repeats, lambda: np.histogram2d(theta_both, phi_both,
                                                           bins=(grid.theta_edges, grid.phi_edges))[0])
    print(f"normals: {n:,} (each counted as n and -n: {2 * n:,} entries), 2° cells, best of {repeats}")
    print(f"contactnet project() from normals : {t_full:7.3f} s")
    print(f"contactnet binning given angles   : {t_bin:7.3f} s")
    print(f"numpy.histogram2d given angles    : {t_hist:7.3f} s")
    print(f"ratio histogram2d / project()     : {t_hist / t_full:6.2f}x  (goal >= 3x)")
    print(f"ratio histogram2d / binning only  : {t_hist / t_bin:6.2f}x")
    # Same totals; cells may differ only for angles on cell edges (histogram2d bins -n's own
    # rounded angles, contactnet mirrors n's cell).
    differing = int(np.sum(cmap.counts != hist))
    print(f"cells whose counts differ from histogram2d: {differing} of {hist.size} "
          f"(total {int(cmap.counts.sum()):,} vs {int(hist.sum()):,})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000_000)
