"""Geometric contact detection for 100k particles in a random dense packing (goal < 2 s).

Run: .venv/bin/python benchmarks/bench_contact_detection.py [N]
The packing: an FCC lattice compressed by 0.1 % of the diameter, every sphere jittered by a
Gaussian of 0.5 % of the diameter, so that contacts are a random subset of the 12 lattice
neighbours with overlaps up to ~1 % d (a dense packing with some overlaps, as the brief asks).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from contactnet.analysis.contacts import detect_contacts
from contactnet.io.frames import AtomFrame

D = 0.002


def jittered_fcc(n_target: int, seed: int = 7) -> AtomFrame:
    cells = math.ceil((n_target / 4) ** (1 / 3))
    g = np.arange(2 * cells)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = pts[pts.sum(axis=1) % 2 == 0][:n_target].astype(np.float64)
    positions = pts * (D * (1 - 1e-3) / math.sqrt(2.0))
    positions += np.random.default_rng(seed).normal(scale=5e-3 * D, size=positions.shape)
    n = positions.shape[0]
    return AtomFrame(0, np.arange(1, n + 1), positions, np.full(n, D / 2))


def main(n: int = 100_000, repeats: int = 3) -> None:
    atoms = jittered_fcc(n)
    best, contacts = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        contacts = detect_contacts(atoms)
        best = min(best, time.perf_counter() - t0)
    z = 2 * contacts.n / atoms.n
    print(f"particles: {atoms.n:,}; contacts found: {contacts.n:,} (mean coordination {z:.2f}); "
          f"largest overlap {contacts.overlap.max() / D:.2%} of d")
    print(f"detect_contacts (cKDTree.query_pairs + per-pair check), best of {repeats}: {best:.3f} s "
          f"(goal < 2 s: {'met' if best < 2 else 'NOT met'})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
