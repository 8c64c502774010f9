"""The compiled CSV formatter, the small tables' %.17g formatter and the multi-member gzip writer
of contacts.csv.gz (issue 16): every value reads back to the float64 that was written, as the
%.17g text it replaces did; every test runs on both formatters."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pandas as pd
import pytest

from contactnet.io import csv_text
from contactnet.io.csv_text import format_csv_rows, write_csv_gz

@pytest.fixture(autouse=True, params=["compiled", "printf"])
def formatter(request, monkeypatch):
    """Both formatters, by the size bound that chooses between them."""
    monkeypatch.setattr(csv_text, "SMALL_ROWS", -1 if request.param == "compiled" else 2**62)
    return request.param


EDGES = [0.0, -0.0, 1.0, -1.0, 0.1, 0.5, 3.0, 1e-4, 9.999999999999999e-5, 1e-5, 1e15, 1e16, 1e17, 9.999999999999998e16,
         123456789012345678.0, 1087042282336212.0, 14733411862478.875, 2.2250738585072014e-308,
         1.7976931348623157e308, 5e-324, 4.9406564584124654e-320, 1e22, 1e23, 1e-300, 2.0 ** 53, 2.0 ** 53 + 2,
         math.pi, -math.e, 1.0 - 2 ** -53, math.nan, math.inf, -math.inf]


def _read_back(text: bytes, ncol: int) -> list[list[float]]:
    rows = [line.split(",") for line in text.decode("ascii").splitlines()]
    assert all(len(r) == ncol for r in rows)
    return [[float(v) if v else math.nan for v in r] for r in rows]


def _same(a: float, b: float) -> bool:
    """Identical float64: equal with the same sign (so -0.0 is not 0.0), or both NaN."""
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))


def test_edge_values_read_back_identical_to_what_was_written():
    values = np.array(EDGES)
    back = _read_back(format_csv_rows([values, -values]), 2)
    for v, (a, b) in zip(EDGES, back):
        assert _same(a, v) and _same(b, -v), (v, a, b)


def test_random_values_of_every_magnitude_read_back_identical():
    rng = np.random.default_rng(11)
    n = 50_000
    values = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, n)   # subnormals among them
    back = np.array(_read_back(format_csv_rows([values]), 1))[:, 0]
    np.testing.assert_array_equal(back.view(np.uint64), values.view(np.uint64))   # bit for bit


def test_the_text_reads_as_the_old_17g_text_did_and_keeps_its_layout():
    rng = np.random.default_rng(12)
    values = np.concatenate([rng.random(2000), rng.normal(size=2000) * 1e-6, np.array(EDGES[:25])])
    text = format_csv_rows([values]).decode().splitlines()
    for v, t in zip(values.tolist(), text):
        assert float(t) == float("%.17g" % v)
        # %g's layout: positional from 1e-4 up to 17 digits, an exponent outside; at most 17 digits
        assert ("e" in t) == (v != 0 and not (1e-4 <= abs(v) < 1e17)), (v, t)
        assert len(t.lstrip("-").split("e")[0].replace(".", "").lstrip("0")) <= 17


def test_integers_nan_and_inf_as_pandas_writes_them():
    ids = np.array([0, 7, -3, np.iinfo(np.int64).max])
    values = np.array([math.nan, math.inf, -math.inf, 2.5])
    text = format_csv_rows([ids, values]).decode()
    assert text == f"0,\n7,inf\n-3,-inf\n{np.iinfo(np.int64).max},2.5\n"


def test_a_value_the_kernel_cannot_prove_goes_to_python_for_its_row_only(monkeypatch, formatter):
    if formatter == "printf":
        pytest.skip("the compiled formatter's fallback")
    calls = []
    python_rows = csv_text._python_rows
    monkeypatch.setattr(csv_text, "_python_rows", lambda *a: calls.append(a[1:]) or python_rows(*a))
    values = np.array([1.5, 5e-324, 2.5, 1e-310, 3.5])        # two subnormals
    back = _read_back(format_csv_rows([np.arange(5), values]), 2)
    assert [r[1] for r in back] == values.tolist() and [r[0] for r in back] == [0, 1, 2, 3, 4]
    assert calls == [(1, 2), (3, 4)]


def test_gzip_members_read_back_as_one_table(tmp_path):
    rng = np.random.default_rng(13)
    n = 10_007                                                  # several blocks, the last one short
    ids = rng.integers(1, 10 ** 6, n)
    x, y = rng.normal(size=n), rng.random(n)
    y[::97] = math.nan
    path = tmp_path / "t.csv.gz"
    write_csv_gz(path, "# made by a test\nid,x,y\n", [ids, x, y], block_rows=1000)
    with gzip.open(path, "rt") as fh:
        assert fh.readline() == "# made by a test\n"
    table = pd.read_csv(path, comment="#")
    assert list(table.columns) == ["id", "x", "y"]
    np.testing.assert_array_equal(table["id"].to_numpy(), ids)
    np.testing.assert_array_equal(table["x"].to_numpy(), x)
    np.testing.assert_array_equal(table["y"].to_numpy(), y)          # NaN where NaN was written


@pytest.mark.parametrize("workers", [1, 2])
def test_the_file_does_not_depend_on_the_number_of_workers(tmp_path, workers):
    rng = np.random.default_rng(14)
    cols = [rng.integers(0, 99, 5000), rng.normal(size=5000)]
    write_csv_gz(tmp_path / "a.gz", "a,b\n", cols, block_rows=700, workers=workers)
    write_csv_gz(tmp_path / "b.gz", "a,b\n", cols, block_rows=700, workers=3)
    assert (tmp_path / "a.gz").read_bytes() == (tmp_path / "b.gz").read_bytes()


def test_a_table_without_rows_is_its_header_only(tmp_path):
    write_csv_gz(tmp_path / "e.gz", "a,b\n", [np.zeros(0, np.int64), np.zeros(0)])
    assert gzip.decompress((tmp_path / "e.gz").read_bytes()) == b"a,b\n"
    assert format_csv_rows([np.zeros(0, np.int64), np.zeros(0)]) == b""


def test_both_formatters_write_the_same_text_for_contact_like_values(monkeypatch):
    """Normals, angles, overlaps and forces of order 1e-6..10: the compiled digits are the
    correctly rounded ones (%.17g) here, so the two texts are the same (measured: none of
    52 000 values differ; of random doubles of every magnitude 0.5 % do, by a last digit)."""
    rng = np.random.default_rng(15)
    n = 5000
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    force = rng.exponential(1.0, n)
    force[::50] = math.nan
    cols = [rng.integers(1, 10 ** 5, n), *normal.T, rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 1e-5, n), force]
    monkeypatch.setattr(csv_text, "SMALL_ROWS", -1)
    compiled = format_csv_rows(cols)
    monkeypatch.setattr(csv_text, "SMALL_ROWS", 2**62)
    assert format_csv_rows(cols) == compiled
