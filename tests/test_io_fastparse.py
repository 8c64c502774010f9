"""The compiled row parser (contactnet.io.fastparse): values bit-identical to float(), every
irregularity reported as a status (never raised), and the readers' pandas fallback; and the
small frames' parser (io.plain_parse) accepts the same rows with the same values, bit for bit."""

from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactnet.errors import ContactnetError
from contactnet.io import fast_path, fastparse, plain_parse, read_atoms
from contactnet.io.fastparse import BAD_TOKEN, OK, ROW_COUNT, ROW_LENGTH, parse_rows
from test_io_support import atom_frame_text, atom_table, write

pytestmark = pytest.mark.skipif(not fastparse.AVAILABLE, reason="numba is not installed")


def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def _check_tokens(tokens: list[str], ncol: int = 7) -> None:
    """Parse tokens laid out ncol to a row and compare every bit with float()."""
    tokens = tokens + ["0"] * (-len(tokens) % ncol)
    rows = [" ".join(tokens[i:i + ncol]) for i in range(0, len(tokens), ncol)]
    data = ("\n".join(rows) + "\n").encode()
    parsed = parse_rows(data, len(rows), ncol)
    assert parsed.status == OK, (parsed, data[:200])
    expected = np.array([float(t) for t in tokens]).reshape(len(rows), ncol)
    mismatch = np.flatnonzero(_bits(parsed.table).ravel() != _bits(expected).ravel())
    assert mismatch.size == 0, [(tokens[i], parsed.table.ravel()[i], expected.ravel()[i]) for i in mismatch[:5]]
    plain = plain_parse.parse_rows(data, len(rows), ncol)
    assert plain is not None and np.array_equal(_bits(plain), _bits(parsed.table))


def _random_doubles(n: int, seed: int) -> np.ndarray:
    """Doubles from the whole range: random bit patterns (finite ones) and scaled normals."""
    rng = np.random.default_rng(seed)
    raw = rng.integers(0, 2**64, n, dtype=np.uint64).view(np.float64)
    raw = raw[np.isfinite(raw)]
    scaled = rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n)
    return np.concatenate([raw, scaled])


@pytest.mark.parametrize("fmt", ["%g", "%.16g", "%.17g", "%r", "%e", "%.3e", "%.10f", "%.25g"])
def test_random_values_are_bit_identical_to_float(fmt):
    values = _random_doubles(20000, seed=len(fmt))
    _check_tokens([fmt % v for v in values.tolist()])


def test_edge_values_are_bit_identical_to_float():
    tiny = 5e-324
    values = [0.0, -0.0, tiny, -tiny, 2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
              -1.7976931348623157e308, 2.0**53, 2.0**53 + 2, 2.0**53 - 1, 2.0**54, 2.0**63, 2.0**64, 1e22, 1e23,
              9007199254740993.0, 0.1, 0.2, 0.3, 1 / 3]
    tokens = [repr(v) for v in values] + ["%.17g" % v for v in values] + ["%.25e" % v for v in values]
    tokens += ["-12", "3.5", ".5", "5.", "1e-07", "-1.234567890123456E+05", "+7", "-0", "0e999", "-0.0e-999",
               "00000000000000000000000000012.5", "0.000000000000000000000000000000000001",
               "9007199254740993", "9007199254740992", "9007199254740991", "18014398509481985",
               "123456789012345678901234567890", "1234567890123456789012345", "1.234567890123456789012345",
               "9999999999999999999", "99999999999999999999", "18446744073709551615", "18446744073709551616",
               "4.9406564584124654e-324", "2.4703282292062327e-324", "2.4703282292062328e-324", "1e-400",
               "1.7976931348623158e308", "1e308", "1e-308", "1e-320", "123e-330", "1e22", "1e23", "1e-22",
               "1e-23", "0.1e24", "100000000000000000000000", "7.2057594037927933e16", "8.98846567431158e307",
               "2.2250738585072011e-308", "2.2250738585072012e-308", "1" * 300, "0." + "0" * 300 + "1",
               "3.0000000000000000000000000000001", "2.5000000000000000000000000000001e-324"]
    _check_tokens(tokens, ncol=3)


def test_mantissas_near_two_to_the_53():
    rng = np.random.default_rng(7)
    tokens = []
    for m in [2**53 + d for d in range(-40, 40)] + [int(x) for x in rng.integers(2**53, 10**18, 300)]:
        for e in range(-30, 31, 3):
            tokens.append(f"{m}e{e}")
            tokens.append(f"{str(m)[:1]}.{str(m)[1:]}e{e}")
    _check_tokens(tokens)


def test_halfway_cases_between_doubles():
    # Exactly between two doubles in decimal: ties to even; plus one ulp up and down in the 25th digit.
    tokens = []
    for v in _random_doubles(300, seed=3)[:300]:
        if not (math.isfinite(v) and v != 0):
            continue
        up = math.nextafter(v, math.inf)
        from decimal import Decimal
        mid = (Decimal(v) + Decimal(up)) / 2
        tokens += [str(mid), f"{mid:.25e}", f"{mid:.18e}", f"{mid:.17e}"]
    _check_tokens(tokens)


def test_whitespace_layouts():
    data = b"1 2 3 \n  4\t5\r6\r\n7 \x0b 8\x0c9"
    parsed = parse_rows(data, 3, 3)
    assert parsed.status == OK and np.array_equal(parsed.table, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    assert np.array_equal(plain_parse.parse_rows(data, 3, 3), parsed.table)
    assert plain_parse.parse_rows(b"", 0, 3).shape == (0, 3)
    assert parse_rows(b"", 0, 3).status == OK and parse_rows(b"", 0, 3).table.shape == (0, 3)


@pytest.mark.parametrize("data, count, status, row, col", [
    (b"1 2 3\n4 5\n", 2, ROW_LENGTH, 1, 2),
    (b"1 2 3\n4 5 6 7\n", 2, ROW_LENGTH, 1, 4),
    (b"1 2 3\n\n", 2, ROW_LENGTH, 1, 0),
    (b"1 2 3\n4 nan 6\n", 2, BAD_TOKEN, 1, 1),
    (b"1 2 3\n4 5 inf\n", 2, BAD_TOKEN, 1, 2),
    (b"1 2 3\n4 5 -inf\n", 2, BAD_TOKEN, 1, 2),
    (b"1 2 3\n4 5 1e999\n", 2, BAD_TOKEN, 1, 2),
    (b"1 -1e400 3\n4 5 6\n", 2, BAD_TOKEN, 0, 1),
    (b"1.2.3 2 3\n", 1, BAD_TOKEN, 0, 0),
    (b"--1 2 3\n", 1, BAD_TOKEN, 0, 0),
    (b"1 abc 3\n", 1, BAD_TOKEN, 0, 1),
    (b"1 2 3x\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 e5\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 5e\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 5e+\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 .\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 -\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 +.e1\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 1_0\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 0x1f\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 \x00\n", 1, BAD_TOKEN, 0, 2),
    (b"1 2 3\n", 2, ROW_COUNT, 1, 0),
    (b"1 2 3\n4 5 6\n", 1, ROW_COUNT, 1, 0),
    (b"1 2 3\n4 5 6", 1, ROW_COUNT, 1, 0),
])
def test_anomalies_are_statuses(data, count, status, row, col):
    parsed = parse_rows(data, count, 3)
    assert (parsed.status, parsed.row, parsed.col, parsed.table) == (status, row, col, None)
    assert plain_parse.parse_rows(data, count, 3) is None


def test_empty_field_is_a_short_row_and_the_reader_names_it(tmp_path):
    # "1  2" (an empty field between two spaces) is two numbers for a whitespace split; with
    # three columns the row is short, and the careful path says so.
    assert parse_rows(b"1  2 \n", 1, 3).status == ROW_LENGTH
    text = atom_frame_text(4, atom_table(3)).replace(" \n", "\n")
    lines = text.split("\n")
    lines[9] = " ".join(lines[9].split(" ")[:-1]) + "  "
    with pytest.raises(ContactnetError, match="the row has 14 values"):
        read_atoms(write(tmp_path / "a.txt", "\n".join(lines)))


def test_long_tokens_and_many_slow_tokens():
    # Every token outside both fast methods (25 significant digits, subnormals): all go to float().
    values = _random_doubles(3000, seed=11)
    _check_tokens(["%.25e" % v for v in values] + ["%.17g" % (v * 1e-310) for v in values[:500]])


_FORMATS = ["%g", "%.17g", "%r", "%e", "%.3f", "%d", "%.20e", "%+g", "%.0e"]


@st.composite
def _formatted(draw):
    ncol = draw(st.integers(1, 6))
    count = draw(st.integers(0, 8))
    floats = st.floats(allow_nan=False, allow_infinity=False) | st.floats(-1e3, 1e3) | st.floats(-1e-300, 1e-300)
    values = draw(st.lists(floats, min_size=count * ncol, max_size=count * ncol))
    fmts = draw(st.lists(st.sampled_from(_FORMATS), min_size=count * ncol, max_size=count * ncol))
    sep = draw(st.sampled_from([" ", "  ", "\t", " \t "]))
    end = draw(st.sampled_from(["\n", " \n", "\r\n"]))
    tokens = [(f % v) if f != "%d" else "%d" % int(v) for f, v in zip(fmts, values)]
    tokens = [t if math.isfinite(float(t)) else "1" for t in tokens]  # %.0e rounds 1.7e308 up to 2e+308
    rows = [sep.join(tokens[i * ncol:(i + 1) * ncol]) + end for i in range(count)]
    return "".join(rows).encode(), count, ncol, tokens


FAST = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(_formatted())
def test_property_formatted_floats_parse_as_float(case):
    data, count, ncol, tokens = case
    parsed = parse_rows(data, count, ncol)
    assert parsed.status == OK
    expected = np.array([float(t) for t in tokens], dtype=np.float64).reshape(count, ncol)
    assert np.array_equal(_bits(parsed.table), _bits(expected))


_MANGLE = b"0123456789.-+eE \n\t\rnaifINF\x00\xff_x"


@FAST
@given(_formatted(), st.data())
def test_property_mangled_bytes_give_a_status_or_the_careful_table(case, data):
    raw, count, ncol, _ = case
    rng = random.Random(data.draw(st.integers(0, 2**32 - 1)))
    raw = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4))):
        kind = rng.choice(["replace", "insert", "delete"])
        at = rng.randrange(len(raw) + 1)
        byte = rng.choice(_MANGLE)
        if kind == "replace" and at < len(raw):
            raw[at] = byte
        elif kind == "insert":
            raw.insert(at, byte)
        elif at < len(raw):
            del raw[at]
    raw = bytes(raw)
    count = max(count + data.draw(st.integers(-1, 1)), 0)
    parsed = parse_rows(raw, count, ncol)
    careful = plain_parse.parse_rows(raw, count, ncol)  # float() per token: the small frames' parser
    if parsed.status == OK:
        assert careful is not None and np.array_equal(_bits(parsed.table), _bits(careful))
    else:
        assert parsed.table is None and careful is None


def test_exponent_token_spans():
    data = b"1 2.5e+06 3\n4  1234567  6 \n7 8E6 9\n"
    starts, ends, has_exponent = fastparse.column_tokens(data, 3, 3, 1)
    assert [data[s:e] for s, e in zip(starts, ends)] == [b"2.5e+06", b"1234567", b"8E6"]
    assert plain_parse.column_tokens(data, 3, 3, 1) == [b"2.5e+06", b"1234567", b"8E6"]
    assert has_exponent.tolist() == [True, False, True]


def test_reader_accepts_runs_of_spaces_and_tabs(tmp_path):
    cols = atom_table(5)
    text = atom_frame_text(3, cols)
    head, _, body = text.partition("radius \n")
    body = body.replace(" ", "  \t").replace("\n", "\r\n")
    frame = read_atoms(write(tmp_path / "ws.txt", head + "radius \n" + body))
    assert np.array_equal(frame.ids, cols["id"])


def test_g_rounded_id_after_irregular_spacing_is_named(tmp_path):
    text = (f"ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
            f"ITEM: ATOMS id x y z radius\n5   0 0 0 0.1\n1.23457e+06\t1 0 0 0.1\n")
    with pytest.raises(ContactnetError, match=r"ambiguous id '1\.23457e\+06'[\s\S]*line 11"):
        read_atoms(write(tmp_path / "gid.txt", text))


@pytest.mark.parametrize("use_fastparse", [True, False])
def test_readers_agree_with_and_without_numba(tmp_path, monkeypatch, use_fastparse):
    monkeypatch.setattr(fast_path, "USE_FASTPARSE", use_fastparse)
    cols = atom_table(9, seed=4)
    frame = read_atoms(write(tmp_path / "a.txt", atom_frame_text(2, cols)))
    assert np.array_equal(frame.ids, cols["id"])
    bad = atom_frame_text(2, cols).replace(" \n", " nan \n", 1)
    with pytest.raises(ContactnetError):
        read_atoms(write(tmp_path / "b.txt", bad))
    text = (f"ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
            f"ITEM: ATOMS id x y z radius \n5 0 0 0 0.1 \n1.23457e+06 1 0 0 0.1 \n")
    with pytest.raises(ContactnetError, match=r"ambiguous id '1\.23457e\+06'[\s\S]*line 11"):
        read_atoms(write(tmp_path / "c.txt", text))
    with pytest.raises(ContactnetError, match=r"NaN or inf: '1e999' overflows[\s\S]*line 10"):
        read_atoms(write(tmp_path / "d.txt", text.replace("5 0 0 0 0.1", "5 0 1e999 0 0.1")))


def test_struct_sanity_of_the_power_table():
    # 10**0 is 2**127 in the table's normalisation; 10**-1 rounds down to 0xCCCC...CCCC.
    i = -fastparse._MIN_Q
    assert (int(fastparse._POW_HI[i]), int(fastparse._POW_LO[i])) == (1 << 63, 0)
    assert (int(fastparse._POW_HI[i - 1]), int(fastparse._POW_LO[i - 1])) == (0xCCCCCCCCCCCCCCCC,) * 2
    assert struct.pack("<d", 1.0) == np.float64(1.0).tobytes()


def test_long_digit_runs_with_leading_zeros_are_bit_identical():
    # Up to 19 digits are accumulated without overflow checks; longer runs are counted again
    # without their leading zeros, and only runs of more than 19 significant digits take the
    # checked loops. Both sides of that line, with zeros before and after the point.
    tokens = ["0.0036642048138292413", "-0.000000000000000000000123456789", "0000000000000000000001.5",
              "0.00000000000000000000", "000000000000000000000", "1234567890123456789", "12345678901234567890",
              "0.1234567890123456789", "0.12345678901234567890", "00000.00000000012345678901234567890123e5",
              "9999999999999999999.9", "18446744073709551615", "18446744073709551616", "-.00000000000000000000001"]
    _check_tokens(tokens, ncol=3)


def test_table_columns_are_contiguous():
    for table in (parse_rows(b"1 2 3\n4 5 6\n", 2, 3).table, plain_parse.parse_rows(b"1 2 3\n4 5 6\n", 2, 3)):
        assert table.tolist() == [[1, 2, 3], [4, 5, 6]]
        assert all(table[:, k].flags["C_CONTIGUOUS"] for k in range(3))
