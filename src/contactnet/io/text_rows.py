"""Parsing the rows of a text dump frame into a float64 table, exactly and with located errors.

Rows are parsed in one compiled pass (fastparse: numba, values bit-identical to float();
pandas' C tokenizer where numba is missing), a small frame's by float() itself (plain_parse:
the same values and the same rows refused, without loading numba); only when that fast path meets something
irregular does a per-line pass run, to either normalise the whitespace or name the exact
line and token that is wrong.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Sequence

import numpy as np

from contactnet.errors import ContactnetError
from contactnet.io import plain_parse
from contactnet.io.fast_path import fastparse_module
from contactnet.io.problems import FIX_CORRUPT, FIX_IDS
from contactnet.io.text_scan import RawFrame

# LIGGGHTS prints with %g (6 significant digits): integers from 1e6 on come out rounded in
# exponent form, e.g. 1234567 -> 1.23457e+06.
_G_ROUNDING_START = 1e6

# Up to this many tokens a frame is parsed by plain_parse (float()), above by fastparse. Measured
# (rows of id and %.17g x y z and %g radius, loaded machine, best of 5): 5000 tokens 1.7 ms by
# float() against 0.09 ms compiled, 15 000 tokens 17 / 0.3 ms, 150 000 tokens 0.21 s / 13 ms
# (~1.3 µs a token more); but the compiled parser's first call loads numba (~1.2 s: import
# 0.35 s, first kernel 0.9 s), of which this parse's share is a sixth (six kernels on the analyze
# path): ~0.2 s, the cost of ~150 000 tokens by float(). 100 000 (20 000 rows of 5) keeps a
# margin for slower float() runs.
SMALL_TOKENS = 100_000

_FLOAT_TOKEN = re.compile(rb"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE_TOKEN = re.compile(rb"[+-]?(?:nan|inf|infinity)(?:\(.*\))?", re.IGNORECASE)


def parse_table(frame: RawFrame) -> tuple[np.ndarray, bytes]:
    """Parse a frame's rows into a (count, ncol) float64 table, and the bytes it was parsed from.

    Every row must hold exactly one finite number per header column; otherwise the error
    names the line, the column and the offending text.
    """
    ncol = len(frame.names)
    table = _fast_table(frame.data, frame.count, ncol)
    if table is not None:
        return table, frame.data
    canonical = _canonical_rows(frame)
    table = _fast_table(canonical, frame.count, ncol)
    if table is None:
        _raise_bad_value(frame, canonical)
    return table, canonical


def _read_csv(data: bytes, ncol: int, **kwargs):
    """The rows by pandas' C reader (the path without numba, and the careful one): imported here,
    as the compiled parser serves the common case and pandas costs ~0.3-1 s of start-up."""
    import pandas as pd

    # One spare column takes the empty field after LIGGGHTS's trailing space. Only empty
    # fields become NaN (keep_default_na=False), so text such as 'nan' cannot pose as one.
    return pd.read_csv(io.BytesIO(data), sep=" ", header=None, names=range(ncol + 1), index_col=False,
                       engine="c", quoting=csv.QUOTE_NONE, skip_blank_lines=False,
                       keep_default_na=False, na_values=[""], **kwargs)


def _fast_table(data: bytes, count: int, ncol: int) -> np.ndarray | None:
    """The table if the rows are count rows of ncol finite numbers, else None.

    fastparse takes any runs of spaces, tabs or carriage returns between numbers; pandas
    only single spaces (the careful path then normalises the rest).
    """
    if count == 0:
        return np.empty((0, ncol), dtype=np.float64)
    if count * ncol <= SMALL_TOKENS:
        return plain_parse.parse_rows(data, count, ncol)
    if (fastparse := fastparse_module()) is not None:
        return fastparse.parse_rows(data, count, ncol).table
    try:
        full = _read_csv(data, ncol, dtype=np.float64).to_numpy()
    except Exception:  # any tokenizer complaint only means: take the careful path
        return None
    if full.shape != (count, ncol + 1):
        return None
    table = full[:, :ncol]
    if not np.isfinite(table).all() or not np.isnan(full[:, ncol]).all():
        return None
    return table



def _canonical_rows(frame: RawFrame) -> bytes:
    """Rows re-joined with single spaces; raises on a row with the wrong number of values."""
    rows = frame.data.split(b"\n")
    if frame.data.endswith(b"\n"):
        rows.pop()
    ncol = len(frame.names)
    out = []
    for i, row in enumerate(rows):
        tokens = row.split()
        if len(tokens) != ncol:
            raise ContactnetError(
                f"the row has {len(tokens)} values, but the header names {ncol} columns "
                f"({' '.join(frame.names)})", frame.rows.where(i), fix=FIX_CORRUPT)
        out.append(b" ".join(tokens))
    return b"\n".join(out) + b"\n"


def _raise_bad_value(frame: RawFrame, canonical: bytes) -> None:
    for i, row in enumerate(canonical.split(b"\n")[:frame.count]):
        for name, token in zip(frame.names, row.split(b" ")):
            problem = token_problem(token)
            if problem:
                raise ContactnetError(f"{problem} in column '{name}'", frame.rows.where(i),
                                      fix="every value must be a finite number; " + FIX_CORRUPT)
    raise ContactnetError("the rows could not be parsed as numbers", frame.where_header(), fix=FIX_CORRUPT)


def token_problem(token: bytes) -> str | None:
    """Why a token is not a finite number ('NaN or inf ...', 'non-numeric text ...'), or None."""
    shown = token.decode("latin-1")[:40]
    if _FLOAT_TOKEN.fullmatch(token) is None:
        kind = "NaN or inf" if _NONFINITE_TOKEN.fullmatch(token) else "non-numeric text"
        return f"{kind} {shown!r}"
    if not math.isfinite(float(token)):
        return f"NaN or inf: {shown!r} overflows to inf"
    return None


def refuse_g_rounded_ids(frame: RawFrame, table: np.ndarray, canonical: bytes,
                          names: Sequence[str], id_names: frozenset[str]) -> None:
    """Refuse ids at or above 1e6 printed in exponent form: %g has rounded them."""
    for k, name in enumerate(names):
        if name not in id_names:
            continue
        big = np.flatnonzero(np.abs(table[:, k]) >= _G_ROUNDING_START)
        if big.size == 0:
            continue
        found = _first_exponent_token(canonical, len(table), len(names), k, big)
        if found is not None:
            row, text = found
            raise ContactnetError(f"ambiguous id {text!r} in column '{name}': printed "
                                  "with %g, it is rounded to 6 digits and names no atom for sure",
                                  frame.rows.where(row), fix=FIX_IDS)


def _first_exponent_token(canonical: bytes, count: int, ncol: int, k: int,
                          rows: np.ndarray) -> tuple[int, str] | None:
    """Of the given rows, the first whose column k is printed with an exponent, and its text."""
    if count * ncol <= SMALL_TOKENS:
        tokens = plain_parse.column_tokens(canonical, count, ncol, k)
        hits = [int(row) for row in rows if b"e" in tokens[row] or b"E" in tokens[row]]
        return (hits[0], tokens[hits[0]].decode("latin-1")) if hits else None
    if (fastparse := fastparse_module()) is not None:  # rows it accepted: any whitespace
        starts, ends, has_exponent = fastparse.column_tokens(canonical, count, ncol, k)
        hits = rows[has_exponent[rows]]
        if hits.size == 0:
            return None
        row = int(hits[0])
        return row, canonical[starts[row]:ends[row]].decode("latin-1")
    text = _read_csv(canonical, ncol, usecols=[k], dtype=str).iloc[:, 0].to_numpy()[rows]
    exponent = np.flatnonzero([("e" in t or "E" in t) for t in text])
    return (int(rows[exponent[0]]), text[exponent[0]]) if exponent.size else None

