"""Projection + binning of N contact normals against numpy.histogram2d and np.bincount, like for like.

Run: .venv/bin/python benchmarks/bench_projection.py [N] [--repeats 5]

Both sides bin the SAME N entries (the angles of n): contactnet counts n's cells once and adds
the -n half as the mirrored map, and so does the histogram2d side (histogram2d of n's angles,
then the same mirror), so neither is charged for entries the other skips. Compared, each
interleaved and repeated (>= 5), min and median wall and median CPU printed with the ratios:
  (1) from normals: project() against angles() + histogram2d + mirror;
  (2) binning only, given the angles: cells + counts_map against histogram2d + mirror;
  (3) the floor: np.bincount of precomputed flat cells (the issue's goal: within 3x of it).
"""

from __future__ import annotations

import argparse

import numpy as np

from timing import interleaved, report

from contactnet.analysis.projection import angles, binning, cells, counts_map, mirror_map, project


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=10_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(2024)
    normals = rng.normal(size=(args.n, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    grid = binning(2.0)
    phi, theta = angles(normals)
    flat = cells(normals, grid, (phi, theta)).index
    size = grid.n_theta * grid.n_phi

    def histogram(phi_, theta_):
        half = np.histogram2d(theta_, phi_, bins=(grid.theta_edges, grid.phi_edges))[0]
        return half + mirror_map(half)

    def histogram_from_normals():
        return histogram(*angles(normals))

    samples, out = interleaved({
        "contactnet project() from normals": lambda: project(normals, bins_deg=2.0).counts,
        "angles + histogram2d + mirror": histogram_from_normals,
        "contactnet cells + counts_map (angles given)": lambda: counts_map(cells(normals, grid, (phi, theta)).index, grid),
        "histogram2d + mirror (angles given)": lambda: histogram(phi, theta),
        "np.bincount of flat cells (floor)": lambda: np.bincount(flat, minlength=size + 2),
    }, args.repeats)
    print(f"normals: {args.n:,}; each side bins the {args.n:,} angles of n and mirrors for -n; 2° cells")
    report("(1) from normals", {k: samples[k] for k in ("angles + histogram2d + mirror",
                                                        "contactnet project() from normals")},
           "angles + histogram2d + mirror", "goal >= 3x")
    report("(2) binning given the angles", {k: samples[k] for k in ("histogram2d + mirror (angles given)",
                                                                    "contactnet cells + counts_map (angles given)")},
           "histogram2d + mirror (angles given)")
    report("(3) against the bincount floor", {k: samples[k] for k in ("np.bincount of flat cells (floor)",
                                                                      "contactnet cells + counts_map (angles given)")},
           "np.bincount of flat cells (floor)", "goal: ratio >= 1/3 (within 3x of bincount)")
    # Same totals; cells may differ only for angles within EDGE_SNAP of a cell edge (contactnet
    # snaps them onto the edge, histogram2d does not).
    cmap, hist = out["contactnet project() from normals"], out["angles + histogram2d + mirror"]
    print(f"cells whose counts differ from histogram2d: {int(np.sum(cmap != hist))} of {hist.size} "
          f"(totals {int(cmap.sum()):,} vs {int(hist.sum()):,})")


if __name__ == "__main__":
    main()
