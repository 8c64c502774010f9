"""Deck generation without running LIGGGHTS: only the effects a case lists appear, the numbers
are the derived ones, the insertion face is the stream's footprint, and the CLI prints them."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import meshio
import numpy as np
import pytest

from contactnet import cli
from contactnet.case import load_case
from contactnet.engines.liggghts.deck import TEMPLATES_ENV, render_deck, templates_dir
from contactnet.errors import ContactnetError
from contactnet.case.materials import Material
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"


def _case(name="cylinder_in_volume"):
    return load_case(SMOKE / f"{name}.toml")


def _with_effects(case, *effects):
    return dataclasses.replace(case, effects=frozenset(effects))


def _deck(case, tmp_path) -> str:
    return render_deck(case, derive(case), tmp_path).text


def _values(text: str, fix_id: str) -> list[float]:
    """The numbers after 'peratomtypepair 2' (or 'peratomtype') of `fix <fix_id> ...`."""
    m = re.search(rf"^fix\s+{re.escape(fix_id)} all property/global \S+ peratomtype(?:pair 2)? (.+)$", text, re.M)
    assert m, fix_id
    return [float(v) for v in m.group(1).split()]


def test_frictionless_gravity_free_deck_has_only_its_effects(tmp_path):
    text = _deck(_with_effects(_case(), "walls"), tmp_path)
    assert "fix             gravity" not in text and "gravity" not in re.sub(r"#.*", "", text)
    assert "tangential history" not in text and "tangential no_history" in text
    assert _values(text, "m_mu") == [0, 0, 0, 0]
    assert "rolling_friction" not in text and "coefficientRollingFriction" not in text
    assert "tangential_damping off" in text
    assert "zcylinder" in text and "zplane 0.0" in text


def test_no_walls_means_no_wall_fixes(tmp_path):
    text = _deck(_with_effects(_case(), "gravity", "friction"), tmp_path)
    assert "wall/gran" not in text
    assert "fix             gravity all gravity 9.81 vector 0.0 0.0 -1.0" in text
    assert "tangential history" in text and _values(text, "m_mu") == [0.3] * 4


def test_rolling_resistance_and_tangential_damping(tmp_path):
    base = _case()
    case = dataclasses.replace(_with_effects(base, "gravity", "walls", "friction", "rolling_resistance",
                                             "tangential_damping"),
                               particles=dataclasses.replace(base.particles, rolling_friction=0.05))
    # tangential damping acts on the reduced mass 2M*/7 of the rolling mode, 3.5x the normal
    # damping rate: the stability limit falls to about 0.12 t_R, so this case steps at 0.1 t_R
    case = dataclasses.replace(case, numerics=dataclasses.replace(
        case.numerics, timestep=None, timestep_rayleigh_fraction=0.1))
    params = derive(case)
    text = render_deck(case, params, tmp_path).text
    assert "rolling_friction cdt" in text and _values(text, "m_rf") == [0.05] * 4
    assert "tangential_damping on" in text
    # gammat = gamman per contact kind when damping is on (physics.contact_law)
    assert _values(text, "m_gt") == pytest.approx([params.pair.gamman_ij] + [params.wall.gamman_ij] * 3, rel=1e-11)


def test_kuwabara_kono_numbers_are_the_derived_ones(tmp_path):
    case = _case()
    params = derive(case)
    text = render_deck(case, params, tmp_path).text
    # 12 significant digits are written (deck._g): 1e-11 relative
    for fix_id, attr in (("m_kn", "kn_ij"), ("m_kt", "kt_ij"), ("m_gn", "gamman_ij"), ("m_gt", "gammat_ij")):
        expected = [getattr(params.pair, attr)] + [getattr(params.wall, attr)] * 3
        assert _values(text, fix_id) == pytest.approx(expected, rel=1e-11)
    # pair and wall damping differ: M* is m/2 against m
    assert _values(text, "m_gn")[0] == pytest.approx(2 * _values(text, "m_gn")[1], rel=1e-11)
    assert f"timestep        {params.timestep:.12g}" in text
    assert "pair_style      gran model hertz/stiffness tangential history limitForce on tangential_damping off" in text
    # the header names the case, its file and the derived parameters
    assert "case 'cylinder_in_volume'" in text and "cylinder_in_volume.toml" in text
    assert f"gamman_ij = {params.pair.gamman_ij:.6g}" in text and "t_R = " in text and "stability limit" in text
    # the contact compute precedes the first run (LIGGGHTS refuses it afterwards)
    assert text.index("pair/gran/local") < text.index("\nrun ")


def test_limit_force_off_reaches_every_wall(tmp_path):
    case = _case("cuboid_centric")
    case = dataclasses.replace(case, contact=dataclasses.replace(case.contact, limit_force=False))
    text = _deck(case, tmp_path)
    walls = [line for line in text.splitlines() if "wall/gran" in line]
    assert len(walls) == 5                          # floor and four side planes of a cuboid
    assert all(line.endswith("limitForce off tangential_damping off") for line in walls)
    assert "insert/rate/region" in text and "cylinder z 0.0 0.0" in text


def test_hertz_restitution_model(tmp_path):
    case = _case()
    # without limitForce model hertz rebounds with exactly its input e, so KK's e can be matched
    case = dataclasses.replace(case, contact=dataclasses.replace(case.contact, model="hertz_restitution",
                                                                 limit_force=False))
    params = derive(case)
    text = render_deck(case, params, tmp_path).text
    assert "pair_style      gran model hertz tangential history" in text and "hertz/stiffness" not in text
    assert _values(text, "m_e") == pytest.approx([params.hertz_restitution] + [params.hertz_restitution_wall] * 3,
                                                 rel=1e-11)
    # PHYSICS.md: KK rapeseed (paper formulas) rebounds with 0.16 (pair), 0.18 (wall) at 1 m/s
    assert params.hertz_restitution == pytest.approx(0.16, abs=0.006)
    assert params.hertz_restitution_wall == pytest.approx(0.18, abs=0.006)
    assert "property/global kn " not in text


def test_hertz_restitution_with_limit_force_cannot_reach_kuwabara_kono():
    # limitForce cuts the damping short: model hertz then rebounds with at least 0.21 (input
    # 0.05), above KK's 0.16, and the case is refused naming the key to change
    case = _case()
    case = dataclasses.replace(case, contact=dataclasses.replace(case.contact, model="hertz_restitution"))
    with pytest.raises(ContactnetError) as info:
        derive(case)
    assert "contact.limit_force" in info.value.where and "limit_force = false" in info.value.fix


def test_hertz_restitution_refuses_soft_material(tmp_path):
    case = _case()
    soft = Material("soft", 4e6, 0.3, 100.0, 0.2, 1000.0)    # LIGGGHTS 'model hertz' needs E > 5e6 Pa
    case = dataclasses.replace(case, contact=dataclasses.replace(case.contact, model="hertz_restitution"),
                               particles=dataclasses.replace(case.particles, material=soft),
                               walls=dataclasses.replace(case.walls, material=soft))
    with pytest.raises(ContactnetError) as info:
        render_deck(case, derive(case, check_timestep=False), tmp_path)
    assert "youngs_modulus > 5e+06" in info.value.what and "contact.model" in info.value.where


# meshio's STL reader probes for a binary file with an int32 product that overflows on ASCII input
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_dispersed_face_covers_the_stream_fraction(tmp_path):
    case = _case("cylinder_dispersed")
    params = derive(case)
    rendered = render_deck(case, params, tmp_path)
    face = meshio.read(tmp_path / "insertion_face.stl")
    pts, tri = face.points, face.cells_dict["triangle"]
    area = 0.5 * np.abs(np.cross(pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]])[:, 2]).sum()
    radius = params.geometry.insertion_half_width
    # a 48-gon has (48 / 2 pi) sin(2 pi / 48) = 0.99715 of the circle's area (meshes.DISC_SEGMENTS)
    assert area == pytest.approx(math.pi * radius ** 2 * 48 / (2 * math.pi) * math.sin(2 * math.pi / 48), rel=1e-6)
    assert np.allclose(pts[:, 2], params.geometry.insertion_z[0])
    assert "insertion_face inlet extrude_length" in rendered.text and "insertion_face.stl" in rendered.text
    # the face is the stream fraction of the cross-section (unless capped one radius from the wall)
    assert radius ** 2 <= case.filling.stream_fraction * params.geometry.half_width ** 2 * (1 + 1e-12)


def test_templates_found_from_env(tmp_path, monkeypatch):
    monkeypatch.setenv(TEMPLATES_ENV, str(tmp_path))           # no templates there: fall back to the checkout
    assert templates_dir() == ROOT / "liggghts_templates"
    monkeypatch.setenv(TEMPLATES_ENV, str(ROOT / "liggghts_templates"))
    assert templates_dir() == ROOT / "liggghts_templates"


def test_cli_check_prints_derived_numbers(capsys):
    assert cli.main(["check", str(SMOKE / "cuboid_centric.toml")]) == 0
    out = capsys.readouterr().out
    # paper E* = E / (2 (1 - nu)) = 5.241e6 Pa; t_R = 58.38 us (test_physics checks the formulas)
    assert "E* = 5.241e+06 Pa" in out and "t_R = 58.38 us" in out
    assert "0.150 t_R" in out and "stability limit" in out and "reason:" in out
    assert re.search(r"at 1 m/s: restitution e = 0\.15\d\d", out)     # pair, PHYSICS.md 0.16
    assert re.search(r"at 1 m/s: restitution e = 0\.18\d\d", out)     # wall, PHYSICS.md 0.18
    assert "expected fill height" in out and "estimated steps" in out


def test_cli_check_fails_above_limit(tmp_path, capsys):
    text = (SMOKE / "cuboid_centric.toml").read_text().replace("timestep_rayleigh_fraction = 0.15",
                                                                "timestep_rayleigh_fraction = 0.9")
    path = tmp_path / "unstable.toml"
    path.write_text(text)
    assert cli.main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    assert "0.900 t_R" in captured.out and "above the stability limit" in captured.err


def test_cli_generate_writes_deck_and_mesh(tmp_path, capsys):
    out = tmp_path / "gen"
    assert cli.main(["generate", str(SMOKE / "cuboid_dispersed.toml"), "-o", str(out)]) == 0
    assert (out / "in.deck").is_file() and (out / "insertion_face.stl").is_file()
    text = (out / "in.deck").read_text()
    assert text.count("xplane") == 2 and text.count("yplane") == 2 and "insert/stream" in text
    assert cli.main(["generate", str(SMOKE / "cuboid_dispersed.toml"), "-o", str(out)]) == 2   # needs --force
    assert "--force" in capsys.readouterr().err
    assert cli.main(["generate", str(SMOKE / "cuboid_dispersed.toml"), "-o", str(out), "--force"]) == 0


def test_liggghts_seeds_are_distinct_primes_below_int_max():
    """The deck's seeds are what LIGGGHTS accepts: primes in (10000, INT_MAX].

    The paper's seeds (case.seed + 1000 k) of both shipped case sets once mapped to
    10000 + 2000 s > INT_MAX and LIGGGHTS refused them; here every seed the paper command
    forms, the smallest and the largest case seed must give three distinct accepted primes,
    and different seeds must not share a generator.
    """
    from contactnet.case import MAX_SEED
    from contactnet.engines.liggghts.deck import _is_prime, _seeds
    from contactnet.paper.reproduce import SEED_STRIDE
    int_max = 2**31 - 1
    seeds = [1, 2, 9999, 10000, 10001, MAX_SEED]
    seeds += [base + SEED_STRIDE * k for base in (15485863, 32452843) for k in range(10)]
    triples = {s: _seeds(s) for s in seeds}
    for s, triple in triples.items():
        assert len(set(triple)) == 3, s
        assert all(10000 < p <= int_max and _is_prime(p) for p in triple), (s, triple)
    used = [p for triple in triples.values() for p in triple]
    assert len(used) == len(set(used))


def test_initial_dump_is_checked_before_a_liggghts_deck_is_written(tmp_path):
    """The deck path reads --initial through contactnet.engines.initial_set like the mini DEM: a sphere
    outside the container or a wall-type particle is refused by id, and no deck is left."""
    from contactnet.io import write_atom_dump
    from contactnet.io.frames import AtomFrame
    case = _case()
    params = derive(case)
    r, h = case.particles.radius, params.geometry.half_width
    columns = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")

    def dump(name, x, types):
        x = np.asarray(x, float)
        frame = AtomFrame(0, np.array([4, 7]), x, np.full(2, r), velocities=np.zeros((2, 3)),
                          columns={"type": np.asarray(types)})
        write_atom_dump(tmp_path / name, frame, columns=columns)
        return tmp_path / name

    inside = [[0, 0, r], [3 * r, 0, r]]
    rendered = render_deck(case, params, tmp_path / "ok", initial=dump("ok.dump", inside, [1, 1]))
    assert "read_data" in rendered.text
    # 0.1 r beyond the side wall: twice the 5 % tolerance (initial.WALL_TOLERANCE_FRACTION)
    outside = [[0, 0, r], [h - 0.9 * r, 0, r]]
    with pytest.raises(ContactnetError, match=r"id\(s\) 7 of the initial particle file lie outside"):
        render_deck(case, params, tmp_path / "out", initial=dump("out.dump", outside, [1, 1]))
    with pytest.raises(ContactnetError, match=r"particle types \[1, 2\]"):
        render_deck(case, params, tmp_path / "type", initial=dump("type.dump", inside, [1, 2]))
    assert not (tmp_path / "out" / "in.deck").exists() and not (tmp_path / "type" / "in.deck").exists()


def test_templates_compiled_from_the_disk_cache_render_the_same_deck(tmp_path, monkeypatch):
    # the compiled templates (user_cache "templates") skip jinja2's compilation on later runs;
    # the deck must be the one compiled fresh, byte for byte
    import jinja2

    from contactnet.engines.liggghts import deck as deck_module

    case = _case("cylinder_dispersed")
    params = derive(case)
    run = tmp_path / "run"
    run.mkdir()
    deck_module._environment_for.cache_clear()
    request_clear = deck_module._environment_for.cache_clear
    try:
        off = render_deck(case, params, run).text                  # conftest: caches off
        monkeypatch.delenv("CONTACTNET_NO_CACHE")
        monkeypatch.setenv("CONTACTNET_CACHE_DIR", str(tmp_path / "cache"))
        request_clear()
        cold = render_deck(case, params, run).text
        assert list((tmp_path / "cache" / "templates").glob("*/__jinja2_*.cache"))
        request_clear()

        def no_compile(*args, **kwargs):
            raise AssertionError("compiled although the cache holds the template")
        monkeypatch.setattr(jinja2.Environment, "compile", no_compile)
        warm = render_deck(case, params, run).text
    finally:
        request_clear()
    assert cold == off and warm == off


def test_an_insertion_region_near_liggghts_default_volume_limit_gets_its_own(tmp_path):
    """LIGGGHTS refuses an all_in region whose volume (the part a whole sphere fits in) is below
    the region's volume_limit, 1e-10 m³ unless set (region.cpp volume_mc): the centric inlet of
    1 mm spheres at 500/s holds 4.7e-11 m³ of centres. Such a deck sets the limit to a
    thousandth of the region's volume; the paper's own inlet (2 mm at 250/s, 3.8e-10 m³) keeps
    the default, and its deck."""
    from contactnet.engines.liggghts.deck import LIGGGHTS_VOLUME_LIMIT, OWN_VOLUME_LIMIT_FRACTION
    base = load_case(ROOT / "cases/paper/cylinder_centric.toml")
    small = base.replace({"particles.diameter": 0.001, "filling.rate": 500.0})
    geometry = derive(small).geometry
    r = small.particles.diameter / 2
    (lo, hi), w = geometry.insertion_z, geometry.insertion_half_width
    # the cylinder of centres: radius w - r, height (hi - lo) - 2r
    volume = math.pi * (w - r) ** 2 * (hi - lo - 2 * r)
    assert geometry.all_in_volume(r) == pytest.approx(volume, rel=1e-12)
    assert volume < LIGGGHTS_VOLUME_LIMIT < derive(base).geometry.all_in_volume(base.particles.diameter / 2)
    inlet = [line for line in _deck(small, tmp_path).splitlines() if line.startswith("region          inlet")]
    assert len(inlet) == 1 and inlet[0].endswith(f" units box volume_limit {OWN_VOLUME_LIMIT_FRACTION * volume:.12g}")
    assert "volume_limit" not in _deck(base, tmp_path / "base")
    # a block region: (2 (w - r))² (h - 2r)
    block = dataclasses.replace(geometry, insertion_shape="block", insertion_half_width=2 * r,
                                insertion_z=(0.0, 5 * r))
    assert block.all_in_volume(r) == pytest.approx((2 * r) ** 2 * 3 * r, rel=1e-12)


def test_a_centric_rate_the_inlet_cannot_deliver_one_by_one_is_refused_with_the_way_out():
    """Between two centric insertions the previous sphere must fall a diameter: from 0.5 m/s
    under gravity 2 mm take 3.854 ms, so 259/s is the fastest rate (the paper's 250/s is below
    it). 1000/s gives the next sphere no room; the message gives the rate and the inlet speed
    that would, and both suggestions pass."""
    from contactnet.physics.parameters import centric_rate_limit
    base = load_case(ROOT / "cases/paper/cylinder_centric.toml")
    tau = (math.sqrt(0.5 ** 2 + 2 * base.gravity * 0.002) - 0.5) / base.gravity
    assert centric_rate_limit(base) == pytest.approx(1 / tau, rel=1e-12) and 250 < 1 / tau < 260
    fast = base.replace({"filling.rate": 1000.0})
    with pytest.raises(ContactnetError, match="no room on the axis") as err:
        derive(fast)
    text = str(err.value)
    assert "key 'filling.rate'" in text and "at most 259/s" in text and "at least 2 m/s" in text
    derive(fast.replace({"filling.initial_speed": 2.0}))
    derive(base.replace({"filling.rate": 259.0}))
    with pytest.raises(ContactnetError, match="no room on the axis"):
        derive(base.replace({"filling.rate": 260.0}))
    # a mixture: the largest class must fall its own diameter (2.4 mm in the bidisperse example)
    from contactnet.case import particle_classes
    mixed = load_case(ROOT / "cases/examples/bidisperse_smoke.toml").replace(
        {"filling.method": "centric", "filling.drop_height_in_diameters": 13.0})
    large = particle_classes(mixed).largest.diameter
    assert large > mixed.particles.diameter
    tau = (math.sqrt(0.5 ** 2 + 2 * mixed.gravity * large) - 0.5) / mixed.gravity
    assert centric_rate_limit(mixed) == pytest.approx(1 / tau, rel=1e-12)
    # in-volume and dispersed fills are not one by one
    derive(load_case(ROOT / "cases/paper/cylinder_dispersed.toml").replace({"filling.rate": 20000.0}))


def test_an_insertion_region_with_no_room_for_the_largest_sphere_is_refused_by_key():
    from contactnet.engines.liggghts.deck import region_volume_limit
    case = load_case(ROOT / "cases/paper/cylinder_in_volume.toml")
    params = derive(case)
    narrow = dataclasses.replace(params, geometry=dataclasses.replace(
        params.geometry, insertion_half_width=0.4 * case.particles.diameter))
    with pytest.raises(ContactnetError, match="no room for a whole sphere") as err:
        region_volume_limit(case, narrow)
    assert "fill_height_in_diameters" in str(err.value)
