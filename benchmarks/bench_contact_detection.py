"""Geometric contact detection against OVITO's CreateBonds (the anchor), at 100k and 1 M particles.

Run: .venv/bin/python benchmarks/bench_contact_detection.py [N ...] [--repeats 5]   (default 100000 1000000)

Two packings per size: monodisperse (an FCC lattice compressed by 0.1 % of the diameter, every
sphere jittered by a Gaussian of 0.5 % of d: contacts are a random subset of the 12 lattice
neighbours, overlaps up to ~1 % d) and polydisperse (the same lattice, radii uniform in
[0.45, 0.55] d, so about half the lattice neighbours touch). contactnet's
detect_contacts (radius-aware: |xj - xi| <= Ri + Rj + tol, forces off) is timed against
OVITO's CreateBondsModifier with one uniform cut-off 2 R_max + tol (OVITO's fastest mode; it
finds a superset for polydisperse spheres, which flatters OVITO), and cKDTree.query_pairs at
the same cut-off. Interleaved, >= 5 repeats, min / median / ratio printed. OVITO runs in the
benchmark-only venv /work/benchenv (timed inside its process, its start-up excluded); without
it the script prints "anchor missing".
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from timing import anchor_python, interleaved, ovito, report

from contactnet.analysis.contacts import DEFAULT_RELATIVE_TOLERANCE, detect_contacts
from contactnet.io.frames import AtomFrame

D = 0.002


def jittered_fcc(n_target: int, seed: int = 7, polydisperse: bool = False) -> AtomFrame:
    cells = math.ceil((n_target / 4) ** (1 / 3))
    g = np.arange(2 * cells)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = pts[pts.sum(axis=1) % 2 == 0][:n_target].astype(np.float64)
    rng = np.random.default_rng(seed)
    positions = pts * (D * (1 - 1e-3) / math.sqrt(2.0))
    positions += rng.normal(scale=5e-3 * D, size=positions.shape)
    n = positions.shape[0]
    radii = rng.uniform(0.45 * D, 0.55 * D, n) if polydisperse else np.full(n, D / 2)
    return AtomFrame(0, np.arange(1, n + 1), positions, radii)


def measure(n: int, polydisperse: bool, repeats: int, anchor: Path | None, work: Path) -> None:
    atoms = jittered_fcc(n, polydisperse=polydisperse)
    tol = DEFAULT_RELATIVE_TOLERANCE * 2.0 * float(np.mean(atoms.radii))
    cutoff = 2.0 * float(atoms.radii.max()) + tol
    commands = {"contactnet detect_contacts": lambda: detect_contacts(atoms).n,
                "cKDTree.query_pairs (cut-off only)":
                    lambda: len(cKDTree(atoms.positions).query_pairs(cutoff, output_type="ndarray"))}
    if anchor is not None:
        npz = work / f"positions_{n}_{polydisperse}.npz"
        np.savez(npz, positions=atoms.positions, radii=atoms.radii)
        commands["OVITO CreateBonds (cut-off only)"] = lambda: ovito(anchor, "bonds", npz, cutoff)
    samples, counts = interleaved(commands, repeats)
    kind = "polydisperse" if polydisperse else "monodisperse"
    print(f"{atoms.n:,} particles, {kind}: contacts {counts['contactnet detect_contacts']:,}, "
          f"pairs within the cut-off {counts['cKDTree.query_pairs (cut-off only)']:,}"
          + (f", OVITO bonds {counts['OVITO CreateBonds (cut-off only)']:,}" if anchor else " (anchor missing)"))
    reference = "OVITO CreateBonds (cut-off only)" if anchor else "cKDTree.query_pairs (cut-off only)"
    report(f"contacts from positions, {atoms.n:,} {kind}", samples, reference, "goal: contactnet >= 1x OVITO")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[100_000, 1_000_000])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    anchor = anchor_python()
    if anchor is None:
        print("anchor missing: no /work/benchenv with OVITO (python3 -m venv /work/benchenv && "
              "/work/benchenv/bin/pip install ovito); cKDTree is the reference")
    with tempfile.TemporaryDirectory(prefix="bench_contacts_") as tmp:
        for n in args.sizes:
            for polydisperse in (False, True):
                measure(n, polydisperse, args.repeats, anchor, Path(tmp))


if __name__ == "__main__":
    main()
