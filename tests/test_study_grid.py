"""The study grid: --vary parsing, grid expansion, point keys, and what a point does to a case."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactnet import physics
from contactnet.case import load_case
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive
from contactnet.study.grid import (apply_point, build_axes, damping_for_restitution, expand_grid, parse_vary,
                                   point_key, point_label, reference_setting, scale_stiffness, setting_of)

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cylinder_in_volume.toml"


@pytest.fixture(scope="module")
def case():
    return load_case(SMOKE)


def test_parse_vary_types():
    assert parse_vary("timestep=0.02,0.05").values == (0.02, 0.05)
    assert parse_vary("seed=1,2,3").values == (1, 2, 3)
    assert parse_vary("model=kuwabara_kono,hertz_restitution").values == ("kuwabara_kono", "hertz_restitution")


@pytest.mark.parametrize("spec, words", [
    ("dt=0.1", "unknown study parameter"),
    ("timestep=", "empty"),
    ("timestep=0.1,,0.2", "empty"),
    ("timestep=fast", "not numeric"),
    ("seed=1.5", "not numeric"),
    ("stiffness=-1", "> 0"),
    ("timestep=nan", "> 0"),
    ("model=linear", "unknown contact model"),
    ("timestep", "NAME=VALUE"),
    ("seed=1,1", "repeated"),
])
def test_bad_vary_specs_are_clear_errors(spec, words):
    with pytest.raises(ContactnetError) as info:
        parse_vary(spec)
    assert words in info.value.what
    assert info.value.fix   # every user error says how to fix it


def test_same_parameter_twice_and_nothing_to_vary_are_refused():
    with pytest.raises(ContactnetError, match="more than one"):
        build_axes(["seed=1", "seed=2"])
    with pytest.raises(ContactnetError, match="nothing to vary"):
        build_axes([])


def test_grid_is_the_cartesian_product():
    axes = build_axes(["seed=1,2,3", "timestep=0.02,0.1"])
    grid = expand_grid(axes)
    assert len(grid) == 6
    assert {(p["timestep"], p["seed"]) for p in grid} == {(t, s) for t in (0.02, 0.1) for s in (1, 2, 3)}


def test_reference_is_smallest_step_unscaled_kk():
    axes = build_axes(["timestep=0.2,0.02,0.1", "stiffness=0.01,1,0.1", "model=hertz_restitution,kuwabara_kono",
                       "seed=4,5"])
    assert reference_setting(axes) == {"timestep": 0.02, "stiffness": 1.0, "model": "kuwabara_kono"}
    assert setting_of({"timestep": 0.1, "seed": 3}) == {"timestep": 0.1}


def test_point_key_is_stable_and_distinguishes():
    k = point_key("text", {"timestep": 0.1, "seed": 1}, "liggghts")
    assert k == point_key("text", {"seed": 1, "timestep": 0.1}, "liggghts")   # order of flags is irrelevant
    assert k != point_key("text", {"timestep": 0.1, "seed": 2}, "liggghts")
    assert k != point_key("other text", {"timestep": 0.1, "seed": 1}, "liggghts")
    assert k != point_key("text", {"timestep": 0.1, "seed": 1}, "minidem")


def test_damping_root_find_keeps_restitution_and_matches_scaling_law(case):
    """e depends on c/k (k/m*)^(2/5) v^(1/5) alone, so B must scale as E^0.6 exactly; the root
    find (brentq, xtol 1e-10 in log10 B) must land there to ~1e-8 relative."""
    v = derive(case).impact_speed
    for s in (0.01, 100.0):
        b = damping_for_restitution(case, s, v)
        assert b == pytest.approx(s ** 0.6, rel=1e-7)
        soft = scale_stiffness(case, s, b)
        e0 = physics.kuwabara_kono_collision(derive(case).pair, v).restitution
        e1 = physics.kuwabara_kono_collision(derive(soft, check_timestep=False).pair, v).restitution
        # integrator rtol 1e-12 and root tolerance: agreement to 1e-8
        assert e1 == pytest.approx(e0, abs=1e-8)
        # walls are the same material in this case, so their restitution is kept too
        w0 = physics.kuwabara_kono_collision(derive(case).wall, v).restitution
        w1 = physics.kuwabara_kono_collision(derive(soft, check_timestep=False).wall, v).restitution
        assert w1 == pytest.approx(w0, abs=1e-7)


def test_softer_material_has_longer_own_rayleigh_time(case):
    pc = apply_point(case, {"stiffness": 0.01, "timestep": 0.1})
    p0, p1 = derive(case), derive(pc.case, check_timestep=False)
    # t_R ~ E^(-1/2): a hundredfold softer material has a tenfold longer Rayleigh time
    assert p1.rayleigh_time == pytest.approx(10.0 * p0.rayleigh_time, rel=1e-12)
    assert p1.timestep == pytest.approx(0.1 * p1.rayleigh_time, rel=1e-12)
    assert pc.case.particles.material.youngs_modulus == pytest.approx(0.01 * case.particles.material.youngs_modulus)


def test_step_above_limit_is_flagged_and_allowed(case):
    limit = derive(case).timestep_limit.limit / derive(case).rayleigh_time
    below = apply_point(case, {"timestep": 0.9 * limit})
    above = apply_point(case, {"timestep": 1.1 * limit})
    assert not below.above_limit and not below.case.numerics.allow_unstable_timestep
    assert above.above_limit and above.case.numerics.allow_unstable_timestep
    assert any("above limit" in n for n in above.notes)
    derive(above.case)   # the flag lets the runner accept it: no error


def test_point_labels():
    assert point_label({"timestep": 0.05, "stiffness": 0.1, "model": "hertz_restitution", "seed": 3}) == \
        "dt=0.05 tR, E x0.1, hertz_restitution, seed 3"
    assert point_label({}) == "case as given"


def test_seed_and_model_are_applied(case):
    pc = apply_point(case, {"seed": 7, "model": "hertz_restitution"})
    assert pc.case.seed == 7 and pc.case.contact.model == "hertz_restitution"
    assert not pc.above_limit


def test_cli_prints_a_bad_vary_without_traceback(tmp_path, capsys):
    from contactnet.cli import main
    assert main(["study", str(SMOKE), "--vary", "timestep=abc", "-o", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "not numeric" in err and "fix:" in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()      # refused before anything was written
