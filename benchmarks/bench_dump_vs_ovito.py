"""Dump reading against OVITO (the anchor): the last frame, and a full parse, of 100k-atom dumps.

Run: .venv/bin/python benchmarks/bench_dump_vs_ovito.py [--atoms 100000] [--frames 2 20] [--repeats 5]

Generates (in a temporary folder, deleted afterwards) `dump custom` files of --atoms atoms with
id type x y z vx vy vz radius printed with %g as LIGGGHTS does, one per --frames count, plus a
gzipped copy of the largest. Compared, interleaved, >= 5 repeats, min / median / ratio:
- last frame: contactnet read_atoms(path) (read from the file's end) against OVITO's
  import_file + compute(last frame), on each file: contactnet's time should not grow with
  the number of frames; and the same on the .gz (a deflate stream is read from its start);
- full parse: contactnet iter_atom_frames (every frame built) against OVITO computing every
  frame, and the raw read speed of the file (its bytes into memory), to state the parse as a
  fraction of it.
OVITO runs in the benchmark-only venv /work/benchenv, timed inside its process (start-up
excluded); without it the script prints "anchor missing".
"""

from __future__ import annotations

import argparse
import gzip
import shutil
import statistics
import tempfile
from pathlib import Path

import numpy as np

from timing import anchor_python, interleaved, ovito, report

from contactnet.io import iter_atom_frames, read_atoms

NAMES = "id type x y z vx vy vz radius"


def write_dump(path: Path, atoms: int, frames: int, seed: int = 3) -> None:
    rng = np.random.default_rng(seed)
    bodies = []
    for k in range(min(frames, 3)):                       # a few distinct bodies, cycled
        cols = [rng.permutation(atoms) + 1, rng.integers(1, 3, atoms)]
        cols += [rng.uniform(-0.05, 0.05, atoms) for _ in range(3)]
        cols += [rng.normal(0, 0.01, atoms) for _ in range(3)] + [rng.uniform(0.001, 0.002, atoms)]
        bodies.append("".join("%d %d %g %g %g %g %g %g %g \n" % row for row in zip(*(c.tolist() for c in cols))))
    with open(path, "w") as out:
        for k in range(frames):
            out.write(f"ITEM: TIMESTEP\n{1000 * k}\nITEM: NUMBER OF ATOMS\n{atoms}\nITEM: BOX BOUNDS ff ff ff\n"
                      f"-0.05 0.05\n-0.05 0.05\n-0.05 0.05\nITEM: ATOMS {NAMES} \n")
            out.write(bodies[k % len(bodies)])


def raw_read(path: Path) -> int:
    with open(path, "rb") as stream:
        return len(stream.read())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--atoms", type=int, default=100_000)
    parser.add_argument("--frames", type=int, nargs="+", default=[2, 20])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    anchor = anchor_python()
    if anchor is None:
        print("anchor missing: no /work/benchenv with OVITO; contactnet's times only")
    with tempfile.TemporaryDirectory(prefix="bench_dump_") as tmp:
        files = {}
        for frames in args.frames:
            files[frames] = Path(tmp) / f"atoms_{frames}.dump"
            write_dump(files[frames], args.atoms, frames)
        biggest = files[max(args.frames)]
        gz = biggest.with_suffix(".dump.gz")
        with open(biggest, "rb") as src, gzip.open(gz, "wb", compresslevel=6) as dst:
            shutil.copyfileobj(src, dst)
        for label, path in [(f"{f} frames", p) for f, p in files.items()] + [(f"{max(args.frames)} frames, .gz", gz)]:
            commands = {"contactnet read_atoms (last)": lambda p=path: read_atoms(p).n}
            if anchor is not None:
                commands["OVITO import_file + last frame"] = lambda p=path: ovito(anchor, "last", p)
            samples, _ = interleaved(commands, args.repeats)
            report(f"last frame of {args.atoms:,} atoms, {label} ({path.stat().st_size / 1e6:.0f} MB)", samples,
                   "OVITO import_file + last frame" if anchor else "contactnet read_atoms (last)",
                   "goal: contactnet >= 1x OVITO, flat in the number of frames")
        size = biggest.stat().st_size
        commands = {"contactnet iter_atom_frames (all)": lambda: sum(f.n for f in iter_atom_frames(biggest)),
                    "raw read of the file's bytes": lambda: raw_read(biggest)}
        if anchor is not None:
            commands["OVITO every frame"] = lambda: ovito(anchor, "all", biggest)
        samples, _ = interleaved(commands, args.repeats)
        report(f"full parse, {max(args.frames)} frames of {args.atoms:,} atoms ({size / 1e6:.0f} MB)", samples,
               "OVITO every frame" if anchor else "contactnet iter_atom_frames (all)", "goal: contactnet >= 2x OVITO")
        for name, s in samples.items():
            print(f"  {name}: {size / statistics.median(s.wall) / 1e6:.0f} MB/s (median)")
        parse, raw = (statistics.median(samples[k].wall) for k in ("contactnet iter_atom_frames (all)",
                                                                    "raw read of the file's bytes"))
        print(f"  full parse at {raw / parse * 100:.1f} % of the raw read speed")


if __name__ == "__main__":
    main()
