"""LIGGGHTS-format writers: layout, full-precision round trip, append, atomic replacement."""

from __future__ import annotations

import os

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import (PAIR_KEYWORD_COLUMNS, iter_atom_frames, pair_columns, read_atoms, read_contacts,
                           write_atom_dump, write_contact_dump)
from contactnet.io.frames import AtomFrame, ContactFrame


def _awkward(rng, shape):
    """Floats over many decades with all 17 digits significant: a %g writer would lose them."""
    return rng.normal(size=shape) * 10.0 ** rng.integers(-30, 30, size=shape)


def _atom_frame(n=50, seed=0, timestep=12345):
    rng = np.random.default_rng(seed)
    names = ("fx", "fy", "fz", "omegax", "omegay", "omegaz")
    columns = {name: _awkward(rng, n) for name in names}
    columns["type"] = rng.integers(1, 4, n)
    return AtomFrame(timestep=timestep, ids=rng.permutation(n) + 10_000_000, positions=_awkward(rng, (n, 3)),
                     radii=np.abs(_awkward(rng, n)), velocities=_awkward(rng, (n, 3)),
                     box=np.array([[-1.0, 1.0], [-2.0, 2.0], [0.0, np.pi]]), columns=columns)


def _contact_frame(m=40, seed=1, timestep=12345):
    rng = np.random.default_rng(seed)
    columns = {kw: _awkward(rng, (m, len(cols)) if len(cols) > 1 else m)
               for kw, cols in PAIR_KEYWORD_COLUMNS.items() if kw not in ("pos", "id", "ms_id")}
    columns["ms_id"] = rng.integers(0, 5, (m, 2))
    columns["id"] = np.column_stack([rng.integers(1, 10**8, m), rng.integers(1, 10**8, m), rng.integers(0, 2, m)])
    return ContactFrame(timestep=timestep, id_i=columns["id"][:, 0], id_j=columns["id"][:, 1],
                        pos_i=_awkward(rng, (m, 3)), pos_j=_awkward(rng, (m, 3)), force=columns["force"],
                        force_normal=columns["force_normal"], delta=columns["delta"], columns=columns)


def test_atom_dump_has_the_liggghts_layout(tmp_path):
    frame = AtomFrame(timestep=7, ids=np.array([3, 1]), positions=np.array([[0.5, 0.25, 0.0], [1.0, 2.0, 3.0]]),
                      radii=np.array([0.001, 0.002]), box=np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0]]),
                      columns={"type": np.array([1, 2])})
    path = tmp_path / "atoms_7.txt"
    write_atom_dump(path, frame, columns=("id", "type", "x", "y", "z", "radius"))
    assert path.read_text() == ("ITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n"
                                "0.0 1.0\n0.0 2.0\n0.0 3.0\nITEM: ATOMS id type x y z radius \n"
                                "3 1 0.5 0.25 0.0 0.001 \n1 2 1.0 2.0 3.0 0.002 \n")


def test_atom_round_trip_is_exact(tmp_path):
    frame = _atom_frame()
    path = tmp_path / "atoms_12345.txt"
    write_atom_dump(path, frame)
    back = read_atoms(path)
    assert back.timestep == frame.timestep
    assert np.array_equal(back.ids, frame.ids) and np.array_equal(back.positions, frame.positions)
    assert np.array_equal(back.radii, frame.radii) and np.array_equal(back.velocities, frame.velocities)
    assert np.array_equal(back.box, frame.box)
    for name, values in frame.columns.items():
        assert np.array_equal(back.columns[name], values), name


def test_contact_round_trip_is_exact_for_every_keyword(tmp_path):
    frame = _contact_frame()
    keywords = list(PAIR_KEYWORD_COLUMNS)[::-1]
    path = tmp_path / "pairs_12345.txt"
    write_contact_dump(path, frame, keywords=keywords)
    header = path.read_text().splitlines()[8]
    assert header == "ITEM: ENTRIES " + " ".join(pair_columns(keywords)) + " "
    back = read_contacts(path, keywords=None)  # the names in the header suffice
    for name in ("id_i", "id_j", "pos_i", "pos_j", "force", "force_normal", "delta"):
        assert np.array_equal(getattr(back, name), getattr(frame, name)), name
    for keyword, values in frame.columns.items():
        assert np.array_equal(back.columns[keyword], values), keyword


def test_contact_default_keywords(tmp_path):
    frame = _contact_frame(m=3)
    path = tmp_path / "pairs.txt"
    write_contact_dump(path, frame)
    back = read_contacts(path, keywords="pos id force force_normal delta")
    assert set(back.columns) == {"pos", "id", "force", "force_normal", "delta"}
    assert np.array_equal(back.columns["id"], frame.columns["id"])


def test_append_builds_a_multi_frame_file(tmp_path):
    path = tmp_path / "all.txt"
    for ts in (0, 100, 200):
        write_atom_dump(path, _atom_frame(n=5, seed=ts, timestep=ts), append=ts > 0)
    assert [f.timestep for f in iter_atom_frames(path)] == [0, 100, 200]
    assert np.array_equal(read_atoms(path, frame=100).positions, _atom_frame(n=5, seed=100).positions)
    write_atom_dump(path, _atom_frame(n=5, timestep=1))  # append=False replaces the file
    assert [f.timestep for f in iter_atom_frames(path)] == [1]


def test_gz_output_is_read_back(tmp_path):
    path = tmp_path / "atoms.txt.gz"
    write_atom_dump(path, _atom_frame(n=4, timestep=1))
    write_atom_dump(path, _atom_frame(n=4, timestep=2), append=True)
    assert path.read_bytes()[:2] == b"\x1f\x8b"
    assert [f.timestep for f in iter_atom_frames(path)] == [1, 2]


def test_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "atoms_1.txt"
    write_atom_dump(path, _atom_frame(n=3, timestep=1))
    before = path.read_bytes()
    assert os.listdir(tmp_path) == ["atoms_1.txt"]  # no temporary left behind
    assert oct(path.stat().st_mode & 0o777) == "0o644"

    def fail(*_):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_atom_dump(path, _atom_frame(n=3, timestep=2))
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["atoms_1.txt"]


def test_missing_data_is_an_error_and_leaves_the_file_alone(tmp_path):
    path = tmp_path / "atoms_1.txt"
    write_atom_dump(path, _atom_frame(n=3, timestep=1))
    before = path.read_bytes()
    frame = _atom_frame(n=3)
    frame.velocities = None
    with pytest.raises(ContactnetError, match="no velocities"):
        write_atom_dump(path, frame)
    with pytest.raises(ContactnetError, match="'c_foo' is not in the frame"):
        write_atom_dump(path, _atom_frame(n=3), columns=("id", "x", "y", "z", "c_foo"))
    bare = ContactFrame(timestep=1, id_i=np.array([1]), id_j=np.array([2]))
    with pytest.raises(ContactnetError, match="'force' asked for"):
        write_contact_dump(tmp_path / "p.txt", bare, keywords=("id", "force"))
    assert path.read_bytes() == before


def test_nan_is_refused(tmp_path):
    frame = _atom_frame(n=3)
    frame.positions[1, 2] = np.nan
    with pytest.raises(ContactnetError, match="NaN or inf"):
        write_atom_dump(tmp_path / "a.txt", frame)


def test_frame_without_box_gets_the_particle_extent(tmp_path):
    frame = AtomFrame(timestep=1, ids=np.array([1, 2]), positions=np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]),
                      radii=np.array([0.5, 0.25]))
    write_atom_dump(tmp_path / "a.txt", frame, columns=("id", "x", "y", "z", "diameter"))
    back = read_atoms(tmp_path / "a.txt")
    assert np.array_equal(back.box, [[-0.5, 1.25], [-0.5, 2.25], [-0.5, 3.25]])
    assert np.array_equal(back.radii, frame.radii)  # through the diameter column
