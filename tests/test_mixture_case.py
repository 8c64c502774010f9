"""Mixtures in a case file: size distributions and several particle types, their classes, the
per-pair contact laws from the one physics module, and every mistake refused with its key and a fix."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import load_case, parse_case, particle_classes
from contactnet.case.fingerprint import case_hash, normalised_case
from contactnet.case.materials import RAPESEED
from contactnet.errors import ContactnetError
from contactnet.physics.bodies import sphere_mass
from contactnet.physics.parameters import derive
from contactnet.physics.timescales import rayleigh_time

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "cases" / "examples" / "bidisperse.toml"
SMOKE = ROOT / "cases" / "examples" / "bidisperse_smoke.toml"
# the exact arithmetic of a formula evaluated twice in a different order
EXACT = 1e-12

BASE = """
seed = 7
[particles]
count = 200
diameter = 0.002
{particles}
[container]
shape = "cylinder"
diameter_in_diameters = 10
height_in_diameters = 14
[filling]
method = "in_volume"
fill_height_in_diameters = 13
"""

TWO_TYPES = """
[types.small]
number_fraction = 0.4
diameter = 0.0015
[types.large]
material = { youngs_modulus = 2e7, poisson_ratio = 0.3, bulk_viscosity = 1000.0, viscous_poisson = 0.2, density = 1300.0 }
number_fraction = 0.6
diameter = 0.0025
wall_friction = 0.2
[friction]
small-small = 0.3
small-large = 0.35
large-large = 0.4
"""


def _case(particles: str = "", extra: str = ""):
    return parse_case(BASE.format(particles=particles) + extra, "mix.toml")


def _error(particles: str = "", extra: str = "") -> ContactnetError:
    with pytest.raises(ContactnetError) as info:
        _case(particles, extra)
    return info.value


def test_the_bidisperse_examples_load_with_two_classes():
    for path in (EXAMPLE, SMOKE):
        case = load_case(path)
        table = particle_classes(case)
        assert [(c.species_name, c.diameter, c.material.name) for c in table.classes] == \
            [("small", 0.0016, "rapeseed"), ("large", 0.0024, "pea")]
        assert table.number_fractions == pytest.approx([0.5, 0.5])
        assert table.friction.tolist() == [[0.3, 0.35], [0.35, 0.4]]


def test_a_case_of_one_size_has_no_mixture_and_hashes_without_it():
    case = load_case(ROOT / "cases" / "smoke" / "cuboid_centric.toml")
    assert case.mixture is None and "mixture" not in normalised_case(case)
    table = particle_classes(case)
    assert table.count == 1 and table.classes[0].diameter == case.particles.diameter


def test_a_size_distribution_changes_the_hash():
    one = _case()
    mixed = _case('[particles.size]\ndistribution = "uniform"\nminimum = 0.0015\nmaximum = 0.0025')
    assert case_hash(one) != case_hash(mixed) and "mixture" in normalised_case(mixed)


def test_per_pair_laws_are_the_hand_computed_hertz_values():
    """Each class pair: E* = 1/((1-nu1^2)/E1 + (1-nu2^2)/E2) ('standard' Hertz), B* likewise with
    B and sigma, R* = R1 R2/(R1+R2), M* = m1 m2/(m1+m2); k = 4/3 E* sqrt(R*), c = 2 B* sqrt(R*),
    gamman_ij = 2 B*/M*. The wall (rapeseed by default) uses M* = m, R* = R."""
    case = _case(extra=TWO_TYPES)
    params = derive(case)
    small = (RAPESEED.youngs_modulus, RAPESEED.poisson_ratio, RAPESEED.bulk_viscosity, RAPESEED.viscous_poisson,
             RAPESEED.density, 0.00075)
    large = (2e7, 0.3, 1000.0, 0.2, 1300.0, 0.00125)
    for (a, b), mu in (((0, 1), 0.35), ((0, 0), 0.3), ((1, 1), 0.4)):
        (e1, n1, b1, s1, rho1, r1), (e2, n2, b2, s2, rho2, r2) = (small, large)[a], (small, large)[b]
        e_star = 1.0 / ((1 - n1 ** 2) / e1 + (1 - n2 ** 2) / e2)
        b_star = 1.0 / ((1 - s1 ** 2) / b1 + (1 - s2 ** 2) / b2)
        m1, m2 = 4 / 3 * math.pi * r1 ** 3 * rho1, 4 / 3 * math.pi * r2 ** 3 * rho2
        r_star, m_star = r1 * r2 / (r1 + r2), m1 * m2 / (m1 + m2)
        law = params.laws.pair[a][b]
        assert params.laws.pair[b][a] == law
        assert law.E_star == pytest.approx(e_star, rel=EXACT)
        assert law.R_star == pytest.approx(r_star, rel=EXACT) and law.M_star == pytest.approx(m_star, rel=EXACT)
        assert law.k == pytest.approx(4 / 3 * e_star * math.sqrt(r_star), rel=EXACT)
        assert law.c == pytest.approx(2 * b_star * math.sqrt(r_star), rel=EXACT)
        assert law.gamman_ij == pytest.approx(2 * b_star / m_star, rel=EXACT)
        assert law.friction == mu
    wall = params.laws.wall[1]
    e_wall = 1.0 / ((1 - 0.3 ** 2) / 2e7 + (1 - RAPESEED.poisson_ratio ** 2) / RAPESEED.youngs_modulus)
    assert wall.E_star == pytest.approx(e_wall, rel=EXACT) and wall.R_star == 0.00125
    assert wall.M_star == pytest.approx(sphere_mass(0.00125, 1300.0), rel=EXACT) and wall.friction == 0.2
    assert params.laws.wall[0].friction == 0.3        # walls.friction's default


def test_time_step_skin_and_inlet_use_the_extreme_sizes():
    """t_R of the smallest class sets the step; the skin and the box margin scale with the largest."""
    case = _case(extra=TWO_TYPES)
    params = derive(case)
    assert params.rayleigh_time == pytest.approx(min(rayleigh_time(0.00075, RAPESEED),
                                                     rayleigh_time(0.00125, params.classes.classes[1].material)),
                                                 rel=EXACT)
    assert params.rayleigh_time == pytest.approx(rayleigh_time(0.00075, RAPESEED), rel=EXACT)
    assert params.skin == pytest.approx(case.numerics.skin_in_diameters * 0.0025, rel=EXACT)
    assert params.geometry.box[2][0] == pytest.approx(-0.0025, rel=EXACT)
    # the container is in units of particles.diameter, not of any class
    assert params.geometry.half_width == pytest.approx(5 * 0.002, rel=EXACT)


def test_mass_fractions_of_types_become_number_fractions():
    """Equal masses of the two types: N_small / N_large = m_large / m_small."""
    text = TWO_TYPES.replace("number_fraction = 0.4", "mass_fraction = 0.5").replace("number_fraction = 0.6",
                                                                                      "mass_fraction = 0.5")
    table = particle_classes(_case(extra=text))
    m_small, m_large = sphere_mass(0.00075, RAPESEED.density), sphere_mass(0.00125, 1300.0)
    f = table.number_fractions
    assert f[0] / f[1] == pytest.approx(m_large / m_small, rel=EXACT)


@pytest.mark.parametrize("size, key, words", [
    ('distribution = "discrete"\ndiameters = [0.002, -0.001]\nnumber_fractions = [0.5, 0.5]', "diameters", "> 0"),
    ('distribution = "discrete"\ndiameters = [0.002, 0.0]\nnumber_fractions = [0.5, 0.5]', "diameters", "> 0"),
    ('distribution = "uniform"\nminimum = -0.001\nmaximum = 0.002', "minimum", "> 0"),
    ('distribution = "normal"\nmean = 0.002\nstd = 0.001', "std", "sizes <= 0"),
    ('distribution = "uniform"\nminimum = 0.002\nmaximum = 0.001', "maximum", "not above minimum"),
], ids=["negative", "zero", "negative-cutoff", "normal-reaching-zero", "cutoffs-swapped"])
def test_bad_sizes_are_refused_with_the_key(size, key, words):
    err = _error("[particles.size]\n" + size)
    assert words in err.what and f"particles.size.{key}" in err.where and err.fix


def test_fractions_that_do_not_sum_to_one_say_the_sum():
    err = _error('[particles.size]\ndistribution = "discrete"\ndiameters = [0.0015, 0.0025]\n'
                 'number_fractions = [0.5, 0.4]')
    assert "sum to 0.9" in err.what and "particles.size.number_fractions" in err.where and "divide" in err.fix
    err = _error(extra=TWO_TYPES.replace("number_fraction = 0.6", "number_fraction = 0.7"))
    assert "sum to 1.1" in err.what and "number_fraction" in err.where


def test_a_missing_friction_pair_is_named():
    err = _error(extra=TWO_TYPES.replace("small-large = 0.35\n", ""))
    assert "small-large" in err.what and "friction" in err.where and "small-large = ..." in err.fix
    line = (BASE.format(particles="") + TWO_TYPES).splitlines().index("[friction]") + 1
    assert f"line {line}" in err.where


def test_particles_larger_than_the_container_are_refused():
    err = _error(extra=TWO_TYPES.replace("diameter = 0.0025", "diameter = 0.025"))
    assert "0.025" in err.what and "width" in err.what and "types.large.diameter" in err.where
    err = _error('[particles.size]\ndistribution = "uniform"\nminimum = 0.001\nmaximum = 0.03')
    assert "particles.size" in err.where and "larger container" in err.fix


def test_a_mixture_refuses_what_belongs_to_one_type():
    err = _error('material = "rapeseed"', TWO_TYPES)
    assert "particles.material" in err.where and "each type" in err.what
    err = _error(extra=TWO_TYPES + '[contact]\nmodel = "hertz_restitution"\n')
    assert "contact.model" in err.where and "kuwabara_kono" in err.fix
    err = _error(extra=TWO_TYPES.replace("[types.large]", "[types.large]\ncolour = 1"))
    assert "unknown key 'colour'" in err.what and "types.large" in err.where
