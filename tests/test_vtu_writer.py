"""The VTU writer (io.vtu_writer) writes what meshio's reader (the one VTK-compatible reader
installed here; meshio writes this very layout for ParaView) reads back as the same numbers:
points, cells, every array type, vectors, arrays of many zlib blocks and of an exact number of
blocks, and empty grids. Equality is exact: the bytes are compressed losslessly."""

from __future__ import annotations

import base64
import re

import meshio
import numpy as np
import pytest

from contactnet.io.vtu_writer import BLOCK_BYTES, Grid, write_vtu


def _read(path):
    return meshio.vtu.read(str(path))


def test_points_cells_and_every_array_type_read_back_exactly(tmp_path):
    rng = np.random.default_rng(1)
    n = 5000                                          # positions: 120 kB, four zlib blocks
    points = rng.normal(size=(n, 3))
    lines = rng.integers(0, n, size=(7000, 2))
    point_data = {"radius & <size> \"d\"": rng.uniform(1e-4, 2e-4, n), "velocity": rng.normal(size=(n, 3)),
                  "id": np.arange(1, n + 1, dtype=np.int64), "kind": rng.integers(0, 3, n).astype(np.int32),
                  "small": rng.integers(0, 200, n).astype(np.uint8), "single": rng.normal(size=n).astype(np.float32)}
    cell_data = {"force": rng.exponential(size=7000), "strong": rng.uniform(size=7000) < 0.4,
                 "vector": rng.normal(size=(7000, 3))}
    path = write_vtu(tmp_path / "g.vtu", Grid(points, "line", lines, point_data, cell_data))
    mesh = _read(path)
    np.testing.assert_array_equal(mesh.points, points)
    assert mesh.cells[0].type == "line"
    np.testing.assert_array_equal(mesh.cells[0].data, lines)
    for name, values in point_data.items():
        assert mesh.point_data[name].dtype == values.dtype, name
        np.testing.assert_array_equal(mesh.point_data[name], values)
    np.testing.assert_array_equal(mesh.cell_data["force"][0], cell_data["force"])
    np.testing.assert_array_equal(mesh.cell_data["strong"][0], cell_data["strong"].astype(np.uint8))
    np.testing.assert_array_equal(mesh.cell_data["vector"][0], cell_data["vector"])


@pytest.mark.parametrize("size", [BLOCK_BYTES // 8, BLOCK_BYTES // 8 + 1, 3 * BLOCK_BYTES // 8, 1])
def test_an_array_of_whole_blocks_and_one_past(tmp_path, size):
    """A float64 array of exactly one or three blocks has a full last block (not an empty one),
    one value more starts a block of 8 bytes; the header says so."""
    values = np.arange(size, dtype=np.float64) * 0.25
    path = write_vtu(tmp_path / "b.vtu", Grid(np.zeros((size, 3)), "vertex", np.arange(size)[:, None],
                                               point_data={"v": values}))
    np.testing.assert_array_equal(_read(path).point_data["v"], values)
    text = path.read_text()
    encoded = re.search(r'Name="v" format="binary">([^<]*)<', text).group(1)
    blocks = -(-size * 8 // BLOCK_BYTES)
    header = np.frombuffer(base64.b64decode(encoded[:4 * ((4 * (3 + blocks) + 2) // 3)]), dtype=np.uint32)
    assert list(header[:3]) == [blocks, BLOCK_BYTES, size * 8 - (blocks - 1) * BLOCK_BYTES]


def _headers(text: str) -> list[list[int]]:
    """The first three header numbers of every DataArray of a file."""
    out = []
    for encoded in re.findall(r'format="binary">([^<]*)<', text):
        out.append(list(np.frombuffer(base64.b64decode(encoded[:16]), dtype=np.uint32)[:3]))
    return out


def test_a_grid_without_cells_and_a_triangle_surface(tmp_path):
    """No contacts: the cell arrays are no block at all, as VTK and meshio write an empty array
    (meshio's reader cannot read a grid without cells, whoever wrote it, so the header is read
    here)."""
    empty = write_vtu(tmp_path / "e.vtu", Grid(np.zeros((4, 3)), "line", np.zeros((0, 2), np.int64),
                                               cell_data={"force": np.zeros(0)}))
    text = empty.read_text()
    assert 'NumberOfPoints="4" NumberOfCells="0"' in text
    assert _headers(text) == [[1, BLOCK_BYTES, 96]] + [[0, BLOCK_BYTES, 0]] * 4
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    surface = write_vtu(tmp_path / "t.vtu", Grid(np.eye(4, 3), "triangle", triangles,
                                                 cell_data={"wall": np.array([1, 0])}))
    mesh = _read(surface)
    assert mesh.cells[0].type == "triangle"
    np.testing.assert_array_equal(mesh.cells[0].data, triangles)
    np.testing.assert_array_equal(mesh.cell_data["wall"][0], [1, 0])


def test_meshio_reads_the_same_grid_from_its_own_writer_and_ours(tmp_path):
    rng = np.random.default_rng(2)
    points, cells = rng.normal(size=(300, 3)), np.arange(300)[:, None]
    radius = rng.uniform(size=300)
    write_vtu(tmp_path / "ours.vtu", Grid(points, "vertex", cells, point_data={"radius": radius}))
    meshio.write(tmp_path / "theirs.vtu", meshio.Mesh(points, [("vertex", cells)], point_data={"radius": radius}))
    ours, theirs = _read(tmp_path / "ours.vtu"), _read(tmp_path / "theirs.vtu")
    np.testing.assert_array_equal(ours.points, theirs.points)
    np.testing.assert_array_equal(ours.cells[0].data, theirs.cells[0].data)
    np.testing.assert_array_equal(ours.point_data["radius"], theirs.point_data["radius"])


def test_an_array_of_the_wrong_length_is_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="point array 'radius' has 2 rows for 3 points"):
        write_vtu(tmp_path / "x.vtu", Grid(np.zeros((3, 3)), "vertex", np.arange(3)[:, None],
                                           point_data={"radius": np.zeros(2)}))
    with pytest.raises(ValueError, match="unknown cell type 'quad'"):
        write_vtu(tmp_path / "x.vtu", Grid(np.zeros((3, 3)), "quad", np.zeros((0, 4), np.int64)))
    assert not (tmp_path / "x.vtu").exists()
