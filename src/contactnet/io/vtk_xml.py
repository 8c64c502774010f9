"""XML VTK files: `.vtu` through meshio (its per-format reader, since meshio.read calls
sys.exit on failure) and `.vtp` (PolyData, which meshio 5.3 cannot read) through a small
ElementTree reader, ASCII only."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError
from contactnet.io.compression import is_gzip, read_all
from contactnet.io.problems import TruncatedFrame
from contactnet.io.vtk_data import FIX_VTK, VtkData, as_rows, parse_numbers, split_cells


_POINT_DATA_BLOCK = re.compile(rb"<PointData\b[^>]*>(.*?)</PointData>", re.DOTALL)
_ARRAY_NAME = re.compile(rb"<DataArray\b[^>]*\bName=\"([^\"]*)\"")


def _xml_error(exc: Exception, path: Path) -> ContactnetError:
    text = str(exc)
    if "no element found" in text or "unclosed token" in text:
        return TruncatedFrame(f"the XML ends early ({text})", str(path), at_end=True)
    return ContactnetError(f"cannot read the XML VTK file: {text}", str(path), fix=FIX_VTK)


def read_vtu(path: Path) -> VtkData:
    """Read an XML UnstructuredGrid with meshio (ASCII, binary or compressed)."""
    import meshio  # imported here: only .vtu needs it, and it is slow to import

    if _is_gzipped(path):
        raise ContactnetError("gzipped .vtu is not supported", str(path), fix="gunzip the file first")
    try:
        mesh = meshio.vtu.read(str(path))
    except Exception as exc:  # meshio raises many types (ReadError, KeyError, ValueError) on bad input
        if (empty := _empty_vtu(path)) is not None:  # meshio fails on a file without points
            return empty
        if not _ends_like_vtk_xml(path):  # meshio hides the XML error, so look at the end ourselves
            raise TruncatedFrame("the XML ends early (no closing </VTKFile>)", str(path), at_end=True) from exc
        raise ContactnetError(f"meshio cannot read the file: {exc or type(exc).__name__}", str(path),
                              fix=FIX_VTK) from exc
    skipped = [name for name in _point_array_names(path) if name not in mesh.point_data]
    if skipped:  # meshio only warns about a point-data array that does not fit, and drops it
        raise ContactnetError(f"point data array '{skipped[0]}' does not fit its NumberOfComponents", str(path),
                              fix=FIX_VTK)
    data = VtkData(path, points=np.asarray(mesh.points, dtype=np.float64).reshape(-1, 3),
                   point_data={k: np.asarray(v) for k, v in mesh.point_data.items()})
    blocks = [i for i, block in enumerate(mesh.cells) if block.type == "line"]
    if blocks:
        data.lines = np.concatenate([mesh.cells[i].data for i in blocks]).astype(np.int64)
        data.cell_data = {k: np.concatenate([np.asarray(v[i]) for i in blocks]) for k, v in mesh.cell_data.items()}
    _check_finite(data)
    return data


def _point_array_names(path: Path) -> list[str]:
    """The names of the DataArrays inside the PointData sections, found in the raw text."""
    with open(path, "rb") as stream:
        content = stream.read()
    return [name.group(1).decode("latin-1") for block in _POINT_DATA_BLOCK.finditer(content)
            for name in _ARRAY_NAME.finditer(block.group(1))]


def _empty_vtu(path: Path) -> VtkData | None:
    """The frame of a .vtu without points (custom/vtk before the particles are inserted, local/gran/vtk
    without contacts): its arrays, each with no rows; None for any other file."""
    try:
        piece = ET.parse(path).getroot().find("UnstructuredGrid/Piece")
    except (ET.ParseError, OSError):
        return None
    if piece is None or piece.get("NumberOfPoints") != "0" or piece.get("NumberOfCells", "0") != "0":
        return None
    try:  # arrays of no rows, read as the .vtp reader reads its arrays
        return VtkData(path, points=np.empty((0, 3)), point_data=_xml_arrays(piece.findall("PointData/DataArray"), path, 0),
                       cell_data=_xml_arrays(piece.findall("CellData/DataArray"), path, 0))
    except ContactnetError:  # binary or damaged arrays: meshio's error stands
        return None


def _is_gzipped(path: Path) -> bool:
    with open(path, "rb") as stream:
        return is_gzip(stream.read(2))


def _ends_like_vtk_xml(path: Path) -> bool:
    with open(path, "rb") as stream:
        stream.seek(max(0, path.stat().st_size - 256))
        return stream.read().rstrip().endswith(b"</VTKFile>")


def _check_finite(data: VtkData) -> None:
    arrays = {"points": data.points, **data.point_data, **data.cell_data}
    for name, values in arrays.items():
        if not np.issubdtype(values.dtype, np.number):
            raise ContactnetError(f"array '{name}' is not numeric", str(data.path), fix=FIX_VTK)
        bad = np.flatnonzero(~np.isfinite(as_rows(values)).all(axis=1))
        if len(bad):
            raise ContactnetError(f"NaN or inf in array '{name}' at row {int(bad[0])}", str(data.path), fix=FIX_VTK)


def read_vtp(path: Path) -> VtkData:
    """Read an ASCII XML PolyData file (LIGGGHTS local/gran/vtk or custom/vtk with .vtp)."""
    content = read_all(path)
    try:
        root = ET.fromstring(content)
    except ET.ParseError as exc:
        raise _xml_error(exc, path) from exc
    piece = root.find("PolyData/Piece")
    if root.tag != "VTKFile" or root.get("type") != "PolyData" or piece is None:
        raise ContactnetError("not a VTK PolyData (.vtp) file", str(path), fix=FIX_VTK)
    n_points = _xml_count(piece, "NumberOfPoints", path)
    points = piece.find("Points/DataArray")
    data = VtkData(path, points=np.empty((0, 3)) if points is None and n_points == 0
                   else _xml_array(points, path, "Points", n_points).reshape(n_points, 3))
    data.point_data = _xml_arrays(piece.findall("PointData/DataArray"), path, n_points)
    lines = piece.find("Lines")
    n_lines = _xml_count(piece, "NumberOfLines", path)
    if lines is not None or n_lines:
        data.lines = _xml_lines(lines, path, n_lines)
        n_verts = _xml_count(piece, "NumberOfVerts", path)
        cell_data = _xml_arrays(piece.findall("CellData/DataArray"), path, n_verts + n_lines)
        data.cell_data = {k: v[n_verts:] for k, v in cell_data.items()}
    return data


def _xml_count(piece: ET.Element, attribute: str, path: Path) -> int:
    try:
        value = int(piece.get(attribute, "0"))
    except ValueError:
        value = -1
    if value < 0:
        raise ContactnetError(f"bad {attribute}={piece.get(attribute)!r}", str(path), fix=FIX_VTK)
    return value


def _xml_array(element: ET.Element | None, path: Path, name: str, n: int) -> np.ndarray:
    if element is None:
        raise ContactnetError(f"missing DataArray '{name}'", str(path), fix=FIX_VTK)
    if element.get("format", "ascii") != "ascii":
        raise ContactnetError(f"DataArray '{name}' is {element.get('format')}; only ASCII .vtp is supported",
                              str(path), fix="write the .vtp as ASCII (the LIGGGHTS default) or use .vtu")
    try:
        ncomp = int(element.get("NumberOfComponents", "1"))
    except ValueError:
        ncomp = 0
    values = parse_numbers([(element.text or "").encode("latin-1", "replace")], None,
                           f"{path}, DataArray '{name}'")
    if element.get("type") == "Float32":  # as meshio does: the declared precision is the data's
        with np.errstate(over="ignore"):
            values = values.astype(np.float32).astype(np.float64)
        if not np.isfinite(values).all():
            raise ContactnetError(f"DataArray '{name}' overflows Float32", str(path), fix=FIX_VTK)
    if ncomp < 1 or len(values) != ncomp * n:
        raise ContactnetError(f"DataArray '{name}' has {len(values)} values, not {ncomp}x{n}", str(path),
                              fix=FIX_VTK)
    return values if ncomp == 1 or name == "Points" else values.reshape(n, ncomp)


def _xml_arrays(elements: list[ET.Element], path: Path, n: int) -> dict[str, np.ndarray]:
    return {(name := e.get("Name", f"array{i}")): _xml_array(e, path, name, n) for i, e in enumerate(elements)}


def _xml_lines(lines: ET.Element | None, path: Path, n_lines: int) -> np.ndarray:
    if lines is None:
        raise ContactnetError("NumberOfLines > 0 but no <Lines>", str(path), fix=FIX_VTK)
    arrays = {e.get("Name"): e for e in lines.findall("DataArray")}
    offsets = _xml_array(arrays.get("offsets"), path, "offsets", n_lines).astype(np.int64)
    connectivity_el = arrays.get("connectivity")
    n_conn = int(offsets[-1]) if n_lines else 0
    connectivity = _xml_array(connectivity_el, path, "connectivity", n_conn).astype(np.int64)
    # XML offsets are cell ends; legacy-style offsets start with 0.
    return split_cells(np.concatenate(([0], offsets)), connectivity, str(path))

