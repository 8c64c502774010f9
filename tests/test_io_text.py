"""dump custom text readers: layouts LIGGGHTS and LAMMPS write, frame selection, patterns.

Values are printed with %g as LIGGGHTS does, and compared exactly with float('%g' % v):
the reader must return what the text says, so no tolerance is needed.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import expand_paths, iter_atom_frames, read_atoms
from contactnet.io.text_lines import LineReader
from test_io_support import ATOM_COLUMNS, atom_frame_text, atom_table, frame_text, g_round, write

# every test on both row parsers (conftest.parse_path): the same frames and the same errors
pytestmark = pytest.mark.usefixtures("parse_path")


def _xyz(cols, names=("x", "y", "z")):
    return g_round(np.column_stack([cols[n] for n in names]))


def test_liggghts_layout_gives_all_fields(tmp_path):
    cols = atom_table(7)
    frame = read_atoms(write(tmp_path / "atoms_5000.txt", atom_frame_text(5000, cols)))
    assert frame.timestep == 5000 and frame.n == 7
    assert frame.ids.dtype == np.int64 and np.array_equal(frame.ids, cols["id"])
    assert np.array_equal(frame.positions, _xyz(cols))
    assert np.array_equal(frame.velocities, _xyz(cols, ("vx", "vy", "vz")))
    assert np.array_equal(frame.radii, g_round(cols["radius"]))
    assert np.array_equal(frame.box, [[-0.02, 0.02], [-0.02, 0.02], [0.0, 0.06]])
    assert set(frame.columns) == {"type", "fx", "fy", "fz", "omegax", "omegay", "omegaz"}
    assert frame.columns["type"].dtype == np.int64
    assert np.array_equal(frame.columns["fz"], g_round(cols["fz"]))
    assert frame.source.name == "atoms_5000.txt"


def test_permuted_and_extra_columns(tmp_path):
    cols = atom_table(5, seed=3)
    cols["c_coord"] = np.arange(5.0) + 0.5
    cols["v_stress"] = np.linspace(-1, 1, 5)
    order = ["z", "c_coord", "radius", "y", "id", "v_stress", "x", "type"]
    frame = read_atoms(write(tmp_path / "d.txt", atom_frame_text(1, cols, order)))
    assert np.array_equal(frame.ids, cols["id"])
    assert np.array_equal(frame.positions, _xyz(cols))
    assert np.array_equal(frame.radii, g_round(cols["radius"]))
    assert frame.velocities is None
    assert np.array_equal(frame.columns["c_coord"], g_round(cols["c_coord"]))
    assert np.array_equal(frame.columns["v_stress"], g_round(cols["v_stress"]))


def test_multi_frame_file_iterates_lazily_and_selects(tmp_path):
    text = "".join(atom_frame_text(ts, atom_table(4, seed=ts)) for ts in (0, 1000, 2000))
    path = write(tmp_path / "all.txt", text)
    frames = iter_atom_frames(path)
    first = next(frames)
    assert first.timestep == 0
    assert [f.timestep for f in frames] == [1000, 2000]
    middle = read_atoms(path, frame=1000)
    assert np.array_equal(middle.positions, _xyz(atom_table(4, seed=1000)))
    assert read_atoms(path).timestep == 2000
    assert read_atoms(path, frame="1000").timestep == 1000  # a CLI passes strings


def test_patterns_sort_by_timestep_not_by_name(tmp_path):
    for ts in (900, 1000, 50):
        write(tmp_path / f"atoms_{ts}.txt", atom_frame_text(ts, atom_table(3, seed=ts)))
    pattern = str(tmp_path / "atoms_*.txt")
    assert [p.name for p in expand_paths([pattern])] == ["atoms_50.txt", "atoms_900.txt", "atoms_1000.txt"]
    assert [f.timestep for f in iter_atom_frames(pattern)] == [50, 900, 1000]
    assert read_atoms(pattern).timestep == 1000


def test_names_without_numbers_sort_by_name(tmp_path):
    for name in ("b.txt", "a.txt"):
        write(tmp_path / name, atom_frame_text(7, atom_table(2)))
    assert [p.name for p in expand_paths([tmp_path / "b.txt", tmp_path / "a.txt"])] == ["a.txt", "b.txt"]


def test_gz_single_and_multi_frame(tmp_path):
    text = "".join(atom_frame_text(ts, atom_table(4, seed=ts)) for ts in (10, 20))
    path = write(tmp_path / "atoms.txt.gz", text, gz=True)
    assert [f.timestep for f in iter_atom_frames(path)] == [10, 20]
    assert np.array_equal(read_atoms(path, frame=10).positions, _xyz(atom_table(4, seed=10)))


def test_gz_and_plain_files_mix_in_one_pattern(tmp_path):
    write(tmp_path / "atoms_100.txt.gz", atom_frame_text(100, atom_table(2)), gz=True)
    write(tmp_path / "atoms_200.txt", atom_frame_text(200, atom_table(2)))
    assert [f.timestep for f in iter_atom_frames(str(tmp_path / "atoms_*"))] == [100, 200]


def test_scaled_coordinates_are_unscaled_with_the_box(tmp_path):
    cols = atom_table(5)
    box = np.array([[-0.02, 0.02], [-0.02, 0.02], [0.0, 0.06]])
    for axis, name in enumerate(("xs", "ys", "zs")):
        cols[name] = (cols["xyz"[axis]] - box[axis, 0]) / (box[axis, 1] - box[axis, 0])
    frame = read_atoms(write(tmp_path / "s.txt", atom_frame_text(1, cols, ["id", "xs", "ys", "zs", "radius"])))
    expected = box[:, 0] + g_round(np.column_stack([cols["xs"], cols["ys"], cols["zs"]])) * (box[:, 1] - box[:, 0])
    assert np.array_equal(frame.positions, expected)


def test_scaled_coordinates_in_a_triclinic_box(tmp_path):
    # LAMMPS prints the bounding box of a tilted box; x = xlo + xs*lx + ys*xy + zs*xz (LAMMPS
    # Howto triclinic). Box lo/hi 0..1 on each axis with xy=0.5, xz=0, yz=0.25 prints x bounds
    # 0..1.5 and y bounds 0..1.25.
    text = frame_text(3, ["id", "xs", "ys", "zs", "radius"], [[1, 0.5, 0.5, 0.5, 0.1], [2, 1, 1, 1, 0.1]],
                      flags="pp pp pp", box=((0, 1.5), (0, 1.25), (0, 1)), tilt=(0.5, 0.0, 0.25))
    frame = read_atoms(write(tmp_path / "tri.txt", text))
    assert np.array_equal(frame.positions, [[0.75, 0.625, 0.5], [1.5, 1.25, 1.0]])
    assert np.array_equal(frame.box, [[0, 1.5], [0, 1.25], [0, 1]])


def test_unwrapped_coordinates_are_used_when_x_is_absent(tmp_path):
    cols = atom_table(3)
    cols.update(xu=cols["x"] + 1, yu=cols["y"], zu=cols["z"])
    frame = read_atoms(write(tmp_path / "u.txt", atom_frame_text(1, cols, ["id", "xu", "yu", "zu", "radius"])))
    assert np.array_equal(frame.positions, _xyz(cols, ("xu", "yu", "zu")))


def test_diameter_column_gives_half_radius(tmp_path):
    cols = atom_table(4)
    cols["diameter"] = 2 * cols["radius"]
    frame = read_atoms(write(tmp_path / "d.txt", atom_frame_text(1, cols, ["id", "x", "y", "z", "diameter"])))
    assert np.array_equal(frame.radii, g_round(cols["diameter"]) / 2)
    assert "diameter" not in frame.columns


def test_constant_radius_when_the_dump_has_none(tmp_path):
    path = write(tmp_path / "r.txt", atom_frame_text(1, atom_table(4), ["id", "type", "x", "y", "z"]))
    assert np.array_equal(read_atoms(path, radius=0.001).radii, np.full(4, 0.001))
    with pytest.raises(ContactnetError, match="radius"):
        read_atoms(path, radius=-1.0)


@pytest.mark.parametrize("flags", ["pp mm mm", "ff ff ff", "pp pp pp", "fs fm mm", ""])
def test_any_boundary_flags(tmp_path, flags):
    cols = atom_table(3)
    frame = read_atoms(write(tmp_path / "b.txt", atom_frame_text(1, cols, flags=flags)))
    assert np.array_equal(frame.positions, _xyz(cols))


def test_lammps_layout_without_trailing_space_and_with_time_and_units(tmp_path):
    cols = atom_table(3)
    text = atom_frame_text(40, cols, trailing_space=False)  # dump_modify time yes units yes
    text = text.replace("ITEM: TIMESTEP\n40\n", "ITEM: TIMESTEP\n40\nITEM: TIME\n0.0004\nITEM: UNITS\nsi\n")
    assert " \n" not in text
    frame = read_atoms(write(tmp_path / "lammps.txt", text))
    assert frame.timestep == 40 and np.array_equal(frame.positions, _xyz(cols))


def test_irregular_whitespace_and_crlf_are_read(tmp_path):
    cols = atom_table(4)
    text = atom_frame_text(1, cols)
    head, _, body = text.partition("radius \n")
    body = body.replace(" ", "   ").replace("\n", "\r\n").replace("   ", "\t ", 3)
    frame = read_atoms(write(tmp_path / "ws.txt", head + "radius \n" + body))
    assert np.array_equal(frame.positions, _xyz(cols))
    assert np.array_equal(frame.radii, g_round(cols["radius"]))


def test_repeated_column_names_are_kept_apart(tmp_path):
    text = frame_text(1, ["id", "type", "type", "x", "y", "z", "radius"],
                      [[i, 1, 2, 0.0, 0.0, 0.0, 0.1] for i in (1, 2)])
    frame = read_atoms(write(tmp_path / "tt.txt", text))
    assert np.array_equal(frame.columns["type"], [1, 1]) and np.array_equal(frame.columns["type#2"], [2, 2])


def test_empty_frame(tmp_path):
    frame = read_atoms(write(tmp_path / "e.txt", frame_text(5, ATOM_COLUMNS, [])))
    assert frame.n == 0 and frame.positions.shape == (0, 3)


def test_ids_printed_with_d_above_a_million_are_exact(tmp_path):
    text = frame_text(1, ["id", "x", "y", "z", "radius"],
                      [["1234567", 0.0, 0.0, 0.0, 0.1], ["999999", 1.0, 0.0, 0.0, 0.1]])
    assert np.array_equal(read_atoms(write(tmp_path / "ids.txt", text)).ids, [1234567, 999999])


def test_g_rounded_atom_id_is_refused(tmp_path):
    text = frame_text(300, ["id", "x", "y", "z", "radius"],
                      [[5, 0.0, 0.0, 0.0, 0.1], [1234567, 1.0, 0.0, 0.0, 0.1]])
    assert "1.23457e+06" in text  # what %g makes of it
    path = write(tmp_path / "gid.txt", text)
    with pytest.raises(ContactnetError) as info:
        read_atoms(path)
    message = str(info.value)
    assert "1.23457e+06" in message and "ambiguous" in message and "dump_modify" in message and "%d" in message
    assert "gid.txt" in message and "line 11" in message and "timestep 300" in message


def test_non_integral_atom_id_is_refused_not_rounded(tmp_path):
    path = write(tmp_path / "frac.txt", frame_text(2, ["id", "x", "y", "z", "radius"], [["3.5", 0, 0, 0, 0.1]]))
    with pytest.raises(ContactnetError, match=r"3\.5 is not an integer[\s\S]*frac\.txt, line 10, timestep 2"):
        read_atoms(path)


def test_frame_absent_lists_available_timesteps(tmp_path):
    path = write(tmp_path / "all.txt", "".join(atom_frame_text(ts, atom_table(2)) for ts in (10, 20, 30)))
    with pytest.raises(ContactnetError, match=r"no frame with timestep 25; available: 10 20 30[\s\S]*all\.txt"):
        read_atoms(path, frame=25)
    with pytest.raises(ContactnetError, match="'last' or a timestep"):
        read_atoms(path, frame="first")


def test_missing_file_and_unmatched_pattern_are_errors(tmp_path):
    with pytest.raises(ContactnetError, match=r"not found[\s\S]*nothere\.txt"):
        expand_paths([tmp_path / "nothere.txt"])
    with pytest.raises(ContactnetError, match=r"no file matches[\s\S]*atoms_\*\.txt"):
        read_atoms(str(tmp_path / "atoms_*.txt"))
    with pytest.raises(ContactnetError, match="folder"):
        read_atoms(tmp_path)


@pytest.mark.parametrize("chunk", [1, 2, 7, 64, 1 << 22])
def test_line_reader_is_exact_across_chunk_boundaries(chunk):
    lines = [b"ITEM: TIMESTEP\n", b"5\n", b"\n", b"a b c \n" * 3, b"x" * 100 + b"\n", b"tail without newline"]
    data = b"".join(lines)
    reader = LineReader(io.BytesIO(data), Path("mem"), chunk_size=chunk)
    assert reader.readline() == b"ITEM: TIMESTEP\n" and reader.take(2) == (b"5\n\n", 2)
    assert reader.take(3) == (b"a b c \n" * 3, 3)
    assert reader.take(5) == (b"x" * 100 + b"\ntail without newline", 2)
    assert reader.take(1) == (b"", 0) and reader.readline() is None
    assert reader.lines_read == 8


@pytest.mark.parametrize("use_fastparse", [True, False])
@pytest.mark.parametrize("chunk", [1, 5, 64, 1000, 1 << 22])
def test_line_reader_counts_many_lines_with_and_without_numba(monkeypatch, use_fastparse, chunk):
    # take(n) counts newlines in blocks (compiled) or in doubling windows (numpy): both must
    # stop exactly at the n-th line, inside a block, across chunks and at the end of the file.
    from contactnet.io import fast_path
    monkeypatch.setattr(fast_path, "USE_FASTPARSE", use_fastparse)
    lines = [b"%d %s\n" % (i, b"x" * (i % 37)) for i in range(3000)]
    data = b"".join(lines) + b"tail"
    reader = LineReader(io.BytesIO(data), Path("mem"), chunk_size=chunk)
    at = 0
    for n in (1, 2, 127, 128, 129, 1000, 1, 1500):
        assert reader.take(n) == (b"".join(lines[at:at + n]), n)
        at += n
    assert reader.take(200) == (b"".join(lines[at:]) + b"tail", 3000 - at + 1)
    assert reader.take(3) == (b"", 0) and reader.lines_read == 3001


@pytest.mark.parametrize("value", ["9007199254740992", "9223372036854775808", "-9223372036854775808", "-2.5"])
def test_huge_or_fractional_ids_are_refused(tmp_path, value):
    text = (f"ITEM: TIMESTEP\n2\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
            f"ITEM: ATOMS id x y z radius\n1 0 0 0 0.1\n{value} 1 0 0 0.1\n")
    with pytest.raises(ContactnetError, match=r"'id' value .* is not an integer[\s\S]*line 11, timestep 2"):
        read_atoms(write(tmp_path / "big.txt", text))


def test_ids_just_below_two_to_the_53_are_exact(tmp_path):
    text = (f"ITEM: TIMESTEP\n2\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
            f"ITEM: ATOMS id x y z radius\n-9007199254740991 0 0 0 0.1\n9007199254740991 1 0 0 0.1\n")
    frame = read_atoms(write(tmp_path / "edge.txt", text))
    assert frame.ids.tolist() == [-(2**53 - 1), 2**53 - 1]
