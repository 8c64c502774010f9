"""Every reader error: a ContactnetError that names the file, the timestep and the line.

Line numbers are those of the synthetic files: a frame of n atoms has 9 header lines
(TIMESTEP, step, NUMBER OF ATOMS, n, BOX BOUNDS, 3 bounds, ATOMS) and then its rows.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import iter_atom_frames, iter_contact_frames, read_atoms, read_contacts
from test_io_support import atom_frame_text, atom_table, frame_text, write

# every test on both row parsers (conftest.parse_path): the same frames and the same errors
pytestmark = pytest.mark.usefixtures("parse_path")

HEADER_LINES = 9


def _frames(*timesteps: int, n: int = 5) -> list[str]:
    return [atom_frame_text(ts, atom_table(n, seed=ts)) for ts in timesteps]


def _drop_rows(frame: str, k: int) -> str:
    """The frame with its last k rows removed (its header still announces them all)."""
    lines = frame.splitlines(keepends=True)
    return "".join(lines[:-k])


def _error(call) -> str:
    with pytest.raises(ContactnetError) as info:
        call()
    return str(info.value)


def test_truncated_frame_in_the_middle_is_an_error_even_with_skip(tmp_path):
    first, second = _frames(100, 200)
    path = write(tmp_path / "mid.txt", _drop_rows(first, 2) + second)
    for skip in (False, True):
        message = _error(lambda: list(iter_atom_frames(path, skip_incomplete=skip)))
        assert "3 of the 5 rows" in message and "line 13" in message
        assert "mid.txt, line 1, timestep 100" in message


def test_truncated_last_frame_is_an_error_without_skip(tmp_path):
    first, second = _frames(100, 200)
    path = write(tmp_path / "end.txt", first + _drop_rows(second, 2))
    message = _error(lambda: list(iter_atom_frames(path)))
    assert "ends after 3 of the 5 rows" in message and "end.txt, line 27, timestep 200" in message
    assert "skip_incomplete" in message
    assert "timestep 200" in _error(lambda: read_atoms(path))


def test_skip_incomplete_warns_and_skips_only_the_last_frame(tmp_path):
    first, second, third = _frames(100, 200, 300)
    path = write(tmp_path / "killed.txt", first + second + _drop_rows(third, 1))
    with pytest.warns(UserWarning, match=r"incomplete last frame[\s\S]*killed\.txt"):
        frames = list(iter_atom_frames(path, skip_incomplete=True))
    assert [f.timestep for f in frames] == [100, 200]
    with pytest.warns(UserWarning):
        assert read_atoms(path, skip_incomplete=True).timestep == 200


def test_skip_incomplete_applies_to_the_last_file_only(tmp_path):
    write(tmp_path / "atoms_1.txt", _drop_rows(_frames(1)[0], 1))
    write(tmp_path / "atoms_2.txt", _frames(2)[0])
    pattern = str(tmp_path / "atoms_*.txt")
    assert "atoms_1.txt" in _error(lambda: list(iter_atom_frames(pattern, skip_incomplete=True)))


def test_skip_incomplete_falls_back_to_the_previous_file(tmp_path):
    write(tmp_path / "atoms_1.txt", _frames(1)[0])
    write(tmp_path / "atoms_2.txt", _drop_rows(_frames(2)[0], 4))
    pattern = str(tmp_path / "atoms_*.txt")
    with pytest.warns(UserWarning, match="atoms_2.txt"):
        assert read_atoms(pattern, skip_incomplete=True).timestep == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a complete dump must not warn
        assert read_atoms(str(tmp_path / "atoms_1.txt"), skip_incomplete=True).timestep == 1


def test_frame_cut_in_its_header(tmp_path):
    first, second = _frames(100, 200)
    cut = second[:second.index("ITEM: BOX BOUNDS")]
    path = write(tmp_path / "hdr.txt", first + cut)
    message = _error(lambda: list(iter_atom_frames(path)))
    assert "ends inside a frame header" in message and "hdr.txt, line 19" in message
    with pytest.warns(UserWarning):
        assert [f.timestep for f in iter_atom_frames(path, skip_incomplete=True)] == [100]


def test_last_row_cut_mid_line(tmp_path):
    first, second = _frames(100, 200)
    path = write(tmp_path / "row.txt", first + second[:-12])
    message = _error(lambda: list(iter_atom_frames(path)))
    assert "middle of the last row" in message and "row.txt, line 28, timestep 200" in message
    with pytest.warns(UserWarning):
        assert [f.timestep for f in iter_atom_frames(path, skip_incomplete=True)] == [100]


def test_last_row_without_newline_but_whole_is_read(tmp_path):
    text = atom_frame_text(5, atom_table(3), trailing_space=False)
    assert read_atoms(write(tmp_path / "noeol.txt", text.rstrip("\n"))).n == 3


def test_more_rows_than_announced(tmp_path):
    first, second = _frames(100, 200)
    extra = first.splitlines(keepends=True)[-1]
    message = _error(lambda: list(iter_atom_frames(write(tmp_path / "more.txt", first + extra + second))))
    assert "more rows than the 5" in message and "more.txt, line 15, timestep 100" in message


def test_non_numeric_text(tmp_path):
    rows = [[1, 0.0, 0.0, 0.0, 0.1], [2, "abc", 0.0, 0.0, 0.1]]
    path = write(tmp_path / "nn.txt", frame_text(7, ["id", "x", "y", "z", "radius"], rows))
    message = _error(lambda: read_atoms(path))
    assert "non-numeric text 'abc' in column 'x'" in message and "nn.txt, line 11, timestep 7" in message


@pytest.mark.parametrize("token", ["nan", "NaN", "inf", "-inf", "1e400"])
def test_nan_or_inf(tmp_path, token):
    rows = [[1, 0.0, 0.0, 0.0, 0.1], [2, 0.0, 0.0, 0.0, 0.1], [3, 0.0, token, 0.0, 0.1]]
    path = write(tmp_path / "nan.txt", frame_text(8, ["id", "x", "y", "z", "radius"], rows))
    message = _error(lambda: read_atoms(path))
    assert "NaN or inf" in message and "column 'y'" in message and "nan.txt, line 12, timestep 8" in message


def test_missing_required_columns_lists_need_and_have(tmp_path):
    path = write(tmp_path / "miss.txt", atom_frame_text(9, atom_table(2), ["id", "type", "x", "y", "z", "vx"]))
    message = _error(lambda: read_atoms(path))
    assert "radius or diameter" in message and "The dump has: id type x y z vx" in message
    assert "miss.txt, line 9, timestep 9" in message
    path = write(tmp_path / "miss2.txt", atom_frame_text(9, atom_table(2), ["type", "x", "y", "radius"]))
    message = _error(lambda: read_atoms(path))
    assert "id; x y z" in message and "The dump has: type x y radius" in message


def test_empty_file(tmp_path):
    path = write(tmp_path / "empty.txt", "")
    message = _error(lambda: read_atoms(path))
    assert "empty file" in message and "empty.txt" in message
    assert "empty file" in _error(lambda: list(iter_contact_frames(path, keywords="pos")))


def test_duplicate_atom_ids(tmp_path):
    rows = [[7, 0.0, 0.0, 0.0, 0.1], [8, 1.0, 0.0, 0.0, 0.1], [7, 2.0, 0.0, 0.0, 0.1]]
    path = write(tmp_path / "dup.txt", frame_text(11, ["id", "x", "y", "z", "radius"], rows))
    message = _error(lambda: read_atoms(path))
    assert "duplicate atom id 7 (first at line 10)" in message and "dup.txt, line 12, timestep 11" in message


@pytest.mark.parametrize("row", ["2 0 0 0", "2 0 0 0 0.1 5", ""])
def test_wrong_column_count_in_a_row(tmp_path, row):
    text = frame_text(12, ["id", "x", "y", "z", "radius"], [[1, 0.0, 0.0, 0.0, 0.1], [3, 0.0, 0.0, 0.0, 0.1]])
    lines = text.splitlines(keepends=True)
    lines.insert(10, row + " \n")  # becomes line 11; the last row is pushed out of the frame
    message = _error(lambda: read_atoms(write(tmp_path / "cols.txt", "".join(lines[:-1]))))
    assert f"the row has {len(row.split())} values, but the header names 5 columns" in message
    assert "cols.txt, line 11, timestep 12" in message


def test_not_a_dump(tmp_path):
    message = _error(lambda: read_atoms(write(tmp_path / "notes.txt", "hello\nworld\n")))
    assert "not a LAMMPS/LIGGGHTS text dump" in message and "notes.txt, line 1" in message


def test_bad_header_values(tmp_path):
    text = atom_frame_text(5, atom_table(2))
    message = _error(lambda: read_atoms(write(tmp_path / "ts.txt", text.replace("\n5\n", "\nfive\n", 1))))
    assert "timestep must be a non-negative integer" in message and "ts.txt, line 2" in message
    message = _error(lambda: read_atoms(write(tmp_path / "box.txt", text.replace("-0.02 0.02", "-0.02 oops", 1))))
    assert "bad BOX BOUNDS line" in message and "box.txt, line 6, timestep 5" in message
    message = _error(lambda: read_atoms(write(tmp_path / "item.txt", text.replace("ITEM: BOX", "ITEM: BOXES"))))
    assert "unexpected line" in message and "item.txt, line 5" in message


def test_atom_and_local_dumps_are_told_apart(tmp_path):
    local = frame_text(3, ["c_pgl[1]"], [[0.5]], section="ENTRIES")
    message = _error(lambda: read_atoms(write(tmp_path / "pairs_3.txt", local)))
    assert "dump local (contacts)" in message and "read_contacts" in message
    atoms = write(tmp_path / "atoms_3.txt", atom_frame_text(3, atom_table(2)))
    message = _error(lambda: read_contacts(atoms, keywords="pos"))
    assert "dump custom (atoms)" in message and "read_atoms" in message


def test_corrupt_gzip(tmp_path):
    good = write(tmp_path / "a.txt.gz", "".join(_frames(1, 2)), gz=True).read_bytes()
    path = write(tmp_path / "cut.txt.gz", good[: len(good) // 2])
    message = _error(lambda: list(iter_atom_frames(path)))
    assert "cut.txt.gz" in message
    broken = bytearray(good)
    broken[len(broken) // 2] ^= 0xFF
    assert "bad.txt.gz" in _error(lambda: list(iter_atom_frames(write(tmp_path / "bad.txt.gz", bytes(broken)))))


def test_binary_garbage(tmp_path):
    data = np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes()
    assert "bin.txt" in _error(lambda: read_atoms(write(tmp_path / "bin.txt", data)))


@pytest.mark.parametrize("extra", ["9", "nan"])
def test_extra_value_where_the_trailing_space_would_be(tmp_path, extra):
    # The fast parser gives the empty field after LIGGGHTS's trailing space a spare column; a
    # value there (even one that reads as NaN) must still count as a sixth value.
    text = frame_text(4, ["id", "x", "y", "z", "radius"], [[1, 0.0, 0.0, 0.0, 0.1], [2, 0.0, 0.0, 0.0, 0.1]])
    text = text.replace("1 0 0 0 0.1 \n", f"1 0 0 0 0.1 {extra}\n")
    message = _error(lambda: read_atoms(write(tmp_path / "x.txt", text)))
    assert "the row has 6 values" in message and "x.txt, line 10, timestep 4" in message


def test_damaged_count_does_not_swallow_the_file(tmp_path):
    first, second = _frames(100, 200)
    path = write(tmp_path / "count.txt", first.replace("\n5\n", "\n1000000000000\n", 1) + second)
    message = _error(lambda: list(iter_atom_frames(path)))
    assert "only 5 of the 1000000000000 rows" in message and "count.txt, line 1, timestep 100" in message
