"""Per-frame parse time of the dump readers against numpy.loadtxt and an LPP-style reader.

Generates (in a temporary folder, deleted afterwards) a 3000-atom x 100-frame dump custom
with 15 columns, once printed with %g as LIGGGHTS does and once at full precision, and a
matching dump local of compute pair/gran/local (pos id force force_normal delta, 16
columns, ~8000 entries a frame). Prints ms per frame for:
- ours: contactnet.io.iter_atom_frames / iter_contact_frames (frames fully built, ids checked);
- loadtxt: numpy.loadtxt on each frame's rows (header lines read with readline);
- lpp: a pure-Python readline/split/float reader in the manner of LPP/Pizza.py's dump.py;
and the ratios loadtxt/ours (goal >= 5) and lpp/ours (goal > 1). CPU time per frame, best of
REPEAT interleaved runs. Last, the cost of learning the timesteps: DumpSeries.timesteps (a
header scan) against parsing every frame, as the analysis did before it asked the series.

Run: .venv/bin/python benchmarks/bench_readers.py
"""

from __future__ import annotations

import itertools
import tempfile
import time
from pathlib import Path

import numpy as np

from contactnet.io import DumpSeries, iter_atom_frames, iter_contact_frames, read_atoms

N_ATOMS, N_FRAMES, N_CONTACTS, REPEAT = 3000, 100, 8000, 3
DISTINCT_FRAMES = 5  # frames cycle through this many different bodies: enough to defeat caching
ATOM_NAMES = "id type x y z vx vy vz fx fy fz omegax omegay omegaz radius"
PAIR_KEYWORDS = "pos id force force_normal delta"


def _atom_body(rng: np.random.Generator, number: str) -> str:
    cols = [rng.permutation(N_ATOMS) + 1, rng.integers(1, 3, N_ATOMS)]
    cols += [rng.uniform(-0.05, 0.05, N_ATOMS) for _ in range(3)]
    cols += [rng.normal(0, 0.01, N_ATOMS) * 10.0 ** rng.integers(-6, 1, N_ATOMS) for _ in range(9)]
    cols.append(rng.uniform(0.001, 0.002, N_ATOMS))
    fmt = "%d %d " + " ".join([number] * 13) + " \n"
    return "".join(fmt % row for row in zip(*(c.tolist() for c in cols)))


def _contact_body(rng: np.random.Generator) -> str:
    ids = rng.integers(1, N_ATOMS + 1, (N_CONTACTS, 2))
    cols = [rng.uniform(-0.05, 0.05, N_CONTACTS) for _ in range(6)] + [ids[:, 0], ids[:, 1],
                                                                       np.zeros(N_CONTACTS, dtype=int)]
    cols += [rng.normal(0, 1e-3, N_CONTACTS) for _ in range(6)] + [rng.uniform(0, 1e-5, N_CONTACTS)]
    fmt = " ".join(["%g"] * 6 + ["%d"] * 3 + ["%g"] * 7) + " \n"
    return "".join(fmt % row for row in zip(*(c.tolist() for c in cols)))


def _write_dump(path: Path, bodies: list[str], section: str, names: str, count: int) -> None:
    item = "NUMBER OF ATOMS" if section == "ATOMS" else "NUMBER OF ENTRIES"
    with open(path, "w") as out:
        for k in range(N_FRAMES):
            out.write(f"ITEM: TIMESTEP\n{1000 * k}\nITEM: {item}\n{count}\nITEM: BOX BOUNDS mm mm mm\n"
                      f"-0.05 0.05\n-0.05 0.05\n0 0.1\nITEM: {section} {names} \n")
            out.write(bodies[k % len(bodies)])


def loadtxt_frames(path: Path):
    """numpy.loadtxt per frame: the header with readline, the rows given to loadtxt."""
    with open(path) as stream:
        while stream.readline():
            for _ in range(2):
                stream.readline()
            n = int(stream.readline())
            for _ in range(5):
                stream.readline()
            yield np.loadtxt(list(itertools.islice(stream, n)), ndmin=2)


def lpp_frames(path: Path):
    """LPP/Pizza.py dump.py style: readline, split and float() row by row into an array."""
    with open(path) as stream:
        while stream.readline():
            int(stream.readline().split()[0])
            stream.readline()
            n = int(stream.readline())
            stream.readline()
            [stream.readline().split() for _ in range(3)]
            ncol = len(stream.readline().split()) - 2
            atoms = np.zeros((n, ncol))
            for i in range(n):
                atoms[i] = [float(v) for v in stream.readline().split()]
            yield atoms


def _per_frame_ms(frames) -> float:
    # CPU time of this process: other jobs on a shared machine barely change it, wall time would.
    start = time.process_time()
    count = sum(1 for _ in frames())
    assert count == N_FRAMES, count
    return (time.process_time() - start) / count * 1e3


def _compare(label: str, ours, path: Path) -> None:
    readers = {"ours": ours, "loadtxt": lambda: loadtxt_frames(path), "lpp": lambda: lpp_frames(path)}
    best = dict.fromkeys(readers, float("inf"))
    for _ in range(REPEAT):  # interleaved, so a slow spell of the machine hits all three alike
        for name, frames in readers.items():
            best[name] = min(best[name], _per_frame_ms(frames))
    t_ours, t_loadtxt, t_lpp = best["ours"], best["loadtxt"], best["lpp"]
    size = path.stat().st_size / 2**20
    print(f"{label:38s} ({size:5.1f} MiB): ours {t_ours:6.2f} ms/frame | loadtxt {t_loadtxt:6.2f} | "
          f"lpp {t_lpp:7.2f} | loadtxt/ours {t_loadtxt / t_ours:5.2f} (goal >= 5) | "
          f"lpp/ours {t_lpp / t_ours:5.2f} (goal > 1)")


def main() -> None:
    rng = np.random.default_rng(2013)
    with tempfile.TemporaryDirectory() as folder:
        g_dump, full_dump, pairs = Path(folder, "g.txt"), Path(folder, "full.txt"), Path(folder, "pairs.txt")
        _write_dump(g_dump, [_atom_body(rng, "%g") for _ in range(DISTINCT_FRAMES)], "ATOMS", ATOM_NAMES, N_ATOMS)
        _write_dump(full_dump, [_atom_body(rng, "%r") for _ in range(DISTINCT_FRAMES)], "ATOMS", ATOM_NAMES, N_ATOMS)
        names = " ".join(f"c_pgl[{k}]" for k in range(1, 17))
        _write_dump(pairs, [_contact_body(rng) for _ in range(DISTINCT_FRAMES)], "ENTRIES", names, N_CONTACTS)
        print(f"{N_FRAMES} frames, CPU ms per frame, best of {REPEAT}; numpy {np.__version__}")
        _compare(f"dump custom {N_ATOMS} atoms x 15, %g", lambda: iter_atom_frames(g_dump), g_dump)
        _compare(f"dump custom {N_ATOMS} atoms x 15, 17 digits", lambda: iter_atom_frames(full_dump), full_dump)
        _compare(f"dump local {N_CONTACTS} entries x 16, %g",
                 lambda: iter_contact_frames(pairs, keywords=PAIR_KEYWORDS), pairs)
        start = time.process_time()
        last = read_atoms(g_dump, frame="last")
        print(f"read_atoms(frame='last') of the %g file: {1e3 * (time.process_time() - start):.1f} ms CPU "
              f"(timestep {last.timestep}, {last.n} atoms; 99 frames scanned, one parsed)")
        _compare_timesteps(g_dump)


def _compare_timesteps(path: Path) -> None:
    """Timesteps of every frame: from a header scan (DumpSeries) and by parsing each frame."""
    start = time.process_time()
    scanned = DumpSeries(path).timesteps
    t_scan = time.process_time() - start
    start = time.process_time()
    parsed = [frame.timestep for frame in iter_atom_frames(path)]
    t_parse = time.process_time() - start
    assert scanned == parsed, (scanned[:3], parsed[:3])
    print(f"timesteps of {len(scanned)} frames: DumpSeries.timesteps {1e3 * t_scan:.0f} ms CPU | parsing every "
          f"frame {1e3 * t_parse:.0f} ms | ratio {t_parse / t_scan:.1f}")


if __name__ == "__main__":
    main()
