"""Numeric tables as CSV text, fast: a compiled formatter and gzip members compressed on both cores.

Floats are written with 17 significant digits (trailing zeros dropped), laid out as C's %.17g
lays them out, so each reads back to the identical float64, as the %.17g text written before
did. The digits come from one 64x64-bit multiply by a power of ten (the Eisel-Lemire table of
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

import functools
import zlib
from collections import deque
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

GZIP_LEVEL = 1            # 2.6 s for 150 MB of CSV against 34 s at level 9, 7 % larger (measured)
BLOCK_ROWS = 1 << 17
_MAX_FLOAT_CHARS = 25     # -d.dddddddddddddddde-308, and its comma
_MAX_INT_CHARS = 21


@functools.cache
def _kernel():
    """The compiled row formatter (numba and fastparse's tables loaded on first use)."""
    import numba

    from contactnet.io import fastparse

    pow_hi, min_q = fastparse._POW_HI, fastparse._MIN_Q
    eisel_lemire, mul128 = fastparse._eisel_lemire, fastparse._mul128
    sign_bit, mask52 = np.uint64(1 << 63), np.uint64((1 << 52) - 1)
    low17, high17 = np.uint64(10**16), np.uint64(10**17)
    one, zero, ten = np.uint64(1), np.uint64(0), np.uint64(10)
    two53, exact = np.uint64(1 << 53), fastparse._EXACT_POW10

    @numba.njit(cache=True, nogil=True, inline="always")
    def shifted(hi, lo, s):
        """floor((hi·2^64 + lo) / 2^s) for 0 < s < 128, and bit s-1 (for rounding)."""
        if s >= 64:
            value = hi >> np.uint64(s - 64) if s > 64 else hi
        else:
            value = (hi << np.uint64(64 - s)) | (lo >> np.uint64(s))
        b = s - 1
        bit = (hi >> np.uint64(b - 64)) & one if b >= 64 else (lo >> np.uint64(b)) & one
        return value, bit

    @numba.njit(cache=True, nogil=True)
    def reads_back(mantissa, q, bits, value):
        """Whether mantissa·10^q parses to the double of `bits`: as fastparse parses, Clinger's
        exact path for short mantissas (trailing zeros dropped first), else Eisel-Lemire."""
        while mantissa % ten == zero and q < 22:
            mantissa //= ten
            q += 1
        if mantissa <= two53 and -22 <= q <= 22:
            return np.float64(mantissa) * exact[max(q, 0)] / exact[max(-q, 0)] == value
        ok, parsed = eisel_lemire(mantissa, q)
        return ok and parsed == bits

    @numba.njit(cache=True, nogil=True)
    def digits17(bits, value):
        """(D, k): 10^16 <= D < 10^17 with D·10^(k-16) reading back to the positive normal
        double of `bits`, or (0, 0) when that could not be proven."""
        exponent = np.int64((bits >> np.uint64(52)) & np.uint64(0x7FF))
        if exponent == 0:
            return zero, 0                       # subnormal: left to Python
        m2 = (bits & mask52) | (one << np.uint64(52))
        e2 = exponent - 1075
        k = np.int64(np.floor(np.log10(value)))
        for _ in range(3):                       # log10 may be one off near a power of ten
            p = 16 - k
            hi, lo = mul128(m2, pow_hi[p - min_q])
            s = 63 - e2 - ((217706 * p) >> 16)
            if s <= 0 or s >= 128:
                return zero, 0
            d, bit = shifted(hi, lo, s)
            d += bit
            if d >= high17:
                k += 1
            elif d < low17:
                k -= 1
            else:
                if reads_back(d, k - 16, bits, value):
                    return d, k
                if reads_back(d + one, k - 16, bits, value):
                    return d + one, k
                if reads_back(d - one, k - 16, bits, value):
                    return d - one, k
                return zero, 0
        return zero, 0

    @numba.njit(cache=True, nogil=True)
    def write_float(out, pos, value_bits, value, digit):
        if value != value:
            return pos                           # NaN: an empty field
        if value_bits & sign_bit:
            out[pos] = 45
            pos += 1
            value_bits &= ~sign_bit
        if value == np.inf or value == -np.inf:
            out[pos], out[pos + 1], out[pos + 2] = 105, 110, 102
            return pos + 3
        if value_bits == zero:
            out[pos] = 48
            return pos + 1
        d, k = digits17(value_bits, abs(value))
        if d == zero:
            return -1
        for i in range(16, -1, -1):
            digit[i] = np.uint8(d % np.uint64(10)) + 48
            d //= np.uint64(10)
        n = 17
        while n > 1 and digit[n - 1] == 48:
            n -= 1
        if -4 <= k < 17:                         # %g: positional
            if k < 0:
                out[pos], out[pos + 1] = 48, 46
                pos += 2
                for _ in range(-k - 1):
                    out[pos] = 48
                    pos += 1
                for i in range(n):
                    out[pos] = digit[i]
                    pos += 1
            else:
                for i in range(k + 1):
                    out[pos] = digit[i] if i < n else 48
                    pos += 1
                if n > k + 1:
                    out[pos] = 46
                    pos += 1
                    for i in range(k + 1, n):
                        out[pos] = digit[i]
                        pos += 1
            return pos
        out[pos] = digit[0]
        pos += 1
        if n > 1:
            out[pos] = 46
            pos += 1
            for i in range(1, n):
                out[pos] = digit[i]
                pos += 1
        out[pos] = 101
        out[pos + 1] = 45 if k < 0 else 43
        pos += 2
        e = -k if k < 0 else k
        if e >= 100:
            out[pos] = 48 + e // 100
            pos += 1
        out[pos], out[pos + 1] = 48 + (e // 10) % 10, 48 + e % 10
        return pos + 2

    @numba.njit(cache=True, nogil=True)
    def write_int(out, pos, value, digit):
        if value < 0:
            out[pos] = 45
            pos += 1
            value = -value
        n = 0
        while True:
            digit[n] = 48 + value % 10
            value //= 10
            n += 1
            if value == 0:
                break
        for i in range(n - 1, -1, -1):
            out[pos] = digit[i]
            pos += 1
        return pos

    @numba.njit(cache=True, nogil=True)
    def format_rows(ints, floats, float_bits, layout, start, stop, out):
        """Rows start..stop of the columns (layout: (0, i) int column i, (1, j) float column j)
        into out: (bytes written, -1), or (bytes written before row r, r) when a value of row r
        needs Python's formatting."""
        pos = 0
        digit = np.empty(24, np.uint8)           # scratch for one number's digits
        for r in range(start, stop):
            row_start = pos
            for c in range(layout.shape[0]):
                if c:
                    out[pos] = 44
                    pos += 1
                column = layout[c, 1]
                if layout[c, 0] == 0:
                    pos = write_int(out, pos, ints[column, r], digit)
                else:
                    pos = write_float(out, pos, float_bits[column, r], floats[column, r], digit)
                    if pos < 0:
                        return row_start, r
            out[pos] = 10
            pos += 1
        return pos, -1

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
