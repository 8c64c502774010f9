"""XML VTK UnstructuredGrid files (.vtu) for ParaView: points, one kind of cell, point and cell
data, laid out as meshio 5.3 writes them (VTKFile version 0.1, UInt32 block headers, each
array in 32 KiB blocks compressed by zlib, header and blocks base64-encoded separately), which
meshio, VTK and ParaView read.

Why not meshio.write: importing meshio costs an analysis ~0.2 s of start-up (it loads all its
formats), and its zlib runs at the default level. Level 1 compresses particle and contact arrays
~1.9x faster (measured on 300k positions, ids and radii: 35 -> 65 MB/s) for files 0.6 % larger.
"""

from __future__ import annotations

import base64
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from contactnet.atomic import write_text_atomic

BLOCK_BYTES = 32768
ZLIB_LEVEL = 1
# VTK cell type codes (vtkCellType.h) of the cells contactnet writes
VTK_CELL_TYPES = {"vertex": 1, "line": 3, "triangle": 5}
_VTK_TYPES = {np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64",
              np.dtype(np.int8): "Int8", np.dtype(np.int16): "Int16", np.dtype(np.int32): "Int32",
              np.dtype(np.int64): "Int64", np.dtype(np.uint8): "UInt8", np.dtype(np.uint16): "UInt16",
              np.dtype(np.uint32): "UInt32", np.dtype(np.uint64): "UInt64"}


@dataclass(frozen=True)
class Grid:
    """Points (N, 3), cells (C, k) of one kind (VTK_CELL_TYPES) indexing them, and named
    arrays (N,) or (N, components) per point and (C,) or (C, components) per cell."""

    points: np.ndarray
    cell_type: str
    cells: np.ndarray
    point_data: dict[str, np.ndarray] = field(default_factory=dict)
    cell_data: dict[str, np.ndarray] = field(default_factory=dict)


def _native(data: np.ndarray) -> np.ndarray:
    data = np.asarray(data)
    if data.dtype == np.bool_:
        data = data.astype(np.uint8)          # VTK has no boolean arrays
    if data.dtype not in _VTK_TYPES:
        raise TypeError(f"a VTU array cannot hold {data.dtype}")
    if data.ndim > 2:
        raise ValueError(f"a VTU array is one value or one row per item, not {data.shape}")
    return np.ascontiguousarray(data, dtype=data.dtype.newbyteorder("="))


def encoded(data: np.ndarray) -> str:
    """The text of a compressed binary DataArray: base64 of the UInt32 header (blocks, block
    size, size of the last block, compressed size of each) and base64 of the blocks."""
    raw = _native(data).tobytes()
    blocks = [zlib.compress(raw[k:k + BLOCK_BYTES], ZLIB_LEVEL) for k in range(0, len(raw), BLOCK_BYTES)]
    # the size of the last block; VTK reads a block of BLOCK_BYTES for a 0 there, and an empty
    # array is no block at all (as VTK and meshio write them; meshio's reader cannot read one)
    last = len(raw) - (len(blocks) - 1) * BLOCK_BYTES if blocks else 0
    header = np.array([len(blocks), BLOCK_BYTES, last, *map(len, blocks)], dtype=np.uint32)
    return base64.b64encode(header.tobytes()).decode() + base64.b64encode(b"".join(blocks)).decode()


def _attribute(text: str) -> str:
    """text as a quoted XML attribute (xml.sax.saxutils.quoteattr would import urllib: ~35 ms)."""
    return '"' + text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;") + '"'


def _data_array(name: str, data: np.ndarray) -> str:
    data = _native(data)
    components = f' NumberOfComponents="{data.shape[1]}"' if data.ndim == 2 else ""
    return (f'<DataArray type="{_VTK_TYPES[data.dtype]}" Name={_attribute(name)}{components} format="binary">'
            f"{encoded(data)}</DataArray>\n")


def vtu_text(grid: Grid) -> str:
    """The whole file as text."""
    points = np.asarray(grid.points, dtype=np.float64).reshape(-1, 3)
    cells = np.asarray(grid.cells, dtype=np.int64)
    if cells.ndim != 2:
        raise ValueError(f"cells are (count, points per cell), not {cells.shape}")
    per_cell = cells.shape[1]
    if grid.cell_type not in VTK_CELL_TYPES:
        raise ValueError(f"unknown cell type {grid.cell_type!r}: one of {', '.join(VTK_CELL_TYPES)}")
    for where, arrays, count in (("point", grid.point_data, len(points)), ("cell", grid.cell_data, len(cells))):
        for name, values in arrays.items():
            if len(values) != count:
                raise ValueError(f"{where} array {name!r} has {len(values)} rows for {count} {where}s")
    order = "LittleEndian" if sys.byteorder == "little" else "BigEndian"
    parts = ['<?xml version="1.0"?>\n',
             f'<VTKFile type="UnstructuredGrid" version="0.1" byte_order="{order}" '
             'compressor="vtkZLibDataCompressor">\n<UnstructuredGrid>\n',
             f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{len(cells)}">\n<Points>\n',
             _data_array("Points", points), "</Points>\n<Cells>\n",
             _data_array("connectivity", cells.ravel()),
             _data_array("offsets", np.arange(1, len(cells) + 1, dtype=np.int64) * per_cell),
             _data_array("types", np.full(len(cells), VTK_CELL_TYPES[grid.cell_type], dtype=np.uint8)),
             "</Cells>\n"]
    for tag, arrays in (("PointData", grid.point_data), ("CellData", grid.cell_data)):
        if arrays:
            parts += [f"<{tag}>\n", *(_data_array(name, values) for name, values in arrays.items()), f"</{tag}>\n"]
    parts.append("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    return "".join(parts)


def write_vtu(path: Path, grid: Grid) -> Path:
    """Write grid to path through a temporary name (contactnet.atomic); returns the path."""
    write_text_atomic(path, vtu_text(grid))
    return Path(path)
