"""Wall-contact dumps (compute wall/gran/local): read as text and gz, told apart from pair dumps."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from contactnet.errors import ContactnetError
from contactnet.io import kind_of, read_contacts, sort_by_kind
from contactnet.io.wall_contacts import read_wall_contacts

KEYWORDS = "pos,id,force,force_normal,delta"
# The layout the Debian LIGGGHTS 3.8.0 writes for `compute wall_contacts all wall/gran/local pos id
# force force_normal delta` (checked on the binary): contact point, particle centre, mesh id,
# triangle id, particle id, force on the particle, its normal part, overlap.
ROWS = [
    (0.0049, 0.0004, 0.0, 0.0049, 0.0004, 0.000999, 0, 0, 118, 1.9e-05, 7.6e-06, 1.37e-04, 0, 0, 1.37e-04, 7.3e-07),
    (0.0096, 0.0, 0.005, 0.0086, 0.0, 0.005, 0, 57, 30, -2.0e-04, 0.0, 1.0e-05, -2.0e-04, 0, 0, 1.0e-06),
]


def _dump(step: int = 1000) -> str:
    head = " ".join(f"c_wall_contacts[{k}]" for k in range(1, 17))
    lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ENTRIES", str(len(ROWS)), "ITEM: BOX BOUNDS ff ff ff",
             "-0.01 0.01", "-0.01 0.01", "0 0.02", f"ITEM: ENTRIES {head} "]
    lines += [" ".join(repr(float(v)) if isinstance(v, float) else str(v) for v in row) + " " for row in ROWS]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("compressed", [False, True], ids=["text", "gz"])
def test_wall_contacts_are_read_and_renamed(tmp_path, compressed):
    path = tmp_path / ("walls_1000.dump.gz" if compressed else "walls_1000.dump")
    if compressed:
        with gzip.open(path, "wt") as fh:
            fh.write(_dump())
    else:
        path.write_text(_dump())
    w = read_wall_contacts(path, keywords=KEYWORDS)
    rows = np.array(ROWS, dtype=float)
    assert w.timestep == 1000 and w.n == 2
    assert np.array_equal(w.particle_id, [118, 30]) and np.array_equal(w.triangle_id, [0, 57])
    assert np.array_equal(w.mesh_id, [0, 0])
    assert np.allclose(w.contact_point, rows[:, 0:3]) and np.allclose(w.particle_position, rows[:, 3:6])
    assert np.allclose(w.force, rows[:, 9:12]) and np.allclose(w.delta, rows[:, 15])
    # from the particle into the wall: the floor below, the side wall in +x
    assert np.allclose(w.normals(), [[0, 0, -1], [1, 0, 0]])
    assert kind_of(path) == "walls"


def test_wall_dumps_never_mix_with_pairs(tmp_path):
    (tmp_path / "walls_1000.dump").write_text(_dump())
    pairs = _dump().replace("c_wall_contacts[", "c_pairs[")
    (tmp_path / "pairs_1000.dump").write_text(pairs)
    dumps = sort_by_kind(str(tmp_path / "*.dump"))
    assert [p.name for p in dumps.walls] == ["walls_1000.dump"]
    assert [p.name for p in dumps.contacts] == ["pairs_1000.dump"]
    with pytest.raises(ContactnetError) as err:
        read_contacts(tmp_path / "walls_1000.dump", keywords=KEYWORDS)
    assert "wall/gran/local" in err.value.what and "read_wall_contacts" in err.value.fix
