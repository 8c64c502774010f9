"""Work split into chunks on both cores (issue 16): the same results as one chunk on one core,
pairs and rows on chunk borders included, and a signal during the threaded step still stops
the process promptly, with no thread left computing."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from contactnet.analysis import touching
from contactnet.analysis.touching import cell_grid, touching_pairs
from contactnet.io import fastparse
from contactnet.io.fastparse import OK, parse_rows
from contactnet.parallel import run_chunks

ROOT = Path(__file__).resolve().parents[1]


def _packing(n: int, seed: int, polydisperse: bool, shuffled_ids: bool):
    """A jittered FCC packing of diameter 1 (as benchmarks/bench_contact_detection.py): about
    six touching neighbours a sphere, so every chunk border is crossed by many contacts."""
    cells = math.ceil((n / 4) ** (1 / 3))
    g = np.arange(2 * cells)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = pts[pts.sum(axis=1) % 2 == 0][:n].astype(np.float64)
    rng = np.random.default_rng(seed)
    positions = pts * ((1 - 1e-3) / math.sqrt(2.0)) + rng.normal(scale=5e-3, size=pts.shape)
    radii = rng.uniform(0.45, 0.55, len(pts)) if polydisperse else np.full(len(pts), 0.5)
    ids = np.arange(1, len(pts) + 1) * 3
    if shuffled_ids:                    # ids unrelated to the place, as in a poured LIGGGHTS bed
        ids = rng.permutation(ids)
    return positions, radii, ids


def _chunk_of_each_sphere(positions, radii, ids, tol, chunks):
    grid = cell_grid(positions, radii, ids, tol)
    bounds = touching._chunk_cells(grid.cell_start, chunks)
    chunk_of_place = np.searchsorted(grid.cell_start[bounds], np.arange(len(ids)), side="right") - 1
    chunk = np.empty(len(ids), dtype=np.int64)
    chunk[grid.members] = chunk_of_place
    return chunk


@pytest.mark.parametrize("polydisperse, shuffled_ids", [(False, False), (True, False), (True, True)])
def test_chunks_on_two_threads_give_the_one_chunk_pairs_exactly(polydisperse, shuffled_ids):
    positions, radii, ids = _packing(30_000, 3, polydisperse, shuffled_ids)
    tol = 1e-6
    serial = touching_pairs(positions, radii, ids, tol, threads=1, chunks=1)
    chunks = 23                         # ~1300 spheres a chunk: thin slabs, most contacts cross
    threaded = touching_pairs(positions, radii, ids, tol, threads=2, chunks=chunks)
    for one, many in zip(serial, threaded):
        np.testing.assert_array_equal(many, one)          # same pairs, same order, same bits
    a, b = serial[0], serial[1]
    chunk = _chunk_of_each_sphere(positions, radii, ids, tol, chunks)
    across = int(np.count_nonzero(chunk[a] != chunk[b]))
    assert across > 0.05 * len(a), (across, len(a))       # the borders are well exercised
    # and the serial pairs are the definition's: every pair of the k-d tree within 2 R_max + tol
    candidates = cKDTree(positions).query_pairs(2 * radii.max() + tol, output_type="ndarray")
    i, j = candidates[:, 0], candidates[:, 1]
    keep = np.linalg.norm(positions[j] - positions[i], axis=1) <= radii[i] + radii[j] + tol
    expected = {(min(x, y), max(x, y)) for x, y in zip(ids[i[keep]].tolist(), ids[j[keep]].tolist())}
    got = set(zip(ids[a].tolist(), ids[b].tolist()))
    assert got == expected and len(a) == len(expected) and np.all(ids[a] < ids[b])


def _rows(count: int, seed: int) -> bytes:
    """count rows of 9 columns in the formats dumps use, some tokens slow (25 digits,
    subnormal) and the whitespace of hand-edited files."""
    rng = np.random.default_rng(seed)
    lines = []
    for r in range(count):
        values = rng.normal(size=7) * 10.0 ** rng.integers(-8, 8, 7)
        tokens = [str(r + 1), "1"] + ["%g" % v for v in values]
        if r % 97 == 0:
            tokens[3] = "%.25e" % values[1]                  # beyond both fast methods: float()
        if r % 101 == 0:
            tokens[4] = "%.17g" % (values[2] * 1e-310)        # subnormal: float()
        sep = "\t " if r % 13 == 0 else " "
        lines.append(sep.join(tokens) + (" \n" if r % 7 else "\r\n"))
    return "".join(lines).encode()


def test_rows_parsed_in_ranges_on_two_threads_are_the_one_range_table(monkeypatch):
    count = 4000
    data = _rows(count, 5)
    one = parse_rows(data, count, 9, threads=1, ranges=1)
    assert one.status == OK
    kernel, calls = fastparse._parse_kernel, []
    monkeypatch.setattr(fastparse, "_parse_kernel", lambda buf, rows, *args: calls.append(rows) or kernel(buf, rows, *args))
    for ranges in (2, 7, 64):
        calls.clear()
        many = parse_rows(data, count, 9, threads=2, ranges=ranges)
        assert many.status == OK
        np.testing.assert_array_equal(many.table.view(np.uint64), one.table.view(np.uint64))
        # parsed in its ranges once, not again in one range (the way irregular rows go)
        assert len(calls) == ranges and sum(calls) == count, calls
    expected = np.array([[float(t) for t in line.split()] for line in data.splitlines()])
    np.testing.assert_array_equal(one.table.view(np.uint64), expected.view(np.uint64))


@pytest.mark.parametrize("damage", ["bad token", "short row", "blank line", "row missing", "row extra"])
def test_irregular_rows_get_the_one_range_status(damage):
    count = 3000
    lines = _rows(count, 6).splitlines(keepends=True)
    if damage == "bad token":
        lines[2001] = lines[2001].replace(b" 1 ", b" 1x ", 1)
    elif damage == "short row":
        lines[1500] = b" ".join(lines[1500].split()[:-1]) + b"\n"
    elif damage == "blank line":
        lines.insert(1200, b"\n")
        lines.pop()
    elif damage == "row missing":
        lines.pop(2500)
    else:
        lines.append(lines[0])
    data = b"".join(lines)
    one = parse_rows(data, count, 9, threads=1, ranges=1)
    many = parse_rows(data, count, 9, threads=2, ranges=7)
    assert one.status != OK and (many.status, many.row, many.col, many.table) == (one.status, one.row, one.col, None)


def test_an_error_in_a_helper_thread_reaches_the_caller():
    def work(k):
        if k == 5:
            raise ValueError("chunk 5")
        return k

    assert run_chunks(lambda k: k * k, 9, threads=2) == [k * k for k in range(9)]
    with pytest.raises(ValueError, match="chunk 5"):
        run_chunks(work, 9, threads=2)


_CHILD = textwrap.dedent("""
    import sys, threading, time
    import numpy as np
    from contactnet.engines.interrupt import Interrupted, signals_interrupt
    step = sys.argv[1]

    def make(scale):
        # a call of the threaded step, `scale` times the base size
        if step == "contacts":
            from contactnet.analysis.touching import touching_pairs
            side = int(round(90 * scale ** (1 / 3)))
            g = np.arange(side, dtype=float)
            positions = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
            positions += np.random.default_rng(1).normal(scale=0.01, size=positions.shape)
            radii = np.full(len(positions), 0.5)
            ids = np.arange(len(positions))
            return lambda: touching_pairs(positions, radii, ids, 1e-6, threads=2)
        if step == "noise":
            from contactnet.analysis import measure_noise
            measure_noise.CONTACT_PART = 10_000        # parts of ~5 ms, as the other steps' chunks
            rng = np.random.default_rng(2)
            m = int(60_000 * scale)
            n = m // 3
            normals = rng.normal(size=(m, 3))
            normals /= np.linalg.norm(normals, axis=1)[:, None]
            fn = rng.exponential(1.0, m)
            tangential = rng.normal(scale=0.1, size=(m, 3))
            terms = np.einsum("ci,cj->cij", fn[:, None] * normals + tangential, normals)
            regions = {"whole": np.ones(m, bool), "bulk": rng.uniform(size=m) < 0.7}
            statistic = measure_noise._contact_statistic(regions, normals, fn, tangential, terms,
                                                         rng.integers(-1, 5, m), 5)
            i, j = rng.integers(0, n, m), rng.integers(0, n, m)
            # two blocks of 64 resamples, one per thread: without the parts, a stop waits for a block
            return lambda: measure_noise.dyadic_bootstrap(statistic, i, j, n, 128, seed=1, threads=2)
        if step == "map":
            from contactnet.analysis.projection import binning, cells
            from contactnet.analysis.resample import particle_resamples
            rng = np.random.default_rng(3)
            n = int(100_000 * scale)
            normals = rng.normal(size=(3 * n, 3))
            normals /= np.linalg.norm(normals, axis=1)[:, None]
            i, j = rng.integers(0, n, 3 * n), rng.integers(0, n, 3 * n)
            grid = binning(2.0)
            index = cells(normals, grid).index
            # 200 resamples in chunks of CHUNK_DRAWS draws (20 resamples of 100k particles)
            return lambda: particle_resamples(index, i, j, n, grid, 200, np.random.default_rng(1))
        from contactnet.io.fastparse import parse_rows
        row = b"12345 1 0.0123456 -0.0234567 0.0345678 0.00123 -0.00234 1.2e-05 0.00150 \\n"
        count = int(2_000_000 * scale)
        data = row * count
        return lambda: parse_rows(data, count, 9, threads=2)

    with signals_interrupt():
        try:
            run = make(1.0)
            run()                                      # compiled or loaded from the cache
            # the problem grows until one call takes 0.6 s or more: the latency bound of the test
            # means something only against a long call, whatever this machine's speed and load
            scale = 1.0
            while True:
                t0 = time.perf_counter()
                run()
                took = time.perf_counter() - t0
                if took > 0.6 or scale >= 16:
                    break
                scale *= min(8.0, max(1.5, 0.9 / took))
                run = make(scale)
            print("took", took, flush=True)
            while True:
                print("call", flush=True)
                run()
        except Interrupted as exc:
            # perf_counter is CLOCK_MONOTONIC, one clock for every process on Linux
            print("stopped", exc.signum, threading.active_count(), time.perf_counter(), flush=True)
            sys.exit(2)
""")


@pytest.mark.parametrize("step", ["contacts", "parse", "noise", "map"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_the_threaded_step_stops_it_promptly(step, signum):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, step], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        took = float(proc.stdout.readline().split()[1])
        assert proc.stdout.readline().strip() == "call"
        # half way into a call: in the threaded search, past the cell sort before it (one chunk
        # on one thread: ~15 % of a call on a loaded machine, more on an idle one, where the
        # search runs on both cores and the sort on one), or in the parse (the split takes ~1 %)
        time.sleep(took / 2)
        sent = time.perf_counter()
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    *_, last = out.strip().splitlines()
    # the Interrupted reached the main thread, and no helper thread was left running
    assert proc.returncode == 2 and last.split()[:3] == ["stopped", str(int(signum)), "1"], (out, err)
    latency = float(last.split()[3]) - sent         # signal sent -> threads joined, exception caught
    # Without the stop flag the helper threads take the remaining chunks (about half a call)
    # before the wait ends. With it, they end their chunk (~5 ms of work: 20k spheres or 10k
    # rows, or for the network noise the part of a pass over 10k contacts, or for the map
    # bootstrap 20 resamples of 100k particles; a few times that on a machine loaded 5x) and
    # take no other.
    assert took > 0.6, took            # a call long enough for the bound to mean something
    assert latency < took / 4, (latency, took)


def test_read_ahead_keeps_order_raises_in_place_and_stops_with_its_consumer():
    import threading

    from contactnet.parallel import read_ahead

    def items(fail_at=None):
        for k in range(50):
            if k == fail_at:
                raise ValueError(f"item {k}")
            yield k

    assert list(read_ahead(items())) == list(range(50))
    got = []
    with pytest.raises(ValueError, match="item 7"):
        for k in read_ahead(items(fail_at=7)):
            got.append(k)
    assert got == list(range(7))                        # the items before the error, then the error
    closed = []

    def endless():
        try:
            k = 0
            while True:
                yield k
                k += 1
        finally:
            closed.append(True)                         # the reader's files are closed

    source = endless()                                   # held here: only an explicit close ends it
    before = set(threading.enumerate())                  # other tests of the session may leave threads
    ahead = read_ahead(source)
    assert [next(ahead) for _ in range(3)] == [0, 1, 2]
    ahead.close()                                        # the consumer stops early
    # close() returns once the helper has closed the source and finished (it signals that last,
    # so the thread itself may take a moment more to exit): none of its threads is left running
    assert closed == [True]
    started = [t for t in threading.enumerate() if t not in before]
    for thread in started:
        thread.join(timeout=5)
    assert not [t for t in started if t.is_alive()]
