"""dump local of compute pair/gran/local: keyword mapping, ids, consistency with atoms."""

from __future__ import annotations

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import (PAIR_KEYWORD_COLUMNS, check_consistent, iter_contact_frames, pair_columns,
                           read_atoms, read_contacts)
from contactnet.io.frames import AtomFrame, ContactFrame
from test_io_support import compute_header, contact_rows, frame_text, g_round, write


def _dump(tmp_path, keywords, m=4, name="pairs_500.txt", header=None, timestep=500):
    names = pair_columns(keywords)
    rows, cols = contact_rows(names, m)
    text = frame_text(timestep, header or compute_header(len(names)), rows, section="ENTRIES")
    return write(tmp_path / name, text), cols


def test_pair_columns_of_the_issue_example():
    assert pair_columns(["pos", "id", "force", "delta"]) == [
        "xi", "yi", "zi", "xj", "yj", "zj", "id_i", "id_j", "periodic", "fx", "fy", "fz", "delta"]


def test_user_order_does_not_matter():
    assert pair_columns(["delta", "force", "id", "pos"]) == pair_columns(["pos", "id", "force", "delta"])
    assert pair_columns("delta,pos") == pair_columns(["pos", "delta"])
    assert pair_columns(["heatFlux", "pos"])[-1] == "heat_flux"  # heatFlux is always last


def test_column_counts_match_liggghts():
    # Counts measured with LIGGGHTS 3.8.0: dumping one c_ID[k] more than these fails with
    # "Dump local compute vector is accessed out-of-range".
    assert len(pair_columns([])) == 25  # no keyword: pos vel id force torque history contactArea
    assert len(pair_columns("pos id force delta")) == 13
    assert len(pair_columns("history")) == 3
    assert len(pair_columns("torque_tangential contactArea")) == 4
    assert len(pair_columns(list(PAIR_KEYWORD_COLUMNS))) == 44


def test_unknown_keyword_suggests_the_right_one():
    with pytest.raises(ContactnetError, match=r"forse[\s\S]*'forse' -> 'force'"):
        pair_columns(["pos", "forse"])


def test_keywords_in_user_order_map_to_the_fixed_order(tmp_path):
    path, cols = _dump(tmp_path, ["pos", "id", "force", "force_normal", "delta"])
    frame = read_contacts(path, keywords=["delta", "force_normal", "force", "id", "pos"])
    assert frame.timestep == 500 and frame.n == 4
    assert np.array_equal(frame.id_i, cols["id_i"]) and np.array_equal(frame.id_j, cols["id_j"])
    assert frame.id_i.dtype == np.int64
    assert np.array_equal(frame.pos_i, g_round(np.column_stack([cols["xi"], cols["yi"], cols["zi"]])))
    assert np.array_equal(frame.pos_j, g_round(np.column_stack([cols["xj"], cols["yj"], cols["zj"]])))
    assert np.array_equal(frame.force, g_round(np.column_stack([cols["fx"], cols["fy"], cols["fz"]])))
    assert np.array_equal(frame.force_normal, g_round(np.column_stack([cols["fnx"], cols["fny"], cols["fnz"]])))
    assert np.array_equal(frame.delta, g_round(cols["delta"]))
    assert np.array_equal(frame.columns["id"][:, 2], cols["periodic"])
    assert set(frame.columns) == {"pos", "id", "force", "force_normal", "delta"}


def test_every_keyword_lands_in_columns(tmp_path):
    keywords = list(PAIR_KEYWORD_COLUMNS)
    path, cols = _dump(tmp_path, keywords, m=3)
    frame = read_contacts(path, keywords=keywords[::-1])
    assert set(frame.columns) == set(keywords)
    assert frame.columns["history"].shape == (3, 3) and frame.columns["heatFlux"].shape == (3,)
    assert np.array_equal(frame.columns["ms_id"], np.column_stack([cols["ms_id_i"], cols["ms_id_j"]]))
    assert np.array_equal(frame.columns["torque_tangential"][:, 1], g_round(cols["tqty"]))


def test_without_id_keyword_ids_are_minus_one(tmp_path):
    path, _ = _dump(tmp_path, ["pos", "force"])
    frame = read_contacts(path, keywords="pos,force")
    assert np.array_equal(frame.id_i, [-1] * 4) and frame.delta is None and frame.pos_i.shape == (4, 3)


def test_count_mismatch_says_both_counts(tmp_path):
    path, _ = _dump(tmp_path, ["pos", "id", "force", "delta"])
    with pytest.raises(ContactnetError) as info:
        read_contacts(path, keywords=["pos", "id", "force", "force_normal", "delta"])
    message = str(info.value)
    assert "the dump has 13 columns" in message and "implies 16" in message
    assert "pos(6) id(3) force(3) force_normal(3) delta(1)" in message
    assert "pairs_500.txt, line 9, timestep 500" in message


def test_unnamed_columns_without_keywords_ask_for_them(tmp_path):
    path, _ = _dump(tmp_path, ["pos", "id", "force", "delta"])
    with pytest.raises(ContactnetError) as info:
        read_contacts(path, keywords=None)
    message = str(info.value)
    assert "--pair-keywords pos,id,force,delta" in message and "run.json" in message
    assert "c_pgl[1]" in message and "pairs_500.txt, line 9, timestep 500" in message


def test_named_columns_need_no_keywords_and_must_agree_with_given_ones(tmp_path):
    names = pair_columns("pos id delta")
    path, cols = _dump(tmp_path, "pos id delta", header=names)
    frame = read_contacts(path, keywords=None)
    assert np.array_equal(frame.id_j, cols["id_j"]) and np.array_equal(frame.delta, g_round(cols["delta"]))
    assert read_contacts(path, keywords="delta,id,pos").n == 4
    with pytest.raises(ContactnetError, match="keywords pos,id,delta.*but keywords pos,id,force"):
        read_contacts(path, keywords="pos,id,force")


def test_compute_columns_out_of_order_are_refused(tmp_path):
    header = compute_header(13)
    header[0], header[1] = header[1], header[0]
    path, _ = _dump(tmp_path, "pos id force delta", header=header)
    with pytest.raises(ContactnetError, match=r"not c_ID\[1\] \.\. c_ID\[13\] in order"):
        read_contacts(path, keywords="pos id force delta")


def test_g_rounded_contact_id_is_refused(tmp_path):
    names = pair_columns("id delta")
    rows = [[5, 7, 0, 1e-5], [1234567, 8, 0, 2e-5]]
    path = write(tmp_path / "pairs_9.txt", frame_text(9, compute_header(4), rows, section="ENTRIES"))
    assert names[0] == "id_i" and "1.23457e+06" in path.read_text()
    with pytest.raises(ContactnetError) as info:
        read_contacts(path, keywords="id delta")
    message = str(info.value)
    assert "ambiguous id '1.23457e+06' in column 'id_i'" in message and "dump_modify" in message
    assert "pairs_9.txt, line 11, timestep 9" in message


def test_large_ids_printed_as_integers_are_exact(tmp_path):
    rows = [["1234567", "9876543", "0", 1e-5]]
    path = write(tmp_path / "pairs_9.txt", frame_text(9, compute_header(4), rows, section="ENTRIES"))
    frame = read_contacts(path, keywords="id delta")
    assert frame.id_i.tolist() == [1234567] and frame.id_j.tolist() == [9876543]


def test_non_integral_contact_id_is_refused(tmp_path):
    rows = [[5, "7.25", 0, 1e-5]]
    path = write(tmp_path / "pairs_9.txt", frame_text(9, compute_header(4), rows, section="ENTRIES"))
    with pytest.raises(ContactnetError, match=r"'id_j' value 7\.25 is not an integer[\s\S]*line 10, timestep 9"):
        read_contacts(path, keywords="id delta")


def test_multi_frame_local_dump_and_empty_frames(tmp_path):
    names = pair_columns("pos id")
    text = "".join(frame_text(ts, compute_header(9), contact_rows(names, m, seed=ts)[0], section="ENTRIES")
                   for ts, m in ((0, 0), (100, 3), (200, 2)))
    path = write(tmp_path / "pairs.txt", text)
    assert [(f.timestep, f.n) for f in iter_contact_frames(path, keywords="id pos")] == [(0, 0), (100, 3), (200, 2)]
    assert read_contacts(path, keywords="pos id", frame=100).n == 3
    assert read_contacts(path, keywords="pos id").timestep == 200


def _atoms(ids, timestep=500):
    n = len(ids)
    return AtomFrame(timestep=timestep, ids=np.asarray(ids, dtype=np.int64), positions=np.zeros((n, 3)),
                     radii=np.ones(n))


def _contacts(id_i, id_j, timestep=500):
    return ContactFrame(timestep=timestep, id_i=np.asarray(id_i, dtype=np.int64), id_j=np.asarray(id_j, dtype=np.int64))


def test_check_consistent():
    check_consistent(_atoms([1, 2, 3]), _contacts([1, 2], [3, 3]))
    check_consistent(_atoms([1, 2]), _contacts([-1], [-1]))  # unknown ids (VTK without ids) are not checked
    with pytest.raises(ContactnetError, match="timestep 500, the contacts from timestep 600"):
        check_consistent(_atoms([1, 2, 3]), _contacts([1], [2], timestep=600))
    with pytest.raises(ContactnetError, match="2 atom id.*not in the atom frame: 4 9"):
        check_consistent(_atoms([1, 2, 3]), _contacts([1, 9], [4, 2]))


def test_check_consistent_on_read_frames(tmp_path):
    atoms_text = frame_text(500, ["id", "x", "y", "z", "radius"], [[i, 0.0, 0.0, 0.0, 0.1] for i in (5, 7, 8)])
    atoms = read_atoms(write(tmp_path / "atoms_500.txt", atoms_text))
    rows = [[5, 7, 0, 1e-5], [8, 5, 0, 1e-5]]
    contacts = read_contacts(write(tmp_path / "pairs_500.txt", frame_text(500, compute_header(4), rows,
                                                                         section="ENTRIES")), keywords="id delta")
    check_consistent(atoms, contacts)
    with pytest.raises(ContactnetError, match="not in the atom frame: 8"):
        check_consistent(read_atoms(write(tmp_path / "a2.txt", atoms_text.replace("\n8 ", "\n9 "))), contacts)
