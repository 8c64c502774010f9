"""Voronoi local packing fraction (issue 13, item 5) on configurations with a known answer:
the interior cells of FCC and HCP (π/(3√2) = 0.7405) and simple cubic (π/6) lattices, a lattice
that fills its box exactly (every cell d³, so the profile and every region are π/6), and the
cells' volumes summing to the container's, box and cylinder, a cylinder being a cylinder.

Tolerances: the cells are exact polyhedra computed in double precision (voro++ works to about
1e-10 of a cell's size), so 1e-9 relative bounds rounding; the polygonal cylinder wall has the
circle's area exactly, so the sum over cells meets π R² H to the same 1e-9.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from contactnet.analysis.stats import ContainerGeometry
from contactnet.analysis.voronoi import (VoronoiUnavailable, cylinder_facets, voronoi_cells, voronoi_summary)
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame

from test_network_measures import central, fcc, hcp, simple_cubic

D = 0.002
EXACT = 1e-9


def _box_around(points: np.ndarray, margin: float) -> tuple[np.ndarray, ContainerGeometry, float]:
    """Points shifted so that the cuboid [-h, h]² x [0, top] holds them with `margin` to spare."""
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    shifted = points - lo
    half = 0.5 * (hi - lo)
    shifted[:, :2] -= half[:2]
    box = ContainerGeometry("cuboid", (0.0, 0.0), (float(half[0]), float(half[1])), 0.0)
    return shifted, box, float(2 * half[2])


@pytest.mark.parametrize("lattice", ["fcc", "hcp", "sc"])
def test_interior_cells_of_lattices_have_their_packing_fraction(lattice):
    if lattice == "fcc":
        points, nn, expected = fcc(6, D * math.sqrt(2.0)), D, math.pi / (3 * math.sqrt(2))
    elif lattice == "hcp":
        points, nn, expected = hcp(10, D), D, math.pi / (3 * math.sqrt(2))
    else:
        points, nn, expected = simple_cubic(8, D), D, math.pi / 6
    points, box, top = _box_around(points, 0.3 * nn)
    # spheres touching their nearest neighbours: radius nn/2
    cells = voronoi_cells(points, np.full(len(points), nn / 2), box, top)
    # cells within 1.5 neighbour distances of the central particle lie more than 2 from every
    # surface of the lattice (which spans at least 8 of them), so their neighbours alone bound them
    inner = np.linalg.norm(points - points[central(points)], axis=1) < 1.5 * nn
    assert inner.sum() >= 8
    np.testing.assert_allclose(cells.local_fraction[inner], expected, rtol=EXACT)
    assert abs(expected - 0.7405) < 5e-5 or lattice == "sc"
    assert cells.cell_volume.sum() == pytest.approx(cells.container_volume, rel=EXACT)


def test_a_lattice_filling_its_box_has_pi_over_6_everywhere_in_every_region_and_slab():
    cells_per_side = 6
    points = simple_cubic(cells_per_side, D) + D / 2          # cell centres of a box of side 6 d
    points[:, :2] -= cells_per_side * D / 2
    box = ContainerGeometry.from_geometry("cuboid", cells_per_side * D / 2)
    summary = voronoi_summary(points, np.full(len(points), D / 2), box, cells_per_side * D, wall_layer=D)
    np.testing.assert_allclose(summary.packing.cell_volume, D ** 3, rtol=EXACT)
    for name in ("whole", "bulk", "wall_layer"):
        assert summary.regions[name]["packing_fraction"] == pytest.approx(math.pi / 6, rel=EXACT)
    # slabs of one diameter hold one lattice layer each
    assert len(summary.profile) == cells_per_side
    np.testing.assert_allclose(summary.profile, math.pi / 6, rtol=EXACT)
    # bulk: centres farther than 1 d from the walls, floor and top: the inner 4 x 4 x 4 layers
    assert summary.regions["bulk"]["n_particles"] == 4 ** 3
    assert summary.histogram["whole"].sum() == len(points)


def _random_bed(rng, radius_of_container: float, n: int, shape: str) -> tuple[np.ndarray, ContainerGeometry, float]:
    container = ContainerGeometry.from_geometry(shape, radius_of_container)
    top = 5 * D
    points = np.column_stack([rng.uniform(-radius_of_container, radius_of_container, (4 * n, 2)),
                              rng.uniform(0, top, 4 * n)])
    inside = np.hypot(points[:, 0], points[:, 1]) < radius_of_container if shape == "cylinder" else \
        np.all(np.abs(points[:, :2]) < radius_of_container, axis=1)
    return points[inside][:n], container, top


@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_cells_sum_to_the_container_volume(shape):
    rng = np.random.default_rng(4)
    radius = 5 * D
    points, container, top = _random_bed(rng, radius, 600, shape)
    cells = voronoi_cells(points, np.full(len(points), 0.1 * D), container, top)
    area = math.pi * radius ** 2 if shape == "cylinder" else 4 * radius ** 2
    assert cells.container_volume == pytest.approx(area * top, rel=1e-15)
    assert cells.cell_volume.sum() == pytest.approx(area * top, rel=EXACT)
    assert np.all(cells.cell_volume > 0)
    assert (cells.clipped > 0) == (shape == "cylinder")


def test_a_lone_particle_in_a_cylinder_owns_the_cylinder_not_its_bounding_box():
    radius, top = 4 * D, 3 * D
    cylinder = ContainerGeometry.from_geometry("cylinder", radius)
    cells = voronoi_cells(np.array([[0.3 * D, -0.2 * D, D]]), np.array([D / 2]), cylinder, top)
    assert cells.clipped == 1
    assert cells.cell_volume[0] == pytest.approx(math.pi * radius ** 2 * top, rel=EXACT)


def test_the_wall_polygon_has_the_circles_area_and_stays_close_to_it():
    radius = 10.3 * D
    wall = cylinder_facets(radius)
    k = wall.facets
    assert k * wall.apothem ** 2 * math.tan(math.pi / k) == pytest.approx(math.pi * radius ** 2, rel=1e-14)
    # between the inscribed and circumscribed polygons: the deviation is below the sagitta R (1 - cos π/K)
    assert 0 < wall.max_radial_deviation < radius * (1 - math.cos(math.pi / k)) / math.cos(math.pi / k)
    assert wall.max_radial_deviation < 1e-3 * D


def test_a_centre_outside_the_container_is_a_located_error():
    cylinder = ContainerGeometry.from_geometry("cylinder", 3 * D)
    with pytest.raises(ContactnetError) as info:
        voronoi_cells(np.array([[0.0, 0.0, D], [2.9 * D, 2.9 * D, D]]), np.full(2, D / 2), cylinder, 2 * D)
    assert "outside the container" in info.value.what and "index 1" in info.value.what
    assert "cylinder" in info.value.where


def test_without_pyvoro2_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyvoro2", None)        # makes `import pyvoro2` fail
    box = ContainerGeometry.from_geometry("cuboid", 2 * D)
    with pytest.raises(VoronoiUnavailable) as info:
        voronoi_cells(np.array([[0.0, 0.0, D]]), np.array([D / 2]), box, 2 * D)
    assert "pyvoro2" in info.value.what and "pip install" in info.value.fix


def _filled_box_frame():
    from contactnet.io.frames import AtomFrame

    cells_per_side = 5
    points = simple_cubic(cells_per_side, D) + D / 2
    points[:, :2] -= cells_per_side * D / 2
    # touching spheres: the bed's top (the lid) is the top of the last layer of cells, each cell d³
    atoms = AtomFrame(3, np.arange(1, len(points) + 1), points, np.full(len(points), D / 2))
    return atoms, ContainerGeometry.from_geometry("cuboid", cells_per_side * D / 2)


def test_an_analysis_carries_the_voronoi_fraction_to_summary_and_paraview(tmp_path):
    import json

    import meshio

    from contactnet.analysis.pipeline import analyze_frames

    atoms, box = _filled_box_frame()
    analyze_frames(atoms, None, tmp_path, container=box, bootstrap=2, figures=False, progress=lambda _m: None)
    summary = json.loads((tmp_path / "summary.json").read_text())
    voronoi = summary["network_measures"]["voronoi"]
    assert voronoi["regions"]["whole"]["packing_fraction"] == pytest.approx(math.pi / 6, rel=EXACT)
    assert voronoi["cell_volume_sum"] == pytest.approx(voronoi["container_volume"], rel=EXACT)
    particles = meshio.read(tmp_path / "particles.vtu")
    np.testing.assert_allclose(particles.point_data["voronoi_fraction"], math.pi / 6, rtol=EXACT)
    np.testing.assert_allclose(particles.point_data["voronoi_volume"], D ** 3, rtol=EXACT)


def test_without_pyvoro2_an_analysis_notes_it_and_keeps_the_other_measures(monkeypatch):
    from contactnet.analysis.pipeline import analyze_frames

    monkeypatch.setitem(sys.modules, "pyvoro2", None)
    atoms, box = _filled_box_frame()
    messages = []
    result = analyze_frames(atoms, None, None, container=box, bootstrap=2, figures=False, progress=messages.append)
    assert result.measures.voronoi is None and result.summary["network_measures"]["voronoi"] is None
    assert any("pyvoro2" in note and "pip install" in note for note in result.notes)
    assert any("pyvoro2" in m for m in messages)
    assert result.summary["network_measures"]["bond_order"]["mean_q6"] is not None


def test_a_time_series_has_the_voronoi_fraction_and_mechanical_coordination_per_frame(tmp_path):
    from dataclasses import replace

    from contactnet.analysis.timeseries import analyze_series
    from contactnet.io import write_atom_dump

    atoms, box = _filled_box_frame()
    dump = tmp_path / "atoms.dump"
    for k, step in enumerate((10, 20)):
        write_atom_dump(dump, replace(atoms, timestep=step), columns=("id", "x", "y", "z", "radius"), append=k > 0)
    series = analyze_series([dump], tmp_path / "series", container=box, figures=False, show_progress=False)
    table = series.table
    assert table["timestep"].tolist() == [10, 20]
    np.testing.assert_allclose(table["voronoi_packing_fraction"], math.pi / 6, rtol=EXACT)
    # a 5³ simple cubic lattice: every site has at least 3 contacts, no rattler at the default 2
    assert table["rattler_fraction"].tolist() == [0.0, 0.0]
    np.testing.assert_allclose(table["mechanical_coordination_number"], 2 * 3 * 25 * 4 / 125, rtol=1e-12)


def _jittered_cube(side: int, seed: int):
    grid = np.array([[i, j, k] for i in range(side) for j in range(side) for k in range(side)], float)
    points = (grid + 0.5) * D + np.random.default_rng(seed).normal(scale=0.05 * D, size=grid.shape)
    points[:, :2] -= side * D / 2
    return points, ContainerGeometry.from_geometry("cuboid", side * D / 2), side * D


def test_the_direct_tessellation_gives_pyvoro2_computes_cells(monkeypatch):
    """voronoi._tessellate calls voro++ as pyvoro2.compute does, without its Python checks: the
    same cells, to the bit (the same C++ on the same doubles), as the public call it falls back to."""
    import pyvoro2

    points, box, top = _jittered_cube(7, seed=3)
    radii = np.full(len(points), D / 2)
    with monkeypatch.context() as patch:             # the direct call does not go through compute
        patch.setattr(pyvoro2, "compute", None)
        direct = voronoi_cells(points, radii, box, top).cell_volume
    monkeypatch.setitem(sys.modules, "pyvoro2._core", None)   # a pyvoro2 without the internals: the public call
    public = voronoi_cells(points, radii, box, top).cell_volume
    np.testing.assert_array_equal(direct, public)
    assert direct.sum() == pytest.approx(box.half_widths[0] * box.half_widths[1] * 4 * top, rel=EXACT)


def test_centres_voro_cannot_resolve_are_a_clear_error():
    points, box, top = _jittered_cube(4, seed=4)
    points[5] = points[4] + [0.3e-5 * D, 0.0, 0.0]   # within voro++'s 1e-5 diameters
    with pytest.raises(ContactnetError, match="closer than 1e-05 mean diameters.*indices 4 and 5"):
        voronoi_cells(points, np.full(len(points), D / 2), box, top)


def test_voronoi_off_and_auto_above_its_limit_are_said_in_summary_and_notes(monkeypatch):
    """--voronoi off, and auto above VORONOI_AUTO_LIMIT particles, leave the Voronoi packing out
    and say why; on computes it whatever the size; the other measures are the same."""
    from contactnet.analysis import voronoi_choice
    from contactnet.analysis.pipeline import analyze_frames

    points, box, top = _jittered_cube(5, seed=5)
    atoms = AtomFrame(0, np.arange(1, len(points) + 1), points, np.full(len(points), D / 2 * 0.999))
    run = lambda choice: analyze_frames(atoms, None, None, container=box, bootstrap=10, figures=False,
                                        progress=lambda _m: None, voronoi=choice)
    on, off = run("on"), run("off")
    assert on.measures.voronoi is not None and on.summary["voronoi_choice"]["computed"] is True
    assert off.measures.voronoi is None and off.summary["network_measures"]["voronoi"] is None
    assert off.summary["voronoi_choice"] == {"option": "off", "computed": False,
                                             "auto_limit_particles": voronoi_choice.VORONOI_AUTO_LIMIT,
                                             "skipped_because": "no Voronoi packing fraction: --voronoi off"}
    assert off.summary["network_measures"]["bond_order"] == on.summary["network_measures"]["bond_order"]
    assert run("auto").measures.voronoi is not None                  # 125 particles: below the limit
    monkeypatch.setattr(voronoi_choice, "VORONOI_AUTO_LIMIT", len(points) - 1)
    auto = run("auto")
    assert auto.measures.voronoi is None
    assert any(f"{len(points)} particles is more than --voronoi auto's {len(points) - 1}" in n for n in auto.notes)
    assert run("on").measures.voronoi is not None


def test_an_unknown_voronoi_choice_is_a_located_error():
    from contactnet.analysis.voronoi_choice import voronoi_choice

    with pytest.raises(ContactnetError) as info:
        voronoi_choice("yes", 10)
    assert info.value.where == "--voronoi" and "auto, on or off" in info.value.fix


def test_a_cell_crossing_one_facet_is_cut_at_that_facet():
    """A box cell [a - 0.5, a + 0.5] x [-0.2, 0.2] x [0, 1] against a square wall (4 facets,
    apothem a): only the facet x = a cuts it, leaving half, 0.2 (exact up to rounding)."""
    from contactnet.analysis.voronoi import PolygonWall, _clipped_volume

    a = 3.0
    corners = np.array([[x, y, z] for x in (a - 0.5, a + 0.5) for y in (-0.2, 0.2) for z in (0.0, 1.0)])
    volume = _clipped_volume(corners, np.array([a - 0.25, 0.0, 0.5]), PolygonWall(4, a, 0.0), np.zeros(2))
    assert volume == pytest.approx(0.2, rel=EXACT)


@pytest.mark.parametrize("search", ["numpy", "k-d tree"])
def test_centres_voro_cannot_resolve_are_named(search, monkeypatch):
    """Two centres closer than voro++'s resolution (1e-5 mean diameters) are an error naming the
    first pair, found by either neighbour search (order.neighbours_within)."""
    from contactnet.analysis import touching
    monkeypatch.setattr(touching, "SMALL_SPHERES", 2**62 if search == "numpy" else -1)
    points = simple_cubic(4, 1.0)
    points[7] = points[3] + [0.0, 0.0, 5e-6]           # 5e-6 diameters from particle 3
    points, box, top = _box_around(points, 1.0)
    with pytest.raises(ContactnetError, match=r"1 pair\(s\) of particle centres[\s\S]*indices 3 and 7"):
        voronoi_cells(points, np.full(len(points), 0.5), box, top)
