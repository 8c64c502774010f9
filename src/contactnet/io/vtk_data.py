"""What the VTK readers share: the intermediate VtkData, numbers parsed with their lines, and
cell lists split into point indices."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError
from contactnet.io.text_rows import token_problem

FIX_VTK = "the file is damaged or not a LIGGGHTS VTK dump; regenerate it"


@dataclass
class VtkData:
    """The parts of a VTK file the frames need.

    points: (P, 3) float64. lines: (L, 2) point indices of the LINE cells, or None if the
    file has none. point_data: (P,) or (P, k) arrays. cell_data: rows of the LINE cells.
    """

    path: Path
    points: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    lines: np.ndarray | None = None
    point_data: dict[str, np.ndarray] = field(default_factory=dict)
    cell_data: dict[str, np.ndarray] = field(default_factory=dict)



def parse_numbers(chunks: Sequence[bytes], count: int | None, where: str,
                  first_line: int | None = None) -> np.ndarray:
    """Whitespace-separated finite numbers from text chunks (lines), checked one by one on failure.

    count, when given, must match. first_line numbers the chunks for error messages.
    """
    joined = b" ".join(chunks)
    tokens = joined.split()
    if count is not None and len(tokens) != count:
        raise ContactnetError(f"expected {count} values, found {len(tokens)}", where, fix=FIX_VTK)
    try:  # numpy takes Python's float syntax, which allows '1_0'; the token check refuses it
        values = None if b"_" in joined else np.array(tokens, dtype=np.float64)
    except ValueError:
        values = None
    if values is None or not np.isfinite(values).all():
        _raise_bad_token(chunks, where, first_line)
    return values


def _raise_bad_token(chunks: Sequence[bytes], where: str, first_line: int | None) -> None:
    for i, chunk in enumerate(chunks):
        for token in chunk.split():
            if problem := token_problem(token):
                at = where if first_line is None else f"{where}, line {first_line + i}"
                raise ContactnetError(problem, at, fix="every value must be a finite number; " + FIX_VTK)
    raise ContactnetError("values could not be parsed as numbers", where, fix=FIX_VTK)



def split_cells(offsets: np.ndarray, connectivity: np.ndarray, where: str) -> np.ndarray:
    """(cells, 2) for two-point cells, (cells, 1) for vertices; other shapes are refused."""
    sizes = np.diff(offsets)
    if len(offsets) == 0 or offsets[0] != 0 or offsets[-1] != len(connectivity) or (sizes < 0).any():
        raise ContactnetError("OFFSETS do not match CONNECTIVITY", where, fix=FIX_VTK)
    if len(sizes) == 0:
        return np.empty((0, 2), dtype=np.int64)
    if (sizes != sizes[0]).any() or sizes[0] not in (1, 2):
        raise ContactnetError("cells other than single points or two-point lines are not supported",
                              where, fix="give a LIGGGHTS custom/vtk or local/gran/vtk dump")
    return connectivity.reshape(len(sizes), int(sizes[0]))


def as_rows(values: np.ndarray) -> np.ndarray:
    """(n,) or (n, k) as (n, k) (reshape(n, -1) fails when n is 0)."""
    return values[:, None] if values.ndim == 1 else values
