"""Dump rows parsed by Python's float(): the small frames' parser, without numba.

It accepts exactly what fastparse.parse_rows accepts and gives the same float64 values: both
are float(token), which is correctly rounded (fastparse proves its rounding or calls float()).
What is accepted: `count` rows ending with '\\n' (the last one may lack it), each of `ncol`
tokens separated by any runs of space, tab, '\\r', '\\v' or '\\f' (bytes.split()'s whitespace but
the newline), every token [+-]digits[.digits][e[+-]digits] with digits on at least one side of
the point (Python's float grammar once '_', letters other than e/E and non-ASCII bytes are
refused), and finite. Anything else gives None; the readers' careful path then names the line.

Used below SMALL_TOKENS tokens, where importing and loading numba's kernels (~1 s) would cost
more than parsing in Python (see text_rows).
"""

from __future__ import annotations

import numpy as np

# Bytes a row of decimal numbers can hold. float() also takes '_', 'nan', 'inf' and non-ASCII
# digits, which fastparse refuses: a row with any byte outside this set is refused at once.
_NUMBER_BYTES = b"0123456789+-.eE \t\r\x0b\x0c\n"


def parse_rows(data: bytes, count: int, ncol: int) -> np.ndarray | None:
    """The (count, ncol) float64 table of the rows (column-major, as fastparse's), or None where
    fastparse.parse_rows gives a status other than OK."""
    if data.translate(None, _NUMBER_BYTES):
        return None
    rows = data.split(b"\n") if data else []
    if data.endswith(b"\n"):
        rows.pop()
    if len(rows) != count:
        return None
    if any(len(row.split()) != ncol for row in rows):
        return None
    tokens = data.split()
    try:
        values = np.fromiter(map(float, tokens), dtype=np.float64, count=len(tokens))
    except ValueError:  # '1.2.3', '--1', 'e5', '5e', '.': not a number
        return None
    if not np.isfinite(values).all():  # '1e999'
        return None
    return np.asfortranarray(values.reshape(count, ncol))


def column_tokens(data: bytes, count: int, ncol: int, col: int) -> list[bytes]:
    """Column col's token of every row, for rows that parse_rows accepted."""
    return data.split()[col::ncol][:count]
