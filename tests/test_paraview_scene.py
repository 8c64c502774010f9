"""ParaView files: contact force vectors (normal and tangential parts), the container as a
surface, and .pvd series over frames."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

import contactnet
from contactnet.analysis.stats import ContainerGeometry
from contactnet.analysis.timeseries import analyze_series
from contactnet.analysis.vtk_scene import (CYLINDER_SEGMENTS, container_surface, normal_force_vectors,
                                           tangential_force_vectors)
from contactnet.io import read_contacts


def _area(grid) -> float:
    tri = grid.points[grid.cells]
    return float(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


def test_force_vectors_split_the_solver_force():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    t = np.cross(n, rng.normal(size=(50, 3)))          # perpendicular to n
    fn, ft = rng.uniform(0.1, 2.0, 50), rng.uniform(0.0, 0.5, 50)
    on_j = fn[:, None] * n + ft[:, None] * t
    normal = normal_force_vectors(n, fn)
    tangential = tangential_force_vectors(n, -on_j)    # the pair dump's force acts on i
    np.testing.assert_allclose(normal + tangential, on_j, atol=1e-12)   # round-off of a few products
    np.testing.assert_allclose(np.sum(tangential * n, axis=1), 0.0, atol=1e-12)
    assert np.all(tangential_force_vectors(n, None) == 0.0)
    assert np.all(normal_force_vectors(n, np.full(50, np.nan)) == 0.0)


def test_container_surfaces_have_the_container_area():
    hx, hy, h = 0.01, 0.02, 0.05
    cuboid = container_surface(ContainerGeometry("cuboid", (0.0, 0.0), (hx, hy), 0.0), h)
    assert _area(cuboid) == pytest.approx(4 * hx * hy + 2 * (2 * hx + 2 * hy) * h, rel=1e-12)
    r = 0.01
    cylinder = container_surface(ContainerGeometry.from_geometry("cylinder", r, height=h), h)
    wall = cylinder.points[:2 * CYLINDER_SEGMENTS]
    np.testing.assert_allclose(np.hypot(wall[:, 0], wall[:, 1]), r, rtol=1e-12)
    # a 64-gon's perimeter and area fall short of the circle's by 0.16 % and 0.32 %
    assert _area(cylinder) == pytest.approx(2 * math.pi * r * h + math.pi * r * r, rel=4e-3)
    assert cylinder.points[:, 2].min() == 0.0 and cylinder.points[:, 2].max() == h


@pytest.fixture(scope="module")
def frames_run(tmp_path_factory):
    # 120 spheres in the smoke cylinder: a few layers, so particles touch (60 in the cuboid make one layer)
    case = contactnet.load_case("smoke/cylinder_in_volume").replace({"particles.count": 120, "output.every": 0.05})
    return contactnet.run(case, tmp_path_factory.mktemp("pv") / "run", engine="minidem")


def test_analysis_writes_vectors_and_the_container(frames_run):
    analysis = contactnet.analyze(frames_run, figures=False, bootstrap=2)
    out = analysis.out
    contacts = meshio.read(out / "contacts.vtu")
    total = contacts.cell_data["normal_force_vector"][0] + contacts.cell_data["tangential_force_vector"][0]
    record = frames_run.record
    pairs = read_contacts(str(frames_run.folder / record.pairs_pattern), keywords=record.pair_keywords)
    # the contact lines are the pair dump's rows: their force on j is minus the dump's force on i
    np.testing.assert_allclose(total, -pairs.force, rtol=1e-9, atol=1e-15)
    assert np.abs(contacts.cell_data["tangential_force_vector"][0]).max() > 0.0      # friction is on
    surface = meshio.read(out / "container.vtu")
    d = 0.002
    case = contactnet.load_case("smoke/cylinder_in_volume")
    assert surface.points[:, 2].max() == pytest.approx(case.container.height_in_diameters * d, rel=1e-12)
    radius = np.hypot(surface.points[:, 0], surface.points[:, 1]).max()
    assert radius == pytest.approx(case.container.width_in_diameters * d / 2, rel=1e-12)


def test_a_series_has_pvd_collections_and_one_container(frames_run, tmp_path):
    series = analyze_series([frames_run.folder], tmp_path / "series", frames="all", figures=False)
    steps = list(series.table["timestep"])
    assert len(steps) >= 3
    for name in ("particles_pvd", "contacts_pvd"):
        datasets = ET.parse(series.files[name]).getroot().findall(".//DataSet")
        assert len(datasets) == len(steps)
        last = meshio.read(series.files[name].parent / datasets[-1].get("file"))
        if name == "contacts_pvd":
            assert "normal_force_vector" in last.cell_data and "tangential_force_vector" in last.cell_data
    assert series.files["container_vtu"].is_file()
