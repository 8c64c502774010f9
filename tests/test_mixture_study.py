"""`contactnet study` on a mixture: the stiffness axis reaches every type's material, and case
keys such as particles.friction are refused with the way to vary them."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactnet.case import load_case, particle_classes
from contactnet.errors import ContactnetError
from contactnet.physics.class_laws import class_laws
from contactnet.physics.collision import kuwabara_kono_collision
from contactnet.physics.parameters import largest_impact_speed
from contactnet.study.grid import apply_point, parse_vary

BIDISPERSE = Path(__file__).resolve().parents[1] / "cases" / "examples" / "bidisperse_smoke.toml"


def _laws(case):
    laws = class_laws(case, particle_classes(case))
    return [law for row in laws.pair for law in row] + list(laws.wall)


@pytest.mark.parametrize("stiffness", [0.1, 10.0])
def test_stiffness_scales_every_pair_law_of_a_mixture_and_keeps_each_restitution(stiffness):
    case = load_case(BIDISPERSE)         # two types of different materials (rapeseed, pea) and sizes
    scaled = apply_point(case, {"stiffness": stiffness}).case
    v = largest_impact_speed(case)
    for before, after in zip(_laws(case), _laws(scaled), strict=True):
        # E* of both formulas is homogeneous of degree 1 in the two moduli: exactly x s
        assert after.E_star / before.E_star == pytest.approx(stiffness, rel=1e-12)
        # one factor on B keeps e of every pair (e is a function of c/k (k/M*)^(2/5) v^(1/5));
        # the root find stops at 1e-10 in log B and the collision integrates to 1e-10, so 1e-6
        # is generous, and a pair left unscaled misses by far more (e changes by ~20 % per decade)
        assert kuwabara_kono_collision(after, v).restitution == pytest.approx(
            kuwabara_kono_collision(before, v).restitution, rel=1e-6)


def test_a_case_key_is_refused_naming_where_to_change_it():
    with pytest.raises(ContactnetError) as err:
        parse_vary("particles.friction=0.3,0.5")
    assert "key of the case file" in err.value.what
    assert "[friction]" in err.value.fix and "stiffness" in err.value.fix
