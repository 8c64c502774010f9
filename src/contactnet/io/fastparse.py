"""Compiled one-pass parser of dump rows: whitespace-separated decimal numbers into float64.

The text dump readers hand a frame's row bytes here. One numba loop reads each token into a
uint64 decimal mantissa and a decimal exponent, and converts it with the correctly rounded
methods that need no big integers: Clinger's fast path (mantissa <= 2**53, |exponent| <= 22:
one exact multiply or divide, itself correctly rounded) and, for longer mantissas such as
%.17g output, the Eisel-Lemire algorithm (a 128-bit multiply by a truncated power of ten,
which either proves the rounding or gives up). The rare tokens that neither settles (more
than 19 significant digits, subnormal or overflowing results, exponents beyond +-348, the
Eisel-Lemire give-ups) are recorded and converted by Python's float() afterwards, so every
value is bit-identical to float(token).

Anything irregular (a row with too few or too many tokens, a token that is not a decimal
number, a result that is not finite, more or fewer rows than announced) is reported as a
status, never raised: the reader then takes its careful path, which names the line.

numba is a dependency; when it cannot be imported, AVAILABLE is False and the readers use
pandas instead. The kernels are compiled on first use and cached on disk (cache=True).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contactnet.parallel import run_chunks

try:
    import numba
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic
except ImportError:  # pragma: no cover - exercised only on machines without numba
    numba = None

AVAILABLE = numba is not None

# Statuses of parse_rows.
OK = 0
ROW_LENGTH = 1  # a row holds fewer or more tokens than there are columns (row, col = tokens seen)
BAD_TOKEN = 2  # a token is not a decimal number, or not finite (row, col)
ROW_COUNT = 3  # the data holds fewer rows than announced (row = the first missing one) or more

_MIN_Q, _MAX_Q = -348, 347  # decimal exponents of the Eisel-Lemire power table


def _power_table() -> tuple[np.ndarray, np.ndarray]:
    """10**q for q in [_MIN_Q, _MAX_Q] as 128-bit mantissas (top bit set), rounded down."""
    hi = np.empty(_MAX_Q - _MIN_Q + 1, dtype=np.uint64)
    lo = np.empty_like(hi)
    for i, q in enumerate(range(_MIN_Q, _MAX_Q + 1)):
        if q >= 0:
            value = 10**q
            shift = 128 - value.bit_length()
            m = value << shift if shift >= 0 else value >> -shift
        else:
            divisor = 10**-q
            m = (1 << (127 + divisor.bit_length())) // divisor
            m >>= m.bit_length() - 128
        hi[i], lo[i] = m >> 64, m & (2**64 - 1)
    return hi, lo


_POW_HI, _POW_LO = _power_table()
_EXACT_POW10 = np.array([float(10**k) for k in range(23)])  # exactly representable

_U0 = np.uint64(0)
_U1 = np.uint64(1)
_U3 = np.uint64(3)
_U9 = np.uint64(9)
_U10 = np.uint64(10)
_U32 = np.uint64(32)
_U48 = np.uint64(48)
_U52 = np.uint64(52)
_U53 = np.uint64(53)
_U63 = np.uint64(63)
_MASK9 = np.uint64(0x1FF)
_MASK32 = np.uint64(0xFFFFFFFF)
_MASK52 = np.uint64((1 << 52) - 1)
_ALL_ONES = np.uint64(2**64 - 1)
_SIGN = np.uint64(1 << 63)
_TWO53 = np.uint64(1 << 53)
_DIGIT_LIMIT = np.uint64((2**64 - 1 - 9) // 10)  # mantissa*10 + digit still fits in uint64
_EXPONENT_CAP = 100_000  # saturate absurd exponents; the Python fallback then decides


@dataclass(frozen=True)
class Parsed:
    """Outcome of parse_rows: status (OK, ROW_LENGTH, BAD_TOKEN, ROW_COUNT), where it arose
    (row, col; 0-based), and the (count, ncol) table when status is OK, else None. The table
    is column-major (Fortran order): each column is a contiguous array."""

    status: int
    row: int
    col: int
    table: np.ndarray | None


if AVAILABLE:
    @intrinsic
    def _leading_zeros(typingctx, x):
        """Leading zero bits of a uint64 (64 for 0)."""
        def codegen(context, builder, sig, args):
            return builder.zext(builder.ctlz(args[0], ir.Constant(ir.IntType(1), 0)), ir.IntType(64))
        return types.int64(types.uint64), codegen

    @numba.njit(cache=True, nogil=True, inline="always")
    def _mul128(a, b):
        """The 128-bit product of two uint64, as (high, low) words."""
        a_lo, a_hi = a & _MASK32, a >> _U32
        b_lo, b_hi = b & _MASK32, b >> _U32
        p0, p1, p2, p3 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
        mid = (p0 >> _U32) + (p1 & _MASK32) + (p2 & _MASK32)
        return p3 + (p1 >> _U32) + (p2 >> _U32) + (mid >> _U32), (mid << _U32) | (p0 & _MASK32)

    @numba.njit(cache=True, nogil=True, inline="always")
    def _eisel_lemire(mantissa, q):
        """Bits of the double nearest mantissa * 10**q (mantissa > 0, q in the table), and
        whether the algorithm could prove that rounding; False also for subnormal or
        overflowing results, which the caller leaves to float(). As Go's strconv does it."""
        i = q - _MIN_Q
        clz = _leading_zeros(mantissa)
        man = mantissa << np.uint64(clz)
        exp2 = ((217706 * q) >> 16) + 64 + 1023 - clz
        x_hi, x_lo = _mul128(man, _POW_HI[i])
        if (x_hi & _MASK9) == _MASK9 and x_lo + man < man:  # low bits may carry: take 64 more
            y_hi, y_lo = _mul128(man, _POW_LO[i])
            merged_hi, merged_lo = x_hi, x_lo + y_hi
            if merged_lo < x_lo:
                merged_hi += _U1
            if (merged_hi & _MASK9) == _MASK9 and merged_lo == _ALL_ONES and y_lo + man < man:
                return False, _U0
            x_hi, x_lo = merged_hi, merged_lo
        msb = x_hi >> _U63
        bits = x_hi >> (msb + _U9)
        exp2 -= 1 - np.int64(msb)
        if x_lo == _U0 and (x_hi & _MASK9) == _U0 and (bits & _U3) == _U1:
            return False, _U0  # exactly half-way between two doubles: undecided
        bits += bits & _U1
        bits >>= _U1
        if (bits >> _U53) > _U0:
            bits >>= _U1
            exp2 += 1
        if exp2 <= 0 or exp2 >= 0x7FF:
            return False, _U0
        return True, (np.uint64(exp2) << _U52) | (bits & _MASK52)

    @numba.njit(cache=True, nogil=True, inline="always")
    def _leading_zeros_of(buf, pos):
        """Digits '0' (and a point among them) before a token's first significant digit, which
        add nothing to its mantissa."""
        zeros = 0
        while True:
            c = buf[np.uint64(pos)]
            if c == 48:
                zeros += 1
            elif c != 46:
                return zeros
            pos += 1

    @numba.njit(cache=True, nogil=True)
    def _parse_kernel(buf, count, ncol, out, out_bits, slow, row0, stride):
        """Fill out (flat, stride*ncol, column after column; out_bits is its uint64 view) from
        buf in one pass: buf holds the rows row0 .. row0 + count - 1 of the stride rows of out.

        buf must end with b'\n' (when not empty): that last newline stops every inner loop,
        which then need no bounds checks. Returns (status, row, col, n_slow): slow[:n_slow]
        holds (start, end, flat index) of the tokens left to float(), whose out entries are
        not set. Indices are cast to unsigned, which spares the negative-index wraparound
        code (~20 % faster). One loop with everything
        written out: helper functions taking buf (called or inlined) measured 1.5-2x slower,
        and an array that could grow here costs a reference count update per token, so slow
        comes with a row per value.
        """
        n = buf.shape[0]
        n_slow = 0
        pos = 0
        for row in range(count):
            if pos >= n:
                return ROW_COUNT, row, 0, 0
            col = 0
            k = row0 + row  # index in out of (row, col): column-major
            while True:
                while True:  # separators: the whitespace of bytes.split(), but newline
                    c = buf[np.uint64(pos)]
                    if c == 32 or c == 9 or c == 13 or c == 11 or c == 12:
                        pos += 1
                    else:
                        break
                if buf[np.uint64(pos)] == 10:
                    break
                if col == ncol:
                    return ROW_LENGTH, row, col + 1, 0
                start = pos
                c = buf[np.uint64(pos)]
                negative = c == 45
                pos += np.int64(negative | (c == 43))
                mantissa = _U0
                exponent = 0
                inexact = False
                digits_start = pos
                # Up to 19 digits cannot overflow the mantissa: the loops accumulate without
                # checking, and the rare longer ones are read again below with the checks.
                while True:
                    d = buf[np.uint64(pos)] - np.uint8(48)  # wraps for bytes below '0'
                    if d > 9:
                        break
                    mantissa = mantissa * _U10 + np.uint64(d)
                    pos += 1
                digits = pos - digits_start
                if buf[np.uint64(pos)] == 46:
                    pos += 1
                    fraction_start = pos
                    while True:
                        d = buf[np.uint64(pos)] - np.uint8(48)
                        if d > 9:
                            break
                        mantissa = mantissa * _U10 + np.uint64(d)
                        pos += 1
                    exponent = fraction_start - pos
                    digits -= exponent
                if digits > 19 and digits - _leading_zeros_of(buf, digits_start) > 19:
                    pos = digits_start
                    mantissa = _U0
                    exponent = 0
                    while True:
                        c = buf[np.uint64(pos)]
                        if c < 48 or c > 57:
                            break
                        if mantissa <= _DIGIT_LIMIT:
                            mantissa = mantissa * _U10 + (np.uint64(c) - _U48)
                        else:  # beyond ~19 digits: scale, and remember whether a digit was lost
                            exponent += 1
                            inexact |= c != 48
                        pos += 1
                    if buf[np.uint64(pos)] == 46:
                        pos += 1
                        while True:
                            c = buf[np.uint64(pos)]
                            if c < 48 or c > 57:
                                break
                            if mantissa <= _DIGIT_LIMIT:
                                mantissa = mantissa * _U10 + (np.uint64(c) - _U48)
                                exponent -= 1
                            else:
                                inexact |= c != 48
                            pos += 1
                if digits == 0:
                    return BAD_TOKEN, row, col, 0
                if (buf[np.uint64(pos)] | 32) == 101:
                    pos += 1
                    exp_negative = False
                    if buf[np.uint64(pos)] == 45:
                        exp_negative = True
                        pos += 1
                    elif buf[np.uint64(pos)] == 43:
                        pos += 1
                    value = 0
                    exp_digits = 0
                    while True:
                        c = buf[np.uint64(pos)]
                        if c < 48 or c > 57:
                            break
                        if value < _EXPONENT_CAP:
                            value = value * 10 + (np.int64(c) - 48)
                        exp_digits += 1
                        pos += 1
                    if exp_digits == 0:
                        return BAD_TOKEN, row, col, 0
                    exponent += -value if exp_negative else value
                c = buf[np.uint64(pos)]  # the token must end at a separator or the row's end
                if not (c == 32 or c == 10 or c == 9 or c == 13 or c == 11 or c == 12):
                    return BAD_TOKEN, row, col, 0
                done = False
                if inexact:
                    pass
                elif mantissa <= _TWO53 and -22 <= exponent <= 22:
                    # Clinger: exact operands, one correctly rounded operation (the other is
                    # by 1.0, exact), with no branch on the exponent's sign; the sign factor
                    # is exact too and keeps -0.0.
                    v = np.float64(mantissa) * _EXACT_POW10[max(exponent, 0)] / _EXACT_POW10[max(-exponent, 0)]
                    out[k] = v * (1.0 - 2.0 * negative)
                    done = True
                elif mantissa == _U0:
                    out[k] = -0.0 if negative else 0.0
                    done = True
                elif _MIN_Q <= exponent <= _MAX_Q:
                    done, bits = _eisel_lemire(mantissa, exponent)
                    if done:
                        out_bits[k] = (bits | _SIGN) if negative else bits
                if not done:
                    slow[n_slow, 0] = start
                    slow[n_slow, 1] = pos
                    slow[n_slow, 2] = k
                    n_slow += 1
                col += 1
                k += stride
            if col != ncol:
                return ROW_LENGTH, row, col, 0
            pos += 1  # past the newline (or past the end, after a last row without one)
        if pos < n:
            return ROW_COUNT, count, 0, 0
        return OK, 0, 0, n_slow

    @numba.njit(cache=True, nogil=True)
    def _column_kernel(buf, count, ncol, col):
        """Byte spans of column col's tokens in rows parse_rows accepted, and which hold an
        exponent (e or E)."""
        starts = np.empty(count, dtype=np.int64)
        ends = np.empty(count, dtype=np.int64)
        has_exponent = np.zeros(count, dtype=np.bool_)
        n = buf.shape[0]
        pos = 0
        for row in range(count):
            j = 0
            while pos < n and buf[np.uint64(pos)] != 10:
                c = buf[np.uint64(pos)]
                if c == 32 or c == 9 or c == 13 or c == 11 or c == 12:
                    pos += 1
                    continue
                start = pos
                while pos < n:
                    c = buf[np.uint64(pos)]
                    if c == 32 or c == 10 or c == 9 or c == 13 or c == 11 or c == 12:
                        break
                    if j == col and (c == 101 or c == 69):
                        has_exponent[row] = True
                    pos += 1
                if j == col:
                    starts[row] = start
                    ends[row] = pos
                j += 1
            pos += 1
        return starts, ends, has_exponent


    @numba.njit(cache=True, nogil=True)
    def newline_end(buf, start, stop, n):
        """(offset just past the n-th newline in buf[start:stop], n), or (-1, how many there are)
        if fewer. Counts in blocks of 128 bytes, which compile to vector compares, and looks at
        single bytes only in the block that holds the n-th."""
        found = 0
        pos = start
        while pos + 128 <= stop:
            block = 0
            for i in range(128):
                block += buf[np.uint64(pos + i)] == 10
            if found + block >= n:
                break
            found += block
            pos += 128
        while pos < stop:
            if buf[np.uint64(pos)] == 10:
                found += 1
                if found == n:
                    return pos + 1, found
            pos += 1
        return -1, found


def parse_rows(data: bytes, count: int, ncol: int, *, threads: int | None = None,
               ranges: int | None = None) -> Parsed:
    """Parse count rows of ncol whitespace-separated decimal numbers, values as float().

    Rows end with '\\n' (the last one may lack it); spaces, tabs and '\\r' separate tokens,
    in any number, also at the start and end of a row. Tokens are [+-]digits[.digits][e[+-]digits]
    (digits on at least one side of the point). Never raises for bad data: the status says
    what is wrong where (see the module constants). Requires AVAILABLE.

    Big frames are parsed in `ranges` byte ranges (default: one per _ROWS_PER_RANGE rows) that
    end at newlines, on `threads` threads (default: contactnet.parallel.thread_count()); each
    range parses into its own rows of the one table, so the table is the one-range parse's,
    value for value. Irregular data (a range that does not parse, rows other than announced)
    is parsed again in one range, for the status.
    """
    if not AVAILABLE:
        raise RuntimeError("contactnet.io.fastparse needs numba")
    if data and not data.endswith(b"\n"):  # only a file's last row can lack it: rare, so copy
        data += b"\n"
    buf = np.frombuffer(data, dtype=np.uint8)
    flat = np.empty(count * ncol, dtype=np.float64)
    parts = min(_MAX_RANGES, count // _ROWS_PER_RANGE) if ranges is None else max(1, int(ranges))
    slow_tokens = _parse_ranges(data, buf, count, ncol, flat, parts, threads) if parts > 1 else None
    if slow_tokens is None:
        slow = np.empty((count * ncol, 3), dtype=np.int64)  # untouched pages cost nothing
        status, row, col, n_slow = _parse_kernel(buf, count, ncol, flat, flat.view(np.uint64), slow, 0, count)
        if status != OK:
            return Parsed(int(status), int(row), int(col), None)
        slow_tokens = slow[:n_slow].tolist()
    for start, end, k in slow_tokens:  # rare: long mantissas, extreme exponents
        value = float(data[start:end])
        if not math.isfinite(value):  # 1e999 and the like
            return Parsed(BAD_TOKEN, k % count, k // count, None)
        flat[k] = value
    # Column-major: every column is contiguous, which the per-column checks and the stacking
    # of x y z and the like read several times faster than columns strided by the row.
    return Parsed(OK, 0, 0, flat.reshape(ncol, count).T)


# Rows per byte range: ~5 ms of work (so the main thread answers a signal within that), far
# above a range's hand-over (~10 µs); at most _MAX_RANGES ranges (their bounds are a Python loop).
_ROWS_PER_RANGE = 10_000
_MAX_RANGES = 1024


def _parse_ranges(data: bytes, buf: np.ndarray, count: int, ncol: int, flat: np.ndarray, parts: int,
                  threads: int | None) -> list | None:
    """Parse the rows in `parts` byte ranges on threads, into flat; the slow tokens (start, end,
    flat index) to convert with float(), or None if the rows are irregular (the caller then
    parses them in one range for the status)."""
    size = len(data)
    bounds = [0]
    for k in range(1, parts):                   # each range ends just past a newline
        cut = data.find(b"\n", max(bounds[-1], size * k // parts))
        bounds.append(size if cut < 0 else cut + 1)
    bounds.append(size)
    rows = run_chunks(lambda k: newline_end(buf, bounds[k], bounds[k + 1], size + 1)[1], parts, threads)
    if sum(rows) != count:                      # blank lines, rows other than announced
        return None
    first_row = np.concatenate([[0], np.cumsum(rows)]).tolist()
    bits = flat.view(np.uint64)

    def parse(k: int):
        slow = np.empty((rows[k] * ncol, 3), dtype=np.int64)
        status, _, _, n_slow = _parse_kernel(buf[bounds[k]:bounds[k + 1]], rows[k], ncol, flat, bits, slow,
                                             first_row[k], count)
        return status, slow[:n_slow], bounds[k]

    slow_tokens = []
    for status, slow, offset in run_chunks(parse, parts, threads):
        if status != OK:
            return None
        slow_tokens += [(start + offset, end + offset, k) for start, end, k in slow.tolist()]
    return slow_tokens


def column_tokens(data: bytes, count: int, ncol: int, col: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For rows that parse_rows accepted: the (start, end) byte offsets of every row's token in
    column col, and whether each holds an exponent. Requires AVAILABLE."""
    if not AVAILABLE:
        raise RuntimeError("contactnet.io.fastparse needs numba")
    return _column_kernel(np.frombuffer(data, dtype=np.uint8), count, ncol, col)

