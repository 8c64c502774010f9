"""Mesh walls in LIGGGHTS on smoke cases: the wall contacts of a settled bed balance its weight,
count in the coordination, and leave their files; the hopper silo runs with its user STL."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.pipeline import analyze_run
from contactnet.case import load_case
from contactnet.case.container_mesh import read_mesh
from contactnet.engines import run_case
from contactnet.io.wall_contacts import read_wall_contacts

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[1]
CYLINDER = (ROOT / "cases/smoke/cylinder_in_volume.toml").read_text()


@pytest.fixture(scope="module")
def mesh_run(tmp_path_factory):
    """The smoke cylinder (300 spheres) with mesh walls, settled and analysed (~5 s)."""
    folder = tmp_path_factory.mktemp("mesh_walls")
    path = folder / "cylinder_mesh.toml"
    path.write_text(CYLINDER.replace('shape = "cylinder"', 'shape = "cylinder"\nwalls = "mesh"'))
    case = load_case(path)
    record = run_case(case, folder / "run", engine="liggghts", progress=False)
    assert record.status == "settled"
    result = analyze_run(folder / "run", figures=True, bootstrap=10, progress=lambda _m: None)
    return case, folder / "run", result


def test_wall_contacts_are_dumped_and_read(mesh_run):
    case, run, _ = mesh_run
    record = json.loads((run / "run.json").read_text())
    assert record["extra"]["walls_pattern"] == "post/walls_*.dump"
    walls = read_wall_contacts(run / record["extra"]["walls_pattern"], keywords=record["extra"]["wall_keywords"])
    mesh = read_mesh(run / "container.stl")
    assert walls.n > 0 and walls.triangle_id.max() < mesh.triangles.shape[0] and np.all(walls.mesh_id == 0)
    # the contact point lies one radius minus the overlap from the particle's centre
    reach = np.linalg.norm(walls.contact_point - walls.particle_position, axis=1)
    assert np.allclose(reach, case.particles.radius - walls.delta, rtol=1e-9, atol=1e-12)


def test_floor_and_wall_loads_balance_the_weight(mesh_run):
    case, _, result = mesh_run
    loads = result.walls.loads
    weight = case.particles.count * case.particles.mass * case.gravity
    assert loads.weight == pytest.approx(weight, rel=1e-9)
    # a settled bed (fastest particle < 0.01 m/s) is at rest to far better than 1 %: the walls
    # carry its whole weight, floor and side walls together
    assert abs(loads.balance) < 0.01
    # issue 13's check: the floor's mean vertical stress is the weight per unit floor area less
    # the share the side walls carry by friction (their vertical load). The floor and the side
    # walls are told apart by the triangles the contacts name, and the floor's area is the
    # 48-gon's; 2 % is the tolerance (the residual is the 1 % balance at most)
    floor_stress = loads.floor_load / loads.floor_area
    assert floor_stress == pytest.approx((weight - loads.wall_load) / loads.floor_area, rel=0.02)
    polygon = 48 / (2 * math.pi) * math.sin(2 * math.pi / 48)
    radius = case.container.width_in_diameters * case.particles.diameter / 2
    assert loads.floor_area == pytest.approx(math.pi * radius ** 2 * polygon, rel=1e-6)


def test_wall_contacts_count_in_the_coordination(mesh_run):
    _, _, result = mesh_run
    walls = result.walls
    n = result.atoms.n
    assert result.coordination.wall_contacts == walls.contacts.n > 0
    assert result.coordination.mean == pytest.approx((2 * result.contacts.n + walls.contacts.n) / n, rel=1e-12)
    assert np.array_equal(result.coordination.per_particle - walls.per_particle,
                          np.bincount(result.contacts.index_i, minlength=n) + np.bincount(result.contacts.index_j,
                                                                                          minlength=n))


def test_wall_outputs_are_written(mesh_run):
    _, run, result = mesh_run
    out = run / "analysis"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["walls"]["available"] and summary["walls"]["n_wall_contacts"] == result.walls.contacts.n
    assert abs(summary["walls"]["loads"]["balance"]) < 0.01
    assert (out / "wall_contacts.vtu").is_file() and (out / f"wall_loads_{result.atoms.timestep}.png").is_file()
    with np.load(out / "wall_map.npz") as m:
        assert int(m["counts"].sum()) == result.walls.contacts.n     # each normal once (not symmetrised)


@pytest.mark.slow
def test_primitive_walls_say_why_there_are_no_wall_loads(tmp_path):
    case = load_case(ROOT / "cases/smoke/cylinder_in_volume.toml")
    run_case(case, tmp_path / "run", engine="liggghts", progress=False)
    result = analyze_run(tmp_path / "run", figures=False, bootstrap=5, progress=lambda _m: None)
    assert result.walls is None and result.summary["walls"]["available"] is False
    assert 'container.walls = "mesh"' in result.summary["walls"]["why"]
    assert result.coordination.wall_contacts == 0


@pytest.mark.slow
def test_hopper_silo_runs_with_its_stl(tmp_path):
    case = load_case(ROOT / "cases/examples/hopper_silo_smoke.toml")
    record = run_case(case, tmp_path / "run", engine="liggghts", progress=False)
    assert record.status == "settled" and record.particles_final == case.particles.count
    result = analyze_run(tmp_path / "run", figures=False, bootstrap=5, progress=lambda _m: None)
    loads = result.walls.loads
    assert abs(loads.balance) < 0.01
    # the bed rests on the outlet plate and the cone: both carry a share of its weight
    assert loads.floor_load > 0 and loads.wall_load > 0
    atoms = result.atoms
    # every sphere is inside the silo: above the cone (radius 4 mm at z = 0 to 12 mm at 15 mm)
    r_xy = np.hypot(atoms.positions[:, 0], atoms.positions[:, 1])
    cone = 0.004 + (0.012 - 0.004) * np.clip(atoms.positions[:, 2] / 0.015, 0, 1)
    # a sphere touching the cone is about one radius inside it horizontally; the 32-gon's chords
    # are cos(π/32) = 0.995 of its radius
    assert np.all(r_xy <= cone + 1e-6)
