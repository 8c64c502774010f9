"""DumpSeries: timesteps known without parsing (file names, or a header scan), len, indexing,
frame_at and lazy iteration, with names checked against the frames they stand for."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import ATOMS, CONTACTS, DumpSeries, dump_text, iter_atom_frames, pair_columns
from test_io_support import atom_frame_text, atom_table, compute_header, contact_rows, frame_text, write


def _frame(step: int, n: int = 4) -> str:
    return atom_frame_text(step, atom_table(n, seed=step))


@pytest.fixture()
def parses(monkeypatch):
    """Counts the frames parsed (every text frame's rows go through parse_table once)."""
    calls: list[int] = []
    original = dump_text.parse_table

    def counting(frame):
        calls.append(frame.timestep)
        return original(frame)
    monkeypatch.setattr(dump_text, "parse_table", counting)
    return calls


def test_steps_of_a_numbered_series_come_from_the_names_unread(tmp_path):
    for step in (300, 100, 200):
        write(tmp_path / f"atoms_{step}.dump", b"")  # empty: a file read would be an error
    series = DumpSeries(str(tmp_path / "atoms_*.dump"))
    assert series.timesteps == [100, 200, 300] and len(series) == 3
    with pytest.raises(ContactnetError, match=r"empty file[\s\S]*atoms_100\.dump"):
        series[0]


def test_a_multi_frame_file_is_indexed_by_its_headers_without_parsing(tmp_path, parses):
    path = write(tmp_path / "all.dump", "".join(_frame(s) for s in (0, 50, 100, 150)))
    series = DumpSeries(path)
    assert series.timesteps == [0, 50, 100, 150] and len(series) == 4
    assert parses == []
    assert series.frame_at(100).timestep == 100 and parses == [100]
    assert series[-1].timestep == 150 and series[1].timestep == 50 and parses == [100, 150, 50]


def test_indexing_and_slices_give_the_frames_iteration_gives(tmp_path):
    text = "".join(_frame(s, n=3 + s // 10) for s in (10, 20, 30, 40))
    for path in (write(tmp_path / "a.dump", text), write(tmp_path / "a.dump.gz", text, gz=True)):
        series = DumpSeries(path)
        frames = list(iter_atom_frames(path))
        assert [f.timestep for f in series[1:3]] == [20, 30]
        for k in (0, 2, -1):
            assert np.array_equal(series[k].ids, frames[k].ids)
            assert np.array_equal(series[k].positions, frames[k].positions)


def test_iteration_is_lazy(tmp_path, parses):
    path = write(tmp_path / "all.dump", "".join(_frame(s) for s in (1, 2, 3)))
    assert [f.timestep for f in itertools.islice(iter(DumpSeries(path)), 1)] == [1]
    assert parses == [1]


def test_frame_at_of_a_named_series_reads_only_its_file(tmp_path):
    write(tmp_path / "atoms_100.dump", b"\x00garbage")
    write(tmp_path / "atoms_200.dump", _frame(200))
    series = DumpSeries(str(tmp_path / "atoms_*.dump"))
    assert series.frame_at(200).timestep == 200
    with pytest.raises(ContactnetError, match=r"atoms_100\.dump"):
        series.frame_at(100)


def test_a_misnamed_file_is_an_error_not_a_wrong_frame(tmp_path):
    write(tmp_path / "atoms_100.dump", _frame(100))
    write(tmp_path / "atoms_200.dump", _frame(250))
    series = DumpSeries(str(tmp_path / "atoms_*.dump"))
    with pytest.raises(ContactnetError, match=r"name gives timestep 200, but its frame is timestep 250"
                                              r"[\s\S]*atoms_200\.dump, timestep 250[\s\S]*steps_from='content'"):
        series[1]
    assert DumpSeries(str(tmp_path / "atoms_*.dump"), steps_from="content").timesteps == [100, 250]


def test_files_of_several_frames_each_are_found_by_content(tmp_path):
    # chunked dumps: the numbers in the names are not steps
    write(tmp_path / "atoms_1.dump", _frame(0) + _frame(10))
    write(tmp_path / "atoms_2.dump", _frame(20) + _frame(30))
    pattern = str(tmp_path / "atoms_*.dump")
    assert DumpSeries(pattern).frame_at(10).timestep == 10           # not among the names: scanned
    assert DumpSeries(pattern, steps_from="content").timesteps == [0, 10, 20, 30]
    write(tmp_path / "more_0.dump", _frame(0) + _frame(10))        # named by its first step only
    write(tmp_path / "more_20.dump", _frame(20))
    with pytest.raises(ContactnetError, match=r"more than one frame \(timestep 10 after 0\)[\s\S]*more_0\.dump"):
        DumpSeries(str(tmp_path / "more_*.dump"))[0]
    with pytest.raises(ContactnetError, match=r"steps_from='names' needs a different number"):
        DumpSeries([tmp_path / "atoms_1.dump", write(tmp_path / "x.dump", _frame(5))], steps_from="names")


def test_a_truncated_last_file_of_a_named_series_is_dropped_only_when_asked(tmp_path):
    write(tmp_path / "atoms_10.dump", _frame(10))
    write(tmp_path / "atoms_20.dump", _frame(20)[:-15])
    pattern = str(tmp_path / "atoms_*.dump")
    with pytest.warns(UserWarning, match=r"incomplete last frame[\s\S]*atoms_20\.dump"):
        assert DumpSeries(pattern, skip_incomplete=True).timesteps == [10]
    assert DumpSeries(pattern).timesteps == [10, 20]  # the names, unread
    with pytest.raises(ContactnetError, match=r"middle of the last row[\s\S]*atoms_20\.dump"):
        DumpSeries(pattern)[1]


def test_frame_absent_lists_the_available_steps(tmp_path):
    for step in (0, 100):
        write(tmp_path / f"atoms_{step}.dump", _frame(step))
    with pytest.raises(ContactnetError, match=r"no frame with timestep 50; available: 0 100"):
        DumpSeries(str(tmp_path / "atoms_*.dump")).frame_at(50)
    with pytest.raises(ContactnetError, match=r"no frame with timestep 7; available: 0 100"):
        DumpSeries(write(tmp_path / "both.dump", _frame(0) + _frame(100))).select(7)


def test_step_zero_is_a_step(tmp_path):
    path = write(tmp_path / "both.dump", _frame(0) + _frame(100))
    for frame in (0, "0"):
        assert DumpSeries(path).select(frame).timestep == 0


def test_a_contact_series(tmp_path):
    keywords = "pos id force delta"
    names = pair_columns(keywords)
    text = "".join(frame_text(s, compute_header(len(names)), contact_rows(names, 2 + s, seed=s)[0],
                              section="ENTRIES") for s in (1, 2))
    series = DumpSeries(write(tmp_path / "pairs.dump", text), CONTACTS, keywords=keywords)
    assert series.timesteps == [1, 2] and series.frame_at(2).n == 4
    with pytest.raises(ContactnetError, match="'atoms' or 'contacts'"):
        DumpSeries(tmp_path / "pairs.dump", "pairs")
    with pytest.raises(ContactnetError, match=r"dump local \(contacts\)"):
        DumpSeries(tmp_path / "pairs.dump", ATOMS)[0]


def test_sort_by_kind_sniffs_each_file_once(tmp_path, monkeypatch):
    from contactnet.io import series as series_module, sort_by_kind
    write(tmp_path / "b_100.dump", _frame(100))
    write(tmp_path / "a_100.dump", frame_text(100, compute_header(1), [[0.5]], section="ENTRIES"))
    write(tmp_path / "b_200.dump", _frame(200))
    dumps = sort_by_kind(str(tmp_path / "*.dump"))
    assert [p.name for p in dumps.atoms] == ["b_100.dump", "b_200.dump"]
    assert [p.name for p in dumps.contacts] == ["a_100.dump"]
    assert {f.name for f in dumps.formats.values()} == {"dump-atoms", "dump-local"}

    def no_second_sniff(*args, **kwargs):
        raise AssertionError("sniffed again")
    monkeypatch.setattr(series_module, "detect", no_second_sniff)
    assert DumpSeries(dumps.atoms, detected=dumps.formats).last().timestep == 200


def test_a_truncated_last_vtk_file_leaves_the_index_when_it_may(tmp_path):
    from test_io_support import legacy_vtk_atoms
    rng = np.random.default_rng(5)
    text = legacy_vtk_atoms(rng.uniform(-1, 1, (3, 3)), [1, 2, 3], [0.1] * 3, np.zeros((3, 3)))
    write(tmp_path / "only_7.vtk", text[: len(text) // 2])
    with pytest.warns(UserWarning, match=r"only_7\.vtk"):
        assert DumpSeries(tmp_path / "only_7.vtk", skip_incomplete=True).timesteps == []
    assert DumpSeries(tmp_path / "only_7.vtk").timesteps == [7]   # from its name; reading it is the error


def test_a_single_numbered_file_is_indexed_by_its_content(tmp_path):
    # one file's number may be anything (a year, a run): only a series of numbered files has steps in names
    path = write(tmp_path / "run_2013.dump", _frame(0) + _frame(10))
    assert DumpSeries(path).timesteps == [0, 10] and DumpSeries(path).frame_at(10).timestep == 10
