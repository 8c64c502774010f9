"""Numeric tables as CSV text, fast: a compiled formatter and gzip members compressed on both cores.

Floats are written with 17 significant digits (trailing zeros dropped), laid out as C's %.17g
lays them out, so each reads back to the identical float64, as the %.17g text written before
did. Small tables (SMALL_ROWS) are written by %.17g itself, without loading numba: the same
text but where the compiled digits are a neighbour of the correctly rounded ones that reads back
the same (none of the 52 000 values of a 5807-contact table, 0.5 % of random doubles of every
magnitude, mostly beyond 1e±100): the values read back identical either way. The digits come from one 64x64-bit multiply by a power of ten (the Eisel-Lemire table of
fastparse); the candidate and its neighbours are checked by parsing them back (Eisel-Lemire
again), so a written value is never one that reads back different. The rare values that check
cannot settle (subnormals, exact ties) send their block of rows to Python's own %r formatting.
NaN is an empty field and ±inf 'inf'/'-inf', as pandas writes and reads them; integers are
plain digits.

The rows are formatted and compressed in blocks: each block is its own gzip member (a gzip
file may hold several in a row; gzip, zcat, pandas and numpy read them as one stream), so the
two cores format and compress different blocks at once (numba and zlib release the GIL).
"""

from __future__ import annotations

import zlib
from collections import deque
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

# Tables of up to this many rows are formatted by Python's %.17g (_printf_rows), larger ones by
# the compiled formatter. Measured (the 9 columns of contacts.csv.gz, 5807 rows, loaded machine,
# best of 5; compiled after numba is loaded): 45 ms by Python, 8 ms compiled (7.8 against 1.4 µs
# a row). The compiled formatter's first call loads numba (~1.2 s); this writer's share, a
# sixth (~0.2 s), is Python's extra at ~31 000 rows.
SMALL_ROWS = 30_000
GZIP_LEVEL = 1            # 2.6 s for 150 MB of CSV against 34 s at level 9, 7 % larger (measured)
BLOCK_ROWS = 1 << 17
_MAX_FLOAT_CHARS = 25     # -d.dddddddddddddddde-308, and its comma
_MAX_INT_CHARS = 21


def _kernel():
    """The compiled row formatter (numba and fastparse's tables loaded at first use)."""
    from contactnet.io.csv_kernels import format_rows
    return format_rows


def _python_rows(columns: Sequence[np.ndarray], start: int, stop: int) -> bytes:
    """The same text by Python's formatting (%r is the shortest repr that reads back identical)."""
    def text(value) -> str:
        if isinstance(value, int):
            return str(value)
        return "" if value != value else ("inf" if value == float("inf") else "-inf" if value == -float("inf")
                                          else repr(value))
    lists = [np.asarray(c[start:stop]).tolist() for c in columns]
    return "".join(",".join(map(text, row)) + "\n" for row in zip(*lists)).encode("ascii")


def _printf_rows(columns: Sequence[np.ndarray], start: int, stop: int) -> bytes:
    """The rows by C's %.17g (Python's, correctly rounded) and %d: the layout and number format
    of the compiled formatter (NaN an empty field, ±inf 'inf'/'-inf'), each value reading back
    identical. The digits are the correctly rounded 17; the compiled formatter may write a
    neighbour that reads back the same, so the two texts can differ in a last digit."""
    def text(values: list, integer: bool) -> list[str]:
        if integer:
            return [str(v) for v in values]
        return ["" if v != v else "%.17g" % v for v in values]
    lists = [text(np.asarray(c[start:stop]).tolist(), np.issubdtype(np.asarray(c).dtype, np.integer))
             for c in columns]
    return "".join(",".join(row) + "\n" for row in zip(*lists)).encode("ascii")


class _Table:
    """Columns split into an int64 and a float64 block, each column contiguous, for the kernel."""

    def __init__(self, columns: Sequence[np.ndarray]):
        self.columns = [np.asarray(c) for c in columns]
        self.n = len(self.columns[0]) if self.columns else 0
        is_int = [np.issubdtype(c.dtype, np.integer) for c in self.columns]
        self.ints = self._block([c for c, i in zip(self.columns, is_int) if i], np.int64)
        self.floats = self._block([c for c, i in zip(self.columns, is_int) if not i], np.float64)
        counters = {True: 0, False: 0}
        layout = []
        for integer in is_int:
            layout.append((0 if integer else 1, counters[integer]))
            counters[integer] += 1
        self.layout = np.array(layout, dtype=np.int64).reshape(-1, 2)
        self.row_bytes = sum(_MAX_INT_CHARS if i else _MAX_FLOAT_CHARS for i in is_int) + 1

    def _block(self, columns: list[np.ndarray], dtype) -> np.ndarray:
        """(len(columns), n) contiguous, also for no columns or no rows."""
        return np.stack(columns).astype(dtype, copy=False) if columns else np.zeros((0, self.n), dtype)

    def rows(self, start: int, stop: int) -> bytes:
        """Rows start..stop as CSV bytes, each ending in a newline."""
        if self.n <= SMALL_ROWS:
            return _printf_rows(self.columns, start, stop)
        out = np.empty((stop - start) * self.row_bytes, dtype=np.uint8)
        pieces = []
        while start < stop:
            written, failed = _kernel()(self.ints, self.floats, self.floats.view(np.uint64), self.layout,
                                        start, stop, out)
            pieces.append(out[:written].tobytes())
            if failed < 0:
                break
            pieces.append(_python_rows(self.columns, failed, failed + 1))   # rare: one row by Python
            start = failed + 1
        return b"".join(pieces)


def format_csv_rows(columns: Sequence[np.ndarray], start: int = 0, stop: int | None = None) -> bytes:
    """Rows of equal-length numeric columns as CSV text (see the module doc for the number format)."""
    table = _Table(columns)
    return table.rows(start, table.n if stop is None else stop)


def _gzip_member(data: bytes, level: int) -> bytes:
    packer = zlib.compressobj(level, zlib.DEFLATED, 31)     # wbits 31: a gzip header and trailer
    return packer.compress(data) + packer.flush()


def write_csv_gz(path: Path, header: str, columns: Sequence[np.ndarray], level: int = GZIP_LEVEL,
                 block_rows: int = BLOCK_ROWS, workers: int = 2) -> None:
    """Write `header` (its lines, each ending in a newline) then the rows of `columns` to a gzip file
    of one member per block of rows, blocks formatted and compressed on `workers` threads."""
    table = _Table(columns)
    starts = range(0, table.n, block_rows)

    def block(start: int) -> bytes:
        return _gzip_member(table.rows(start, min(start + block_rows, table.n)), level)

    with open(path, "wb") as out, ThreadPoolExecutor(max(1, workers)) as pool:
        out.write(_gzip_member(header.encode("utf-8"), level))
        in_flight: deque = deque()
        for start in starts:                    # a window of blocks: memory holds a few, in order
            in_flight.append(pool.submit(block, start))
            if len(in_flight) > 2 * workers:
                out.write(in_flight.popleft().result())
        while in_flight:
            out.write(in_flight.popleft().result())
