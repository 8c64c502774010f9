"""The settlement step ([settlement]: lower the floor once the fill has settled, settle again):
the case key and its refusals, the fingerprint of earlier cases, the deck's two meshes and
floor drop, the container the analysis reads, and the mini DEM's refusal."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.walls import in_container_mesh
from contactnet.case import load_case, parse_case
from contactnet.case.container_mesh import read_mesh
from contactnet.case.fingerprint import case_hash
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.minidem.scene import refuse_unsupported
from contactnet.errors import ContactnetError
from contactnet.io.wall_contacts import WallContactFrame
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
TALL = ROOT / "cases" / "examples" / "tall_silo_smoke.toml"
TEXT = TALL.read_text()


def with_settlement(body: str, text: str = TEXT) -> str:
    """The tall silo with its [settlement] section replaced by `body`."""
    return re.sub(r"\[settlement\][^\[]*", "[settlement]\n" + body + "\n\n", text + "\n")


def test_the_tall_silo_lowers_its_floor_half_a_diameter():
    case = load_case(TALL)
    assert case.settlement is not None
    assert case.settlement.drop(case.particles.diameter) == pytest.approx(0.5 * case.particles.diameter)
    # a tall narrow silo: the brief's height / width >= 4, at most 800 spheres
    assert case.container.height_in_diameters / case.container.width_in_diameters >= 4
    assert case.particles.count <= 800


@pytest.mark.parametrize("body, key, words", [
    ("floor_drop_in_diameters = -0.5", "settlement.floor_drop_in_diameters", "not physical"),
    ("floor_drop_in_diameters = 0", "settlement.floor_drop_in_diameters", "not physical"),
    ("floor_drop_in_diameters = 2.5", "settlement.floor_drop_in_diameters", "discharges the bed"),
    ("floor_speed = 0.01", "settlement", "missing required key 'floor_drop_in_diameters'"),
    ("floor_drop_in_diameters = 0.5\nfloor_speed = 0", "settlement.floor_speed", "not physical"),
    ("floor_drop_in_diameters = 0.5\nfloor_speed = 0.5", "settlement.floor_speed", "fall off the floor"),
    ("floor_drop_in_diameters = 0.5\nfloor_lift = 1", "settlement.floor_lift", "unknown key"),
])
def test_a_bad_settlement_is_refused_at_its_key(body, key, words):
    with pytest.raises(ContactnetError) as err:
        parse_case(with_settlement(body), "tall.toml")
    assert key in err.value.where and words in err.value.what


def test_a_settlement_needs_mesh_walls_gravity_and_a_generated_container():
    primitive = TEXT.replace('walls = "mesh"', 'walls = "primitive"')
    with pytest.raises(ContactnetError, match="move/mesh") as err:
        parse_case(primitive, "tall.toml")
    assert 'container.walls = "mesh"' in err.value.fix
    weightless = TEXT.replace('enabled = ["gravity", "walls", "friction"]', 'enabled = ["walls", "friction"]')
    with pytest.raises(ContactnetError, match="gravity effect"):
        parse_case(weightless, "tall.toml")
    hopper = (ROOT / "cases/examples/hopper_silo_smoke.toml").read_text()
    with pytest.raises(ContactnetError, match="user's mesh") as err:
        parse_case(hopper + "\n[settlement]\nfloor_drop_in_diameters = 0.5\n", ROOT / "cases/examples/hopper.toml")
    assert "settlement" in err.value.where


def test_check_refuses_a_bad_settlement_with_exit_status_2_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(with_settlement("floor_drop_in_diameters = 3"))
    out = subprocess.run([sys.executable, "-m", "contactnet", "check", str(bad)], capture_output=True, text=True)
    assert out.returncode == 2
    assert "settlement.floor_drop_in_diameters" in out.stderr and "Traceback" not in out.stderr


# Hashes of shipped cases computed with main at 0fb6eed, before cases had a settlement field:
# a case without [settlement] must keep them (its runs stay reusable). (The paper's in-volume
# cases left this list when their time step went to 0.05 t_R, issue 18: their hash changed by design.)
EARLIER_HASHES = {"examples/annotated.toml": "e88fb98e07f3283c", "examples/hopper_silo_smoke.toml": "ba4c01e2b019dd5d",
                  "paper/cylinder_dispersed.toml": "fea97e2f529cbaee", "smoke/cuboid_centric.toml": "5211f5403334afbb"}


def test_cases_without_a_settlement_keep_their_hash_and_one_with_it_differs():
    for name, digest in EARLIER_HASHES.items():
        assert case_hash(load_case(ROOT / "cases" / name)) == digest, name
    without = parse_case(re.sub(r"\[settlement\][^\[]*", "", TEXT), "tall.toml")
    assert without.settlement is None
    assert case_hash(without) != case_hash(load_case(TALL))


def test_the_deck_lowers_a_floor_mesh_of_its_own_by_the_drop(tmp_path):
    case = load_case(TALL)
    params = derive(case)
    d, drop = case.particles.diameter, case.settlement.drop(case.particles.diameter)
    deck = render_deck(case, params, tmp_path).text
    assert "fix             container all mesh/surface file container_walls.stl" in deck
    assert "fix             floor all mesh/surface file container_floor.stl" in deck
    assert "mesh n_meshes 2 meshes container floor" in deck
    speed = float(re.search(r"move/mesh mesh floor linear 0.0 0.0 (\S+)", deck).group(1))
    steps = int(re.search(r"floor_drop all move/mesh.*\nrun\s+(\d+)", deck).group(1))
    # the floor stops where the case says: speed x steps x dt = drop (12 digits in the deck)
    assert -speed * steps * params.timestep == pytest.approx(drop, rel=1e-10)
    # the floor drops after the first settle, and the loop is run again after it
    assert deck.index('jump SELF floor_drop"') < deck.index("label           floor_drop")
    assert "unfix           floor_drop" in deck
    # the box reaches a diameter below the lowered floor
    box_lo = float(re.search(r"region\s+domain block(?: \S+){4} (\S+)", deck).group(1))
    assert box_lo <= -drop - d + 1e-12
    walls, floor = read_mesh(tmp_path / "container_walls.stl"), read_mesh(tmp_path / "container_floor.stl")
    assert np.allclose(floor.points[floor.triangles][..., 2], 0.0)             # the floor starts at z = 0
    assert walls.points[:, 2].min() == pytest.approx(-drop, abs=1e-9)        # walls reach below its end
    # container.stl is the container as the run ends: the walls, then the floor at -drop
    final = read_mesh(tmp_path / "container.stl")
    n_walls = walls.triangles.shape[0]
    assert final.triangles.shape[0] == n_walls + floor.triangles.shape[0]
    assert np.allclose(final.points[final.triangles[n_walls:]][..., 2], -drop, atol=1e-9)
    assert np.all(final.points[final.triangles[:n_walls]][..., 2].max(axis=1) > -drop + 1e-9)


def test_a_case_without_settlement_keeps_its_one_container_mesh(tmp_path):
    case = parse_case(re.sub(r"\[settlement\][^\[]*", "", TEXT), "tall.toml")
    deck = render_deck(case, derive(case), tmp_path).text
    assert "mesh n_meshes 1 meshes container" in deck and "move/mesh" not in deck
    assert not (tmp_path / "container_floor.stl").exists()


def test_wall_contacts_of_the_floor_mesh_name_its_triangles_in_the_container():
    # mesh 0 (walls, 10 triangles) and mesh 1 (floor): floor triangle 3 is container triangle 13
    z = np.zeros((3, 3))
    contacts = WallContactFrame(0, np.array([1, 2, 3]), np.array([3, 3, 0]), np.array([0, 1, 1]), z, z, z)
    assert in_container_mesh(contacts, (0, 10)).triangle_id.tolist() == [3, 13, 10]
    with pytest.raises(ContactnetError, match="mesh 1"):
        in_container_mesh(contacts, (0,))


def test_the_mini_dem_refuses_a_settlement_by_name():
    with pytest.raises(ContactnetError, match="cannot lower it") as err:
        refuse_unsupported(load_case(TALL))
    assert "settlement.floor_drop_in_diameters" in err.value.where and "liggghts" in err.value.fix


def test_check_refuses_a_max_time_that_ends_before_the_floor_has_been_lowered(tmp_path):
    # the floor moves 1 mm at 10 mm/s: 0.1 s; a run of 0.05 s cannot finish the step
    short = tmp_path / "short.toml"
    short.write_text(TEXT.replace("max_time = 3", "max_time = 0.05"))
    out = subprocess.run([sys.executable, "-m", "contactnet", "check", str(short)], capture_output=True, text=True)
    assert out.returncode == 2 and "numerics.max_time" in out.stderr and "lowering (0.1 s)" in out.stderr
    ok = subprocess.run([sys.executable, "-m", "contactnet", "check", str(TALL)], capture_output=True, text=True)
    assert ok.returncode == 0 and "floor is lowered by 1 mm" in ok.stdout
