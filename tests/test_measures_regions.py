"""Bulk and wall layer of a bed, and the measures of a frame computed per region, on a loaded
simple cubic lattice filling a cuboid and a cylinder (known stress, fabric and counts)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from contactnet.analysis.measures import network_measures
from contactnet.analysis.order import neighbours_within
from contactnet.analysis.regions import base_area, bed_regions, side_wall_distance


@dataclass(frozen=True)
class Box:
    shape: str
    centre_xy: tuple[float, float]
    half_widths: tuple[float, float]
    floor_z: float


def test_side_wall_distance_of_cuboid_and_cylinder():
    cube = Box("cuboid", (1.0, 0.0), (2.0, 3.0), 0.0)
    points = np.array([[1.0, 0.0, 5.0], [2.5, 0.0, 1.0], [1.0, -2.9, 1.0], [4.0, 0.0, 1.0]])
    assert side_wall_distance(points, cube).tolist() == pytest.approx([2.0, 0.5, 0.1, -1.0])
    cyl = Box("cylinder", (0.0, 0.0), (2.0, 2.0), 0.0)
    points = np.array([[0.0, 0.0, 0.0], [0.6, 0.8, 0.0], [3.0, 4.0, 0.0]])
    assert side_wall_distance(points, cyl).tolist() == pytest.approx([2.0, 1.0, -3.0])


@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_region_volumes_are_exact_for_the_shape_and_partition_the_bed(shape):
    box = Box(shape, (0.0, 0.0), (1.0, 1.0), -0.5)
    regions = bed_regions(np.zeros((0, 3)), box, bed_top=3.5, layer=0.25)
    expected_bulk = (math.pi * 0.75 ** 2 if shape == "cylinder" else 1.5 ** 2) * (4.0 - 0.5)
    assert regions["bulk"].volume == pytest.approx(expected_bulk, rel=1e-12)
    assert regions["bulk"].volume + regions["wall_layer"].volume == pytest.approx(regions["whole"].volume, rel=1e-12)
    assert base_area(box) == pytest.approx(math.pi if shape == "cylinder" else 4.0)


def test_points_are_assigned_to_bulk_or_wall_layer():
    box = Box("cylinder", (0.0, 0.0), (1.0, 1.0), 0.0)
    points = np.array([[0.0, 0.0, 1.0],     # bulk
                       [0.9, 0.0, 1.0],     # near the side wall
                       [0.0, 0.0, 0.1],     # near the floor
                       [0.0, 0.0, 1.9]])    # near the free surface
    regions = bed_regions(points, box, bed_top=2.0, layer=0.2)
    assert regions["bulk"].inside.tolist() == [True, False, False, False]
    assert regions["wall_layer"].inside.tolist() == [False, True, True, True]


def test_measures_of_a_vertically_loaded_lattice():
    """Simple cubic lattice of spacing d filling a cuboid of 8 d x 8 d x 8 d; vertical contacts
    carry F, horizontal ones nothing: σ_zz = F/d² over whole cells, K = 0, an isotropic fabric
    (a^c = 0) and a normal-force anisotropy along z."""
    d, force, cells = 0.002, 0.5, 8
    points = (np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)], float) + 0.5) * d
    points[:, :2] -= cells * d / 2
    i, j, bond = neighbours_within(points, 1.01 * d)
    normals = bond / d
    vertical = np.abs(normals[:, 2]) > 0.5
    fn = np.where(vertical, force, 0.0)
    box = Box("cuboid", (0.0, 0.0), (cells * d / 2, cells * d / 2), 0.0)
    m = network_measures(positions=points, normals=normals, branch=bond,
                         midpoints=0.5 * (points[i] + points[j]), force_on_j=fn[:, None] * normals,
                         normal_force=fn, container=box, bed_top=cells * d, diameter=d,
                         wall_layer_in_diameters=1.0)
    # vertical contacts have midpoints at z = k d (k = 1..7): in the whole bed 7·64 contacts in
    # a volume of 512 d³ give σ_zz = (7/8) F/d²
    whole = m.regions["whole"]
    assert whole.stress[2, 2] == pytest.approx(7 / 8 * force / d ** 2, rel=1e-12)
    assert whole.stress[0, 0] == 0.0 and whole.janssen_ratio == 0.0
    # the fabric of a simple cubic lattice's bonds: 3·7·64 bonds, a third along each axis
    assert whole.anisotropy.contact.magnitude == pytest.approx(0.0, abs=1e-12)
    # only vertical contacts carry force: χ^n = (F/3) diag(0, 0, 1), so f0 = tr χ^n = F/3 and
    # a^n = 7.5 dev(χ^n)/f0 = 7.5·diag(-1/3, -1/3, 2/3) = 5·AXIAL, magnitude 5
    assert whole.anisotropy.f0 == pytest.approx(force / 3, rel=1e-12)
    assert whole.anisotropy.normal_force.magnitude == pytest.approx(5.0, rel=1e-12)
    # interior bulk: contacts with midpoints more than d from walls, floor and top
    assert m.regions["bulk"].n_contacts + m.regions["wall_layer"].n_contacts == whole.n_contacts
    assert m.stress_layers[0].n_contacts > 0
    assert m.order.neighbours.max() == 6
    assert not m.notes


def test_an_empty_network_gives_zeros_and_says_so():
    box = Box("cylinder", (0.0, 0.0), (0.01, 0.01), 0.0)
    m = network_measures(positions=np.array([[0, 0, 0.001], [0.005, 0, 0.001], [0, 0.005, 0.001]]),
                         normals=np.zeros((0, 3)), branch=np.zeros((0, 3)), midpoints=np.zeros((0, 3)),
                         force_on_j=None, normal_force=np.zeros(0), container=box, bed_top=0.004, diameter=0.002)
    data = m.to_json()
    assert any("no contacts" in n for n in data["notes"])
    import json
    text = json.dumps(data, allow_nan=False)    # NaN-free: json refuses NaN with allow_nan=False
    assert "regions" in text


def test_the_measures_figure_is_drawn_for_a_lattice_and_for_an_empty_network(tmp_path):
    from contactnet.analysis.measure_plots import measures_figure
    d, cells = 0.002, 4
    points = (np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)], float) + 0.5) * d
    i, j, bond = neighbours_within(points, 1.01 * d)
    fn = np.linspace(0.1, 2.0, len(bond))
    box = Box("cuboid", (cells * d / 2, cells * d / 2), (cells * d / 2, cells * d / 2), 0.0)
    full = network_measures(positions=points, normals=bond / d, branch=bond, midpoints=0.5 * (points[i] + points[j]),
                            force_on_j=None, normal_force=fn, container=box, bed_top=cells * d, diameter=d)
    empty = network_measures(positions=points, normals=np.zeros((0, 3)), branch=np.zeros((0, 3)),
                             midpoints=np.zeros((0, 3)), force_on_j=None, normal_force=np.zeros(0),
                             container=box, bed_top=cells * d, diameter=d)
    for name, m, f in (("full", full, fn), ("empty", empty, np.zeros(0))):
        paths = measures_figure(m, f, tmp_path, footer="footer", stem=name)
        assert [p.suffix for p in paths] == [".png", ".pdf"]
        assert all(p.stat().st_size > 5000 for p in paths)
