"""Containers as meshes: generated cuboid and cylinder, a user's STL checked (holes, units, outlet),
the mini DEM's refusal, and the Janssen fit on a synthetic wall-stress profile."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.janssen import fit_janssen, janssen_stress
from contactnet.case import load_case
from contactnet.case.container_mesh import (TriangleMesh, cuboid_mesh, cylinder_mesh, enclosed_volume,
                                            hopper_silo_mesh, open_edges, radius_profile, read_mesh, write_stl)
from contactnet.errors import ContactnetError

CASE = """name = "silo"
seed = 15485863
[particles]
count = {count}
diameter = 0.002
material = "rapeseed"
friction = 0.3
[container]
shape = "mesh"
file = "{file}"
units = "{units}"
[filling]
method = "in_volume"
fill_height_in_diameters = {fill}
[effects]
enabled = ["gravity", "walls", "friction"]
"""


def _case(tmp_path: Path, mesh: TriangleMesh, units: str = "m", count: int = 100, fill: float = 20) -> Path:
    write_stl(tmp_path / "silo.stl", mesh)
    path = tmp_path / "silo.toml"
    path.write_text(CASE.format(count=count, file="silo.stl", units=units, fill=fill))
    return path


def test_generated_containers_are_closed_but_for_the_top_and_hold_their_volume(tmp_path):
    cyl = cylinder_mesh(0.01, 0.03)
    # a 48-gon's area is (n/2π) sin(2π/n) of the circle's: 0.99715, exact for the polygon
    polygon = 48 / (2 * math.pi) * math.sin(2 * math.pi / 48)
    assert enclosed_volume(cyl) == pytest.approx(math.pi * 0.01 ** 2 * 0.03 * polygon, rel=1e-12)
    assert enclosed_volume(cuboid_mesh(0.01, 0.03)) == pytest.approx(0.02 ** 2 * 0.03, rel=1e-12)
    rim = cyl.points[open_edges(cyl)][:, :, 2]
    assert np.all(rim == 0.03)                 # the only hole is the open top
    back = read_mesh(write_stl(tmp_path / "c.stl", cyl))
    assert back.triangles.shape == cyl.triangles.shape and len(open_edges(back)) == 48
    assert enclosed_volume(back) == pytest.approx(enclosed_volume(cyl), rel=1e-6)   # STL is float32


def test_hopper_radius_profile_follows_the_cone():
    silo = hopper_silo_mesh(0.01, 0.05, 0.01, 0.003)
    r = radius_profile(silo, np.array([0.0, 0.005, 0.03]))
    # crossings on the cone's edges: the linear radius from 3 mm to 10 mm (chords of the 48-gon
    # are within cos(π/48) = 0.9979 of it)
    assert r[0] == pytest.approx(0.003, rel=1e-9)
    assert r[1] == pytest.approx(0.0065, rel=3e-3)
    assert r[2] == pytest.approx(0.01, rel=3e-3)


def test_user_mesh_case_reads_moves_and_sizes_the_container(tmp_path):
    silo = hopper_silo_mesh(0.01, 0.05, 0.01, 0.003).translated([0.1, -0.2, 0.3])
    case = load_case(_case(tmp_path, silo.scaled(1000.0), units="mm"))
    c = case.container
    assert c.shape == "mesh" and c.mesh_walls and c.mesh_file == "silo.stl"
    assert c.mesh.points[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert c.height_in_diameters == pytest.approx(25.0, rel=1e-6)
    assert c.width_in_diameters == pytest.approx(10.0, rel=1e-6)


def test_open_mesh_is_refused_with_the_hole(tmp_path):
    silo = hopper_silo_mesh(0.01, 0.05, 0.01, 0.003)
    holed = TriangleMesh(silo.points, silo.triangles[1:])      # the outlet plate loses a triangle
    with pytest.raises(ContactnetError) as err:
        load_case(_case(tmp_path, holed))
    assert "open below its rim" in err.value.what and "container.file" in err.value.where
    assert "close the mesh" in err.value.fix


def test_mesh_in_wrong_units_is_refused(tmp_path):
    silo = hopper_silo_mesh(0.01, 0.05, 0.01, 0.003)
    with pytest.raises(ContactnetError) as err:
        load_case(_case(tmp_path, silo.scaled(1000.0), units="m"))     # drawn in mm, read as m
    assert "too large" in err.value.what and "container.units" in err.value.where
    assert 'units = "mm"' in err.value.fix
    with pytest.raises(ContactnetError) as err:
        load_case(_case(tmp_path, silo, units="mm"))                 # drawn in m, read as mm
    assert "too small" in err.value.what


def test_particles_larger_than_the_outlet_are_refused(tmp_path):
    silo = hopper_silo_mesh(0.01, 0.05, 0.01, 0.0009)     # outlet 1.8 mm across, particles 2 mm
    with pytest.raises(ContactnetError) as err:
        load_case(_case(tmp_path, silo))
    assert "outlet" in err.value.what and "narrower than one particle" in err.value.what
    assert "container.file" in err.value.where


def test_missing_mesh_file_is_located(tmp_path):
    path = tmp_path / "silo.toml"
    path.write_text(CASE.format(count=10, file="nowhere.stl", units="m", fill=20))
    with pytest.raises(ContactnetError) as err:
        load_case(path)
    assert "does not exist" in err.value.what and "line 10" in err.value.where


def test_minidem_refuses_a_user_mesh_by_name(tmp_path):
    from contactnet.engines.minidem.scene import refuse_unsupported
    case = load_case(_case(tmp_path, hopper_silo_mesh(0.01, 0.05, 0.01, 0.003)))
    with pytest.raises(ContactnetError) as err:
        refuse_unsupported(case)
    assert "silo.stl" in err.value.what and "container.file" in err.value.where


def test_janssen_fit_recovers_K_and_wall_friction_from_noisy_profile():
    K, mu_w, rho_b, g, r_h = 0.45, 0.3, 600.0, 9.81, 0.005
    depth = np.linspace(0.002, 0.2, 40)          # 40 bands down to 12 decay lengths (z0 = 37 mm)
    exact = janssen_stress(depth, K, mu_w, rho_b, g, r_h)
    noisy = exact * (1.0 + 0.02 * np.random.default_rng(7).standard_normal(depth.size))
    fit = fit_janssen(depth, noisy, rho_b, g, r_h)
    # 2 % noise on 40 points: the fitted σ_∞ is good to ~0.5 %, z0 to ~2 %; 5 % on K and 2 % on
    # mu_w are several standard errors, and the fit's own errors must say so
    assert fit.mu_w == pytest.approx(mu_w, rel=0.02)
    assert fit.K == pytest.approx(K, rel=0.05)
    assert abs(fit.K - K) < 4 * fit.K_error and abs(fit.mu_w - mu_w) < 4 * fit.mu_w_error
    assert fit.saturation_depth == pytest.approx(math.log(20) * r_h / (K * mu_w), rel=0.05)
    exact_fit = fit_janssen(depth, exact, rho_b, g, r_h)
    assert exact_fit.K == pytest.approx(K, rel=1e-6) and exact_fit.mu_w == pytest.approx(mu_w, rel=1e-6)


def test_expected_fill_height_of_a_hopper_counts_the_cone(tmp_path):
    from contactnet.case import expected_fill_height
    from contactnet.case.model import POURED_PACKING
    silo = hopper_silo_mesh(12.0, 60.0, 15.0, 4.0)        # mm
    case = load_case(_case(tmp_path, silo, units="mm", count=300))
    bed = 300 * math.pi / 6 * 0.002 ** 3 / POURED_PACKING
    # the frustum of the cone holds π h (r² + r R + R²)/3, the 48-gon's share of it
    polygon = 48 / (2 * math.pi) * math.sin(2 * math.pi / 48)
    frustum = math.pi * 0.015 * (0.004 ** 2 + 0.004 * 0.012 + 0.012 ** 2) / 3 * polygon
    assert bed < frustum
    h = expected_fill_height(case)
    # the frustum up to h: radius r + (R - r) h / H; the bisection stops at 1e-6 of the height
    r_h = 0.004 + 0.008 * h / 0.015
    assert math.pi * h * (0.004 ** 2 + 0.004 * r_h + r_h ** 2) / 3 * polygon == pytest.approx(bed, rel=1e-4)


def test_wall_loads_of_known_contacts_on_a_cylinder():
    from contactnet.analysis.wall_loads import wall_loads
    from contactnet.io.wall_contacts import WallContactFrame
    R, H, r = 0.01, 0.04, 0.001
    mesh = cylinder_mesh(R, H)                 # triangles 0..47: the floor; then the side wall
    a = math.radians(30.0)                     # sector 0 of 4 (0-90°), band 1 of 4 (10-20 mm)
    side_point = np.array([R * math.cos(a), R * math.sin(a), 0.015])
    centre = side_point - r * np.array([math.cos(a), math.sin(a), 0.0])
    F, tau, floor = 2e-3, 5e-4, 7e-3           # N: pressed on the wall, held up by it, on the floor
    contacts = WallContactFrame(
        1, np.array([1, 2]), np.array([60, 3]), np.array([0, 0]),
        np.array([side_point, [0.0, 0.0, 0.0]]), np.array([centre, [0.0, 0.0, r]]),
        np.array([[-F * math.cos(a), -F * math.sin(a), tau], [0.0, 0.0, floor]]))
    loads = wall_loads(contacts, mesh, weight=floor + tau, surface=0.04, band_height=0.01, sectors=4)
    # a quarter of the 48-gon's perimeter times the band height
    area = 48 * 2 * R * math.sin(math.pi / 48) * 0.01 / 4
    assert loads.area[1] == pytest.approx([area] * 4, rel=1e-12)
    assert loads.normal_stress[1, 0] == pytest.approx(F / area, rel=1e-12)
    assert loads.shear_stress[1, 0] == pytest.approx(tau / area, rel=1e-12)
    assert np.all(loads.normal_stress[[0, 2, 3]] == 0) and np.all(loads.normal_stress[1, 1:] == 0)
    assert loads.band_normal_stress[1] == pytest.approx(F / (4 * area), rel=1e-12)
    assert loads.floor_load == pytest.approx(floor) and loads.wall_load == pytest.approx(tau)
    assert loads.balance == pytest.approx(0.0, abs=1e-12)
    assert loads.mobilised_friction == pytest.approx(tau / F, rel=1e-12)
    assert loads.floor_area == pytest.approx(math.pi * R ** 2 * 48 / (2 * math.pi) * math.sin(2 * math.pi / 48))


def test_ascii_stl_is_the_file_meshio_writes(tmp_path):
    # write_stl writes ASCII STL itself (meshio is slow to import); the file must be meshio's own,
    # byte for byte (decks written before and after refer to the same walls), for generated
    # meshes and for one with irregular coordinates (the number formatting is what could differ)
    import meshio

    rng = np.random.default_rng(3)
    jittered = TriangleMesh(cuboid_mesh(0.01, 0.03).points * (1 + 1e-3 * rng.standard_normal((1, 3))),
                            cuboid_mesh(0.01, 0.03).triangles)
    for k, mesh in enumerate((cylinder_mesh(0.01, 0.03), hopper_silo_mesh(0.01, 0.05, 0.01, 0.003), jittered)):
        ours = write_stl(tmp_path / f"ours{k}.stl", mesh)
        theirs = tmp_path / f"meshio{k}.stl"
        meshio.write_points_cells(str(theirs), mesh.points, [("triangle", mesh.triangles)], file_format="stl")
        assert ours.read_bytes() == theirs.read_bytes()
