"""OVITO as the anchor of the benchmarks: run by the benchmark-only venv's python (/work/benchenv,
`pip install ovito`), never imported by contactnet. Each call times one operation inside the
process (OVITO's start-up excluded, as contactnet's is excluded on the other side) and prints
one JSON line: {"wall": s, "cpu": s, "count": n}.

    python ovito_anchor.py bonds POSITIONS.npz CUTOFF   # CreateBondsModifier, uniform cut-off
    python ovito_anchor.py last DUMP                    # import_file + the last frame's particles
    python ovito_anchor.py all DUMP                     # import_file + every frame's particles
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def _timed(fn):
    cpu0, t0 = time.process_time(), time.perf_counter()
    count = fn()
    return {"wall": time.perf_counter() - t0, "cpu": time.process_time() - cpu0, "count": int(count)}


def bonds(npz: str, cutoff: float) -> dict:
    from ovito.data import DataCollection
    from ovito.modifiers import CreateBondsModifier

    arrays = np.load(npz)
    positions, radii = arrays["positions"], arrays["radii"]
    lo, hi = positions.min(axis=0) - 1e-9, positions.max(axis=0) + 1e-9
    data = DataCollection()
    cell = np.zeros((3, 4))
    cell[:, :3] = np.diag(hi - lo)
    cell[:, 3] = lo
    data.create_cell(cell, pbc=(False, False, False))
    particles = data.create_particles(count=len(positions))
    particles.create_property("Position", data=positions)
    particles.create_property("Radius", data=radii)

    def run():
        data.apply(CreateBondsModifier(cutoff=cutoff))
        return data.particles.bonds.count
    return _timed(run)


def frames(path: str, which: str) -> dict:
    from ovito.io import import_file

    def run():
        pipeline = import_file(path)
        n = pipeline.source.num_frames
        picks = [n - 1] if which == "last" else range(n)
        count = 0
        for k in picks:
            count += pipeline.compute(k).particles.count
        return count
    return _timed(run)


if __name__ == "__main__":
    op = sys.argv[1]
    result = bonds(sys.argv[2], float(sys.argv[3])) if op == "bonds" else frames(sys.argv[2], op)
    print(json.dumps(result))
