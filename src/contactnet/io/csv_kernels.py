"""The compiled row formatter of io.csv_text (a module of its own, imported at first use: numba's
on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s)."""

from __future__ import annotations

import numba
import numpy as np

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
