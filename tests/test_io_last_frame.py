"""The last frame of a text dump read from the file's end (issue 16): the frame the full scan
gives, without reading the frames before it; gzip, cut and irregular files go to the scan."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import CONTACTS, DumpSeries, read_atoms, text_scan
from contactnet.io.text_scan import frame_offsets_from_end, scan_frames

from test_io_support import atom_frame_text, atom_table, compute_header, contact_rows, frame_text

# every test on both row parsers (conftest.parse_path): the same frames and the same errors
pytestmark = pytest.mark.usefixtures("parse_path")

KEYWORDS = "pos id force force_normal delta"


def _atoms(steps, n=40) -> str:
    return "".join(atom_frame_text(step, atom_table(n, seed=step)) for step in steps)


def _same_frame(a, b) -> None:
    assert a.timestep == b.timestep
    np.testing.assert_array_equal(a.ids, b.ids)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.radii, b.radii)


def test_the_last_frame_is_the_scans_and_the_frames_before_are_not_read(tmp_path, monkeypatch):
    path = tmp_path / "atoms.dump"
    path.write_text(_atoms(range(0, 3000, 10)))
    scanned = list(DumpSeries(path))[-1]
    # the frames before the last are never scanned: a scan would now fail
    monkeypatch.setattr("contactnet.io.dump_text.scan_frames", lambda *a: (_ for _ in ()).throw(AssertionError))
    _same_frame(read_atoms(path), scanned)
    assert read_atoms(path).timestep == 2990


def test_gzip_gives_the_same_last_frame_by_a_scan(tmp_path):
    text = _atoms(range(0, 500, 10))
    (tmp_path / "a.dump").write_text(text)
    (tmp_path / "a.dump.gz").write_bytes(gzip.compress(text.encode()))
    _same_frame(read_atoms(tmp_path / "a.dump.gz"), read_atoms(tmp_path / "a.dump"))


@pytest.mark.parametrize("block", [5, 13, 14, 15, 64, 1000])
def test_offsets_from_the_end_are_the_frame_starts_whatever_the_block(tmp_path, block):
    path = tmp_path / "atoms.dump"
    path.write_text("\n" + _atoms(range(7), n=3) + "\n\n")              # blank lines around frames
    forward = [frame.offset for frame in scan_frames(path, "ATOMS")]
    assert list(frame_offsets_from_end(path, block)) == forward[::-1]


def test_a_cut_last_frame_is_reported_or_skipped_as_the_scan_does(tmp_path):
    text = _atoms(range(0, 100, 10))
    path = tmp_path / "atoms.dump"
    path.write_text(text[: len(text) - 150])                              # inside the last frame's rows
    with pytest.raises(ContactnetError, match=r"ends after \d+ of the 40 rows[\s\S]*line \d+"):
        read_atoms(path)
    with pytest.warns(UserWarning, match="skipped an incomplete last frame"):
        assert read_atoms(path, skip_incomplete=True).timestep == 80


def test_a_last_frame_with_rows_beyond_its_count_is_the_scans_error(tmp_path):
    path = tmp_path / "atoms.dump"
    path.write_text(_atoms([0, 10], n=4) + "99 1 0 0 0 0 0 0 0 0 0 0 0 0 0.001 \n")
    with pytest.raises(ContactnetError, match="expected 'ITEM: TIMESTEP'"):
        read_atoms(path)


def test_a_bad_value_in_the_last_frame_is_located_by_the_scan(tmp_path, monkeypatch):
    good = _atoms([0, 10], n=4)
    path = tmp_path / "atoms.dump"
    path.write_text(good[: good.rstrip().rfind("\n") + 1] + "4 1 0 0 zero 0 0 0 0 0 0 0 0 0 0.001 \n")
    with pytest.raises(ContactnetError, match=r"line 26, timestep 10"):  # the file's own line (13 + 13)
        read_atoms(path)


def test_contact_dumps_are_read_from_the_end_too(tmp_path, monkeypatch):
    from contactnet.io import pair_columns
    names = pair_columns(KEYWORDS)
    frames = [frame_text(step, compute_header(len(names)), contact_rows(names, 5, seed=step)[0], section="ENTRIES")
              for step in (100, 200, 300)]
    path = tmp_path / "pairs.dump"
    path.write_text("".join(frames))
    scanned = list(DumpSeries(path, CONTACTS, keywords=KEYWORDS))[-1]
    monkeypatch.setattr(text_scan, "scan_frames", lambda *a: (_ for _ in ()).throw(AssertionError))
    fast = DumpSeries(path, CONTACTS, keywords=KEYWORDS).last()
    assert fast.timestep == 300
    np.testing.assert_array_equal(fast.id_i, scanned.id_i)
    np.testing.assert_array_equal(fast.pos_j, scanned.pos_j)
