"""Peak memory and time of read_atoms(frame='last') on a ~1 GB multi-frame dump custom.

Writes one 20000-atom frame (15 columns, %g as LIGGGHTS prints) and repeats it with a
changing TIMESTEP until the file reaches TARGET bytes, in a temporary folder that is
deleted afterwards. The read runs in a fresh subprocess, whose peak RSS
(resource.getrusage ru_maxrss) is compared with its RSS after the imports: the delta is
what reading costs. Goal: peak delta < 300 MB. Also streams every frame with
iter_atom_frames and reports that peak, to show that iteration holds one frame at a time.

Run: .venv/bin/python benchmarks/bench_stream_memory.py [target_MB]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N_ATOMS = 20_000
TARGET = int(float(sys.argv[1]) * 2**20) if len(sys.argv) > 1 else 2**30

CHILD = r"""
import json, resource, sys, time
from contactnet.io import iter_atom_frames, read_atoms

def rss_kb():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))

path, mode = sys.argv[1], sys.argv[2]
before = rss_kb()
start = time.perf_counter()
if mode == "last":
    frame = read_atoms(path, frame="last")
    info = {"timestep": frame.timestep, "n": frame.n}
else:
    count = 0
    for frame in iter_atom_frames(path):
        count += 1
    info = {"frames": count}
info["seconds"] = time.perf_counter() - start
info["peak_delta_mb"] = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
print(json.dumps(info))
"""


def _frame_body(rng: np.random.Generator) -> bytes:
    cols = [rng.permutation(N_ATOMS) + 1, rng.integers(1, 3, N_ATOMS)]
    cols += [rng.uniform(-0.05, 0.05, N_ATOMS) for _ in range(3)]
    cols += [rng.normal(0, 0.01, N_ATOMS) for _ in range(9)] + [rng.uniform(0.001, 0.002, N_ATOMS)]
    fmt = "%d %d " + " ".join(["%g"] * 13) + " \n"
    return "".join(fmt % row for row in zip(*(c.tolist() for c in cols))).encode()


def _write_big_dump(path: Path) -> int:
    body = _frame_body(np.random.default_rng(0))
    names = "id type x y z vx vy vz fx fy fz omegax omegay omegaz radius"
    frames = 0
    with open(path, "wb") as out:
        while out.tell() < TARGET:
            out.write(f"ITEM: TIMESTEP\n{1000 * frames}\nITEM: NUMBER OF ATOMS\n{N_ATOMS}\n"
                      f"ITEM: BOX BOUNDS mm mm mm\n-0.05 0.05\n-0.05 0.05\n0 0.1\nITEM: ATOMS {names} \n".encode())
            out.write(body)
            frames += 1
    return frames


def _measure(path: Path, mode: str) -> dict:
    result = subprocess.run([sys.executable, "-c", CHILD, str(path), mode], capture_output=True, text=True,
                            check=True)
    return json.loads(result.stdout)


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder, "big_dump.txt")
        start = time.perf_counter()
        frames = _write_big_dump(path)
        size = path.stat().st_size
        print(f"generated {size / 2**20:.0f} MiB, {frames} frames of {N_ATOMS} atoms "
              f"in {time.perf_counter() - start:.1f} s")
        last = _measure(path, "last")
        print(f"read_atoms(frame='last'): timestep {last['timestep']}, {last['n']} atoms, "
              f"{last['seconds']:.2f} s ({size / 2**20 / last['seconds']:.0f} MiB/s), "
              f"peak RSS delta {last['peak_delta_mb']:.0f} MB (goal < 300 MB)")
        every = _measure(path, "iter")
        print(f"iter_atom_frames over all {every['frames']} frames: {every['seconds']:.1f} s "
              f"({1e3 * every['seconds'] / every['frames']:.1f} ms/frame), "
              f"peak RSS delta {every['peak_delta_mb']:.0f} MB")
    print(f"temporary dump deleted: {not path.exists()}")


if __name__ == "__main__":
    main()
