"""Dump layouts the rest of the suite never visits, written out literally (issue 11):

- a triclinic box whose three tilt factors differ (one negative), in the layout of the LAMMPS
  dump documentation: `ITEM: BOX BOUNDS xy xz yz` then `xlo_bound xhi_bound xy`,
  `ylo_bound yhi_bound xz`, `zlo_bound zhi_bound yz`, where xlo_bound = xlo + min(0, xy, xz,
  xy+xz), xhi_bound = xhi + max(0, xy, xz, xy+xz), ylo_bound = ylo + min(0, yz), yhi_bound =
  yhi + max(0, yz); scaled coordinates map as x = xlo + xs·lx + ys·xy + zs·xz,
  y = ylo + ys·ly + zs·yz, z = zlo + zs·lz;
- frictional contacts in a pair/gran/local dump, whose total force differs from its normal
  force. The column layout is the one LIGGGHTS-PUBLIC's compute_pair_gran_local.cpp writes in
  add_pair(), copied here as literal positions rather than taken from the project's keyword
  mapping: pos (xi yi zi xj yj zj), vel (6), id (id_i id_j periodic), force (3, total force on
  i), force_normal (3, (f·n) n with n from i to j), force_tangential (3, f - force_normal),
  torque (3), history (dnum), contactArea (1), delta (1), heatFlux last. The keywords may be
  given in any order; the columns are always in that order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.contacts import contacts_from_pairs
from contactnet.io import read_atoms, read_contacts

TRICLINIC = """ITEM: TIMESTEP
40
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS xy xz yz pp pp ff
0.8 3.3 0.3
-1 0.65 -0.2
0 4 0.15
ITEM: ATOMS id xs ys zs radius
1 0.25 0.5 0.75 0.1
2 1 1 1 0.1
3 0 1 0 0.1
4 0 0 1 0.1
"""
# The box before tilting: x 1..3, y -1..0.5, z 0..4; xy = 0.3, xz = -0.2, yz = 0.15, so the
# printed x bounds are 1 + min(0, .3, -.2, .1) = 0.8 and 3 + max(0, .3, -.2, .1) = 3.3, the y
# bounds -1 + min(0, .15) = -1 and 0.5 + 0.15 = 0.65. Positions by hand from the formula above:
TRICLINIC_POSITIONS = [
    [1 + 0.25 * 2 + 0.5 * 0.3 + 0.75 * -0.2, -1 + 0.5 * 1.5 + 0.75 * 0.15, 0.75 * 4],   # 1.5, -0.1375, 3
    [1 + 2 + 0.3 - 0.2, -1 + 1.5 + 0.15, 4],                                            # 3.1, 0.65, 4
    [1 + 0.3, 0.5, 0],                                                                   # 1.3, 0.5, 0
    [1 - 0.2, -1 + 0.15, 4],                                                             # 0.8, -0.85, 4
]


def test_triclinic_box_with_three_different_tilts(tmp_path):
    path = tmp_path / "tri.dump"
    path.write_text(TRICLINIC)
    frame = read_atoms(path)
    # 1e-15: a few roundings of numbers of order 1 (the formula is exact in decimal)
    np.testing.assert_allclose(frame.positions, TRICLINIC_POSITIONS, rtol=0, atol=1e-15)
    assert frame.positions[0] == pytest.approx([1.5, -0.1375, 3.0], abs=1e-15)
    np.testing.assert_array_equal(frame.box, [[0.8, 3.3], [-1.0, 0.65], [0.0, 4.0]])


# Two frictional contacts. Pair 1: i at the origin, j 2 mm along +x: n = +x; the total force on
# i is (-1e-3, 2e-4, 0), so force_normal = (-1e-3, 0, 0) and force_tangential = (0, 2e-4, 0):
# |f| = 1.0198e-3 N but the normal force is 1e-3 N. Pair 2: n = (0, 3, 2)/sqrt(13); force_normal
# -2e-3 n, force_tangential (5e-4, 0, 0) (perpendicular to n), the total their sum.
N2 = np.array([0.0, 3.0, 2.0]) / math.sqrt(13.0)
FN2 = -2e-3 * N2
FT2 = np.array([5e-4, 0.0, 0.0])
F2 = FN2 + FT2


def _g(values) -> str:
    return " ".join(f"{v:.17g}" for v in values)


PAIRS = f"""ITEM: TIMESTEP
40
ITEM: NUMBER OF ENTRIES
2
ITEM: BOX BOUNDS pp pp ff
-0.01 0.01
-0.01 0.01
0 0.02
ITEM: ENTRIES {' '.join(f'c_pgl[{k}]' for k in range(1, 20))}
0 0 0 0.002 0 0 3 7 0 -0.001 0.0002 0 -0.001 0 0 0 0.0002 0 2e-06 
{_g([0, 0, 0.002, 0, 0.0015, 0.003])} 5 9 0 {_g(F2)} {_g(FN2)} {_g(FT2)} 1e-06 
"""
# columns 1-6 pos, 7-9 id, 10-12 force, 13-15 force_normal, 16-18 force_tangential, 19 delta


@pytest.mark.parametrize("keywords", [("pos", "id", "force", "force_normal", "force_tangential", "delta"),
                                      ("delta", "force_tangential", "force_normal", "force", "id", "pos")])
def test_frictional_pair_gran_local_columns(tmp_path, keywords):
    path = tmp_path / "pairs.dump"
    path.write_text(PAIRS)
    frame = read_contacts(path, keywords=list(keywords))
    np.testing.assert_array_equal(frame.id_i, [3, 5])
    np.testing.assert_array_equal(frame.id_j, [7, 9])
    np.testing.assert_array_equal(frame.pos_j, [[0.002, 0, 0], [0, 0.0015, 0.003]])
    np.testing.assert_array_equal(frame.force, [[-1e-3, 2e-4, 0], F2])
    np.testing.assert_array_equal(frame.force_normal, [[-1e-3, 0, 0], FN2])
    np.testing.assert_array_equal(frame.columns["force_tangential"], [[0, 2e-4, 0], FT2])
    np.testing.assert_array_equal(frame.delta, [2e-6, 1e-6])
    # the analysis takes the normal force, not the total: 1e-3 and 2e-3 N (|f| would be
    # 1.0198e-3 and 2.0616e-3); 1e-15 relative is the rounding of a norm of three numbers
    contacts = contacts_from_pairs(frame, force_from="dump")
    np.testing.assert_allclose(contacts.normal_force, [1e-3, 2e-3], rtol=1e-15)
    assert abs(np.linalg.norm(frame.force[0]) - contacts.normal_force[0]) > 1.9e-5
    np.testing.assert_allclose(contacts.normal, [[1, 0, 0], N2], rtol=0, atol=1e-15)
